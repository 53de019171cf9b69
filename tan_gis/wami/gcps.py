"""Ground control points for manual calibration: CSV and OpenDroneMap ``gcp_list.txt``, parsed leniently.

Two formats (see ``docs/wami.md``):

- CSV with a header ``camera,col,row,lat,lon[,h][,frame]`` (``lat``/``lon`` WGS84 degrees,
  ``h`` ellipsoidal metres, default 0; ``frame`` the frame index, default 0);
- ODM ``gcp_list.txt``: a CRS line (``WGS84 UTM 32N``, ``EPSG:32617``, a PROJ string), then
  ``geo_x geo_y geo_z im_x im_y image_name [gcp_name]`` per line (whitespace- or
  comma-separated). ``image_name`` names a WAMI frame file (``frame_00012_cam3.png``) so it
  gives the frame and the camera.

Real files are messy (``../shared/data/drone_toledo/gcp_list_as_published.txt``: merged fields,
a typo in an image name, negative image rows, a header naming the wrong UTM zone), so parsing
never stops at the first problem: every bad line is reported with its number and what is wrong
(:class:`GcpIssue`), the good ones are kept, and :func:`check_location` catches a CRS header
that puts the points far from where the images are.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from pyproj import CRS

from tan_gis._errors import CRSError
from tan_gis.frames.crs import from_projected, to_projected

__all__ = ["GcpIssue", "GcpSet", "check_location", "parse_gcp_text", "parse_odm_crs"]

#: WAMI frame file names: ``frame_<index>_<camera>.<ext>``.
FRAME_NAME = re.compile(r"^(?:.*/)?frame_(\d+)_([A-Za-z0-9_-]+?)\.(?:png|jpg|jpeg|tif|tiff)$", re.IGNORECASE)


@dataclass(frozen=True)
class GcpIssue:
    """One problem found in a GCP file: 1-based line number, the line, what is wrong."""

    line: int
    text: str
    message: str

    def __str__(self) -> str:
        return f"line {self.line}: {self.message} ({self.text.strip()[:80]!r})"


@dataclass(frozen=True, eq=False)
class GcpSet:
    """Parsed ground control points.

    Attributes
    ----------
    points : DataFrame
        Usable points: ``line, camera, frame, col, row, lat_deg, lon_deg, h_m``.
    issues : list of GcpIssue
        Every line that was dropped, and why.
    crs : pyproj.CRS
        The CRS the coordinates were given in (EPSG:4326 for CSV).
    geo_only : DataFrame
        Every line whose ground coordinates parsed (even if its image part did not):
        ``line, lat_deg, lon_deg``; used to check the location.
    source : str
        File name for messages.
    """

    points: pd.DataFrame
    issues: list[GcpIssue]
    crs: CRS
    geo_only: pd.DataFrame
    source: str

    def report(self) -> str:
        """The issues, one per line (empty string when there are none)."""
        return "\n".join(f"{self.source}: {i}" for i in self.issues)


_UTM_HEADER = re.compile(r"^\s*WGS\s*-?\s*84\s+UTM\s+(\d{1,2})\s*([NS])\s*$", re.IGNORECASE)


def parse_odm_crs(line: str, *, source: str = "gcp file") -> CRS:
    """The CRS of an ODM ``gcp_list.txt`` header line.

    ``WGS84 UTM 32N`` → EPSG:32632; anything pyproj understands (``EPSG:32617``, a PROJ
    string, WKT) is passed to it.

    Raises
    ------
    CRSError
        When the line is not a CRS.
    """
    m = _UTM_HEADER.match(line)
    if m:
        zone, hemi = int(m.group(1)), m.group(2).upper()
        if not 1 <= zone <= 60:
            raise CRSError(f"{source}: line 1: UTM zone {zone} is not within 1..60")
        return CRS.from_epsg((32600 if hemi == "N" else 32700) + zone)
    try:
        return CRS.from_user_input(line.strip())
    except Exception as e:  # pyproj raises its own CRSError
        raise CRSError(
            f"{source}: line 1 should be the CRS (e.g. 'WGS84 UTM 32N' or 'EPSG:32617'), got {line.strip()!r}"
        ) from e


def _num(token: str) -> float | None:
    try:
        v = float(token)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _split(line: str) -> list[str]:
    return [t for t in re.split(r"[,\s]+", line.strip()) if t]


def parse_gcp_text(
    text: str,
    *,
    source: str = "gcp file",
    cameras: list[str] | None = None,
    image_size: dict[str, tuple[int, int]] | None = None,
) -> GcpSet:
    """Parse a GCP file's text (CSV or ODM ``gcp_list.txt``; told apart by the first line).

    Parameters
    ----------
    text : str
        File contents.
    source : str
        Name used in messages.
    cameras : list of str, optional
        Camera names of the rig: points naming another camera are reported.
    image_size : dict, optional
        ``{camera: (width, height)}``: pixels outside the image are reported.

    Returns
    -------
    GcpSet
        Never raises for bad lines; only the header (the CRS of an ODM file) can raise
        :class:`~tan_gis._errors.CRSError`.
    """
    lines = text.splitlines()
    first = next((k for k, ln in enumerate(lines) if ln.strip()), None)
    empty = pd.DataFrame(columns=["line", "camera", "frame", "col", "row", "lat_deg", "lon_deg", "h_m"])
    if first is None:
        return GcpSet(
            empty, [GcpIssue(1, "", "the file is empty")], CRS.from_epsg(4326), empty[["line"]], source
        )
    head = [t.lower() for t in _split(lines[first])]
    if {"camera", "col", "row", "lat", "lon"} <= set(head):
        return _parse_csv(lines, first, head, source, cameras, image_size)
    return _parse_odm(lines, first, source, cameras, image_size)


def _check_pixel(
    col: float, row: float, cam: str, image_size: dict[str, tuple[int, int]] | None
) -> str | None:
    if col < -0.5 or row < -0.5:
        return f"image position ({col:g}, {row:g}) is negative: outside any image (rows and columns start at 0 at the top left)"
    if image_size and cam in image_size:
        w, h = image_size[cam]
        if col > w - 0.5 or row > h - 0.5:
            return f"image position ({col:g}, {row:g}) is outside camera {cam}'s {w} × {h} image"
    return None


def _parse_csv(
    lines: list[str],
    first: int,
    head: list[str],
    source: str,
    cameras: list[str] | None,
    image_size: dict[str, tuple[int, int]] | None,
) -> GcpSet:
    idx = {name: head.index(name) for name in head}
    rows, geo, issues = [], [], []
    for k in range(first + 1, len(lines)):
        ln = lines[k]
        if not ln.strip() or ln.lstrip().startswith("#"):
            continue
        tok = [t.strip() for t in ln.split(",")]
        if len(tok) != len(head):
            issues.append(
                GcpIssue(k + 1, ln, f"{len(tok)} fields, the header has {len(head)} ({','.join(head)})")
            )
            continue
        cam = tok[idx["camera"]]
        vals: dict[str, float] = {}
        bad = []
        for name in ("col", "row", "lat", "lon", "h", "frame"):
            if name not in idx:
                continue
            v = _num(tok[idx[name]])
            if v is None:
                bad.append(f"{name} {tok[idx[name]]!r} is not a number")
            else:
                vals[name] = v
        if bad:
            issues.append(GcpIssue(k + 1, ln, "; ".join(bad)))
            continue
        if not (-90 <= vals["lat"] <= 90 and -180 <= vals["lon"] <= 360):
            issues.append(
                GcpIssue(k + 1, ln, f"lat {vals['lat']:g}, lon {vals['lon']:g} are not WGS84 degrees")
            )
            continue
        geo.append({"line": k + 1, "lat_deg": vals["lat"], "lon_deg": vals["lon"]})
        if cameras is not None and cam not in cameras:
            issues.append(GcpIssue(k + 1, ln, f"camera {cam!r} is not in the rig ({', '.join(cameras)})"))
            continue
        why = _check_pixel(vals["col"], vals["row"], cam, image_size)
        if why:
            issues.append(GcpIssue(k + 1, ln, why))
            continue
        frame = vals.get("frame", 0.0)
        if frame < 0 or frame != int(frame):
            issues.append(GcpIssue(k + 1, ln, f"frame {frame:g} is not a frame index (0, 1, ...)"))
            continue
        rows.append(
            {
                "line": k + 1,
                "camera": cam,
                "frame": int(frame),
                "col": vals["col"],
                "row": vals["row"],
                "lat_deg": vals["lat"],
                "lon_deg": vals["lon"],
                "h_m": vals.get("h", 0.0),
            }
        )
    return GcpSet(
        _frame(rows),
        issues,
        CRS.from_epsg(4326),
        pd.DataFrame(geo, columns=["line", "lat_deg", "lon_deg"]),
        source,
    )


def _frame(rows: list[dict[str, object]]) -> pd.DataFrame:
    cols = ["line", "camera", "frame", "col", "row", "lat_deg", "lon_deg", "h_m"]
    return pd.DataFrame(rows, columns=cols)


def _parse_odm(
    lines: list[str],
    first: int,
    source: str,
    cameras: list[str] | None,
    image_size: dict[str, tuple[int, int]] | None,
) -> GcpSet:
    crs = parse_odm_crs(lines[first], source=source)
    raw, issues = [], []
    for k in range(first + 1, len(lines)):
        ln = lines[k]
        if not ln.strip() or ln.lstrip().startswith("#"):
            continue
        tok = _split(ln)
        if len(tok) < 6:
            issues.append(
                GcpIssue(
                    k + 1,
                    ln,
                    f"{len(tok)} fields, expected 6 or 7: geo_x geo_y geo_z im_x im_y image [gcp_name]",
                )
            )
            continue
        nums = [_num(t) for t in tok[:5]]
        names = ("geo_x", "geo_y", "geo_z", "im_x", "im_y")
        bad = [
            f"{n} {t!r} is not a number" for n, t, v in zip(names, tok[:5], nums, strict=True) if v is None
        ]
        if len(tok) > 7:
            bad.append(f"{len(tok)} fields, expected 6 or 7")
        if any(v is None for v in nums[:3]):
            issues.append(GcpIssue(k + 1, ln, "; ".join(bad)))
            continue
        gx, gy, gz = (float(v) for v in nums[:3])  # type: ignore[arg-type]
        raw.append((k + 1, gx, gy, gz))
        if bad:
            issues.append(GcpIssue(k + 1, ln, "; ".join(bad)))
            continue
        col, row = float(nums[3]), float(nums[4])  # type: ignore[arg-type]
        image = tok[5]
        m = FRAME_NAME.match(image)
        problems = []
        cam, frame = "", -1
        if not m:
            problems.append(f"image {image!r} is not a WAMI frame name (frame_<index>_<camera>.png)")
        else:
            frame, cam = int(m.group(1)), m.group(2)
            if cameras is not None and cam not in cameras:
                problems.append(f"camera {cam!r} of image {image!r} is not in the rig")
        why = _check_pixel(col, row, cam, image_size)
        if why:
            problems.append(why)
        if problems:
            issues.append(GcpIssue(k + 1, ln, "; ".join(problems)))
            continue
        raw[-1] = (k + 1, gx, gy, gz, cam, frame, col, row)  # type: ignore[assignment]
    geo_lines = np.array([r[0] for r in raw], dtype=int)
    xy = np.array([[r[1], r[2]] for r in raw]) if raw else np.empty((0, 2))
    try:
        lat, lon = from_projected(xy[:, 0], xy[:, 1], crs) if len(xy) else (np.empty(0), np.empty(0))
    except Exception as e:  # a CRS pyproj cannot invert
        raise CRSError(f"{source}: cannot convert coordinates from {crs.name} to WGS84 ({e})") from e
    geo = pd.DataFrame({"line": geo_lines, "lat_deg": lat, "lon_deg": lon})
    rows: list[dict[str, object]] = []
    for j, r in enumerate(raw):
        if len(r) == 8:
            rows.append(
                {
                    "line": r[0],
                    "camera": r[4],
                    "frame": r[5],
                    "col": r[6],
                    "row": r[7],
                    "lat_deg": float(lat[j]),
                    "lon_deg": float(lon[j]),
                    "h_m": r[3],
                }
            )
    return GcpSet(_frame(rows), issues, crs, geo, source)


def _haversine_km(
    lat1: NDArray[np.float64], lon1: NDArray[np.float64], lat2: float, lon2: float
) -> NDArray[np.float64]:
    p1, p2 = np.radians(lat1), math.radians(lat2)
    dl = np.radians(lon1 - lon2)
    a = np.sin((p2 - p1) / 2) ** 2 + np.cos(p1) * math.cos(p2) * np.sin(dl / 2) ** 2
    return np.asarray(2 * 6371.0 * np.arcsin(np.sqrt(np.clip(a, 0, 1))), dtype=float)


def check_location(gcps: GcpSet, lat_deg: float, lon_deg: float, *, max_km: float = 20.0) -> str | None:
    """Whether the GCPs lie near the imaged area; a message naming the likely cause when not.

    For coordinates in a UTM zone, every other zone (both hemispheres) is tried: when one puts
    the points within ``max_km`` of the images, the header very likely names the wrong zone.

    Returns
    -------
    str or None
        None when the median point is within ``max_km`` of (lat_deg, lon_deg).
    """
    g = gcps.geo_only
    if len(g) == 0:
        return None
    d = float(np.median(_haversine_km(g.lat_deg.to_numpy(), g.lon_deg.to_numpy(), lat_deg, lon_deg)))
    if d <= max_km:
        return None
    msg = (
        f"{gcps.source}: the GCPs are {d:,.0f} km from the imaged area (around {lat_deg:.4f}, {lon_deg:.4f}) "
        f"when read in {gcps.crs.name}"
    )
    if gcps.crs.utm_zone is not None:
        x, y = to_projected(g.lat_deg.to_numpy(), g.lon_deg.to_numpy(), gcps.crs)
        best: tuple[float, str] | None = None
        for south in (False, True):
            for zone in range(1, 61):
                c = CRS.from_epsg((32700 if south else 32600) + zone)
                la, lo = from_projected(x, y, c)
                dz = float(np.median(_haversine_km(np.asarray(la), np.asarray(lo), lat_deg, lon_deg)))
                if best is None or dz < best[0]:
                    best = (dz, f"WGS84 UTM {zone}{'S' if south else 'N'} (EPSG:{c.to_epsg()})")
        if best is not None and best[0] <= max_km:
            msg += f"; read as {best[1]} they are {best[0]:.1f} km away: the CRS header is probably wrong"
    return msg + "; the points were not used"
