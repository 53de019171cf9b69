"""Camera, rig and pose files: JSON (read and write) and JPL ``.cahvor`` text (read and write).

Every malformed file is refused with a :class:`~tan_gis.FileFormatError` (or a
:class:`~tan_gis.CameraModelError` for an impossible camera) naming the file, the key and the
problem. Formats are documented in ``docs/conventions.md``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from tan_gis._atomic import atomic_write_text
from tan_gis._errors import CameraModelError, FileFormatError, ValidationError
from tan_gis.camera.cahvor import CAHVORCamera
from tan_gis.camera.ground import CameraModel
from tan_gis.camera.mount import NADIR, Mount
from tan_gis.camera.pinhole import PinholeCamera
from tan_gis.camera.rig import CameraRig
from tan_gis.frames.pose import Pose

__all__ = [
    "SENSOR_WIDTH_MM",
    "camera_from_dict",
    "camera_from_exif",
    "camera_to_dict",
    "read_camera",
    "read_pose",
    "read_poses_csv",
    "read_rig",
    "write_camera",
    "write_pose",
    "write_poses_csv",
    "write_rig",
]

_DISTORTION_KEYS = ("k1", "k2", "p1", "p2", "k3")
_COMMON_KEYS = {"model", "width", "height", "mount", "name"}
_CAMERA_KEYS = {
    "pinhole": _COMMON_KEYS | {"fx", "fy", "cx", "cy", "distortion"},
    "cahvor": _COMMON_KEYS | {"C", "A", "H", "V", "O", "R"},
    "cahv": _COMMON_KEYS | {"C", "A", "H", "V"},
}


def _load_json(path: Path, what: str) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileFormatError(f"{what} file {path} does not exist") from None
    except IsADirectoryError:
        raise FileFormatError(f"{what} file {path} is a directory, not a file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise FileFormatError(f"{what} file {path} cannot be read: {e}") from e
    if not text.strip():
        raise FileFormatError(f"{what} file {path} is empty; expected a JSON object")
    try:
        return json.loads(text)
    except RecursionError:
        raise FileFormatError(f"{what} file {path} is nested too deeply to be a {what} file") from None
    except json.JSONDecodeError as e:
        raise FileFormatError(
            f"{what} file {path} is not valid JSON: {e.msg} at line {e.lineno}, column {e.colno}"
        ) from e


def _number(d: Mapping[str, Any], key: str, src: str, default: float | None = None) -> float:
    if key not in d:
        if default is not None:
            return default
        raise FileFormatError(f"{src}: key {key!r} is missing")
    value = d[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FileFormatError(f"{src}: {key!r} must be a number, got {value!r}")
    try:
        f = float(value)
    except OverflowError:
        raise FileFormatError(
            f"{src}: {key!r} = {str(value)[:20]}… is too large to be a number of this kind"
        ) from None
    if not math.isfinite(f):
        raise FileFormatError(f"{src}: {key!r} must be finite, got {value!r}")
    return f


def _integer(d: Mapping[str, Any], key: str, src: str) -> int:
    if key not in d:
        raise FileFormatError(f"{src}: key {key!r} is missing")
    value = d[key]
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise FileFormatError(f"{src}: {key!r} must be a positive whole number of pixels, got {value!r}")
    return value


def _vector(
    d: Mapping[str, Any], key: str, src: str, default: tuple[float, float, float] | None = None
) -> tuple[float, float, float]:
    if key not in d:
        if default is not None:
            return default
        raise FileFormatError(f"{src}: key {key!r} is missing")
    value = d[key]
    if not isinstance(value, list) or len(value) != 3:
        raise FileFormatError(f"{src}: {key!r} must be a list of 3 numbers, got {value!r}")
    out = []
    for i, x in enumerate(value):
        if isinstance(x, bool) or not isinstance(x, int | float):
            raise FileFormatError(f"{src}: {key}[{i}] must be a finite number, got {x!r}")
        try:
            fx = float(x)
        except OverflowError:
            fx = math.inf
        if not math.isfinite(fx):
            raise FileFormatError(f"{src}: {key}[{i}] must be a finite number, got {str(x)[:20]}")
        out.append(fx)
    return out[0], out[1], out[2]


def _mount_from(value: Any, src: str) -> Mount:
    if value is None or value == "nadir":
        return NADIR
    if value == "identity":
        return Mount(base="identity")
    if not isinstance(value, Mapping):
        raise FileFormatError(
            f'{src}: \'mount\' must be "nadir", "identity" or an object of angles, got {value!r}'
        )
    unknown = set(value) - {"roll_deg", "pitch_deg", "yaw_deg", "base", "lever_arm_m"}
    if unknown:
        raise FileFormatError(f"{src}: unknown mount key(s) {sorted(unknown)}")
    base = value.get("base", "nadir")
    if base not in ("nadir", "identity"):
        raise FileFormatError(f'{src}: mount \'base\' must be "nadir" or "identity", got {base!r}')
    return Mount(
        roll_deg=_number(value, "roll_deg", f"{src} mount", 0.0),
        pitch_deg=_number(value, "pitch_deg", f"{src} mount", 0.0),
        yaw_deg=_number(value, "yaw_deg", f"{src} mount", 0.0),
        base=base,
        lever_arm_m=_vector(value, "lever_arm_m", f"{src} mount", (0.0, 0.0, 0.0)),
    )


def _mount_to(m: Mount) -> Any:
    if m == NADIR:
        return "nadir"
    if m == Mount(base="identity"):
        return "identity"
    out: dict[str, Any] = {"roll_deg": m.roll_deg, "pitch_deg": m.pitch_deg, "yaw_deg": m.yaw_deg}
    if m.base != "nadir":
        out["base"] = m.base
    if m.lever_arm_m != (0.0, 0.0, 0.0):
        out["lever_arm_m"] = list(m.lever_arm_m)
    return out


def camera_from_dict(d: Any, *, source: str = "camera") -> PinholeCamera | CAHVORCamera:
    """Build a camera model from its JSON object; ``source`` names it in error messages."""
    if not isinstance(d, Mapping):
        raise FileFormatError(f"{source}: a camera must be a JSON object, got {type(d).__name__}")
    model = d.get("model")
    name = d.get("name", "")
    if not isinstance(name, str):
        raise FileFormatError(f"{source}: 'name' must be a string, got {name!r}")
    allowed = _CAMERA_KEYS.get(str(model))
    if allowed is not None:
        unknown = set(d) - allowed
        if unknown:
            raise FileFormatError(
                f"{source}: unknown key(s) {sorted(unknown)} for a {model} camera; expected any of {sorted(allowed)}"
            )
    mount = _mount_from(d.get("mount"), source)
    try:
        if model == "pinhole":
            dist = d.get("distortion", {})
            if not isinstance(dist, Mapping):
                raise FileFormatError(f"{source}: 'distortion' must be an object of k1, k2, p1, p2, k3")
            unknown = set(dist) - set(_DISTORTION_KEYS)
            if unknown:
                raise FileFormatError(
                    f"{source}: unknown distortion key(s) {sorted(unknown)}; expected {list(_DISTORTION_KEYS)}"
                )
            coeffs = {k: _number(dist, k, f"{source} distortion", 0.0) for k in _DISTORTION_KEYS}
            return PinholeCamera(
                _integer(d, "width", source),
                _integer(d, "height", source),
                _number(d, "fx", source),
                _number(d, "fy", source),
                _number(d, "cx", source),
                _number(d, "cy", source),
                **coeffs,
                mount=mount,
                name=name,
            )
        if model == "cahvor" or model == "cahv":
            return CAHVORCamera(
                _integer(d, "width", source),
                _integer(d, "height", source),
                C=_vector(d, "C", source),
                A=_vector(d, "A", source),
                H=_vector(d, "H", source),
                V=_vector(d, "V", source),
                O=_vector(d, "O", source, _vector(d, "A", source)),
                R=_vector(d, "R", source, (0.0, 0.0, 0.0)),
                mount=mount,
                name=name,
            )
    except CameraModelError as e:
        raise CameraModelError(f"{source}: {e}") from e
    raise FileFormatError(f'{source}: \'model\' must be "pinhole" or "cahvor", got {model!r}')


def camera_to_dict(cam: CameraModel) -> dict[str, Any]:
    """The JSON object of a camera model (inverse of :func:`camera_from_dict`)."""
    out: dict[str, Any]
    if isinstance(cam, PinholeCamera):
        out = {
            "model": "pinhole",
            "width": cam.width,
            "height": cam.height,
            "fx": cam.fx,
            "fy": cam.fy,
            "cx": cam.cx,
            "cy": cam.cy,
            "distortion": {k: getattr(cam, k) for k in _DISTORTION_KEYS},
        }
    elif isinstance(cam, CAHVORCamera):
        out = {"model": "cahvor", "width": cam.width, "height": cam.height}
        out.update({k: list(getattr(cam, k)) for k in ("C", "A", "H", "V", "O", "R")})
    else:
        raise ValidationError(f"cannot serialise camera of type {type(cam).__name__}")
    out["mount"] = _mount_to(cam.mount)
    if cam.name:
        out["name"] = cam.name
    return out


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _read_cahvor_text(path: Path) -> CAHVORCamera:
    """Parse a JPL ``.cahvor`` file: ``Key = values`` lines, ``#`` comments."""
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as e:
        raise FileFormatError(f"CAHVOR file {path} cannot be read: {e}") from e
    fields: dict[str, list[float]] = {}
    model_line = ""
    block = False  # inside a multi-line numeric block such as the covariance "S ="
    for lineno, raw in enumerate(lines, 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if "=" not in line:
            if block and all(_is_number(tok) for tok in line.split()):
                continue  # covariance rows: not used
            raise FileFormatError(
                f"CAHVOR file {path}, line {lineno}: expected 'Key = values', got {raw.strip()!r}"
            )
        key, value = (s.strip() for s in line.split("=", 1))
        block = key in ("S", "S internal") or not value
        if key.lower() == "model":
            model_line = value
            continue
        if key in ("E", "L", "P") or key.startswith("E"):
            raise FileFormatError(
                f"CAHVOR file {path}, line {lineno}: a {key} vector means a CAHVORE/fisheye model, which is not supported"
            )
        if key in ("C", "A", "H", "V", "O", "R", "Dimensions"):
            try:
                fields[key] = [float(x) for x in value.split()]
            except ValueError:
                raise FileFormatError(
                    f"CAHVOR file {path}, line {lineno}: {key} has a non-numeric value {value!r}"
                ) from None
    if model_line and "CAHVORE" in model_line.upper():
        raise FileFormatError(
            f"CAHVOR file {path}: CAHVORE (fisheye) models are not supported, only CAHV and CAHVOR"
        )
    for key in ("C", "A", "H", "V"):
        if key not in fields:
            raise FileFormatError(f"CAHVOR file {path}: the {key} vector is missing")
    for key in ("C", "A", "H", "V", "O", "R"):
        if key in fields and len(fields[key]) != 3:
            raise FileFormatError(f"CAHVOR file {path}: {key} must have 3 numbers, got {len(fields[key])}")
    dims = fields.get("Dimensions")
    if dims is None or len(dims) != 2 or not all(math.isfinite(d) and d > 0 and d == int(d) for d in dims):
        raise FileFormatError(
            f"CAHVOR file {path}: 'Dimensions = width height' is missing or invalid ({dims})"
        )
    vec = {k: (fields[k][0], fields[k][1], fields[k][2]) for k in fields if k != "Dimensions"}
    try:
        return CAHVORCamera(
            int(dims[0]),
            int(dims[1]),
            C=vec["C"],
            A=vec["A"],
            H=vec["H"],
            V=vec["V"],
            O=vec.get("O", vec["A"]),
            R=vec.get("R", (0.0, 0.0, 0.0)),
            name=path.stem,
        )
    except CameraModelError as e:
        raise CameraModelError(f"CAHVOR file {path}: {e}") from e


def read_camera(path: str | Path) -> PinholeCamera | CAHVORCamera:
    """Read a camera file: JSON (pinhole or CAHVOR) or a JPL ``.cahvor``/``.cahv`` text file.

    Returns a model with ``project(points)`` ``(N, 3) → (N, 2)`` and ``unproject(pixels)``
    ``(N, 2) → (N, 3)`` unit rays, in the model's reference frame.
    """
    path = Path(path)
    if path.suffix.lower() in (".cahvor", ".cahv"):
        if not path.exists():
            raise FileFormatError(f"CAHVOR file {path} does not exist")
        return _read_cahvor_text(path)
    return camera_from_dict(_load_json(path, "camera"), source=f"camera file {path}")


def write_camera(cam: CameraModel, path: str | Path) -> None:
    """Write a camera model: ``.cahvor`` suffix → JPL text (CAHVOR models only), else JSON."""
    path = Path(path)
    if path.suffix.lower() in (".cahvor", ".cahv"):
        if not isinstance(cam, CAHVORCamera):
            raise ValidationError(f"{path}: only CAHVOR models can be written as .cahvor; convert first")
        if cam.mount != NADIR:
            raise ValidationError(
                f"{path}: the .cahvor format has no place for the camera mount {_mount_to(cam.mount)!r}; write JSON instead"
            )
        lines = [
            "# written by tan_gis",
            "Model = CAHVOR = perspective, distortion",
            f"Dimensions = {cam.width} {cam.height}",
        ]
        lines += [
            f"{k} = " + " ".join(f"{x:.15g}" for x in getattr(cam, k)) for k in ("C", "A", "H", "V", "O", "R")
        ]
        lines += [f"Hs = {cam.hs:.15g}", f"Hc = {cam.hc:.15g}", f"Vs = {cam.vs:.15g}", f"Vc = {cam.vc:.15g}"]
        atomic_write_text(path, "\n".join(lines) + "\n")
        return
    atomic_write_text(path, json.dumps(camera_to_dict(cam), indent=2) + "\n")


def read_rig(path: str | Path) -> CameraRig:
    """Read a rig JSON: ``{"name": ..., "cameras": [camera, ...]}`` or a bare list of cameras."""
    path = Path(path)
    data = _load_json(path, "rig")
    name = ""
    if isinstance(data, Mapping):
        name = data.get("name", "")
        data = data.get("cameras")
    if not isinstance(data, list) or not data:
        raise FileFormatError(f"rig file {path}: expected a non-empty list of cameras under 'cameras'")
    cams = []
    for i, c in enumerate(data):
        cam = camera_from_dict(c, source=f"rig file {path}, camera {i}")
        if not cam.name:
            cam = type(cam)(**{**cam.__dict__, "name": f"cam{i + 1}"})
        cams.append(cam)
    try:
        return CameraRig(tuple(cams), name=str(name))
    except ValidationError as e:
        raise FileFormatError(f"rig file {path}: {e}") from e


def write_rig(rig: CameraRig, path: str | Path) -> None:
    """Write a rig as JSON (see :func:`read_rig`)."""
    data = {"name": rig.name, "cameras": [camera_to_dict(c) for c in rig.cameras]}
    atomic_write_text(path, json.dumps(data, indent=2) + "\n")


_POSE_KEYS = ("lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg")


def pose_from_dict(d: Any, *, source: str = "pose") -> Pose:
    """Build a :class:`Pose` from ``{"lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg"}``."""
    if not isinstance(d, Mapping):
        raise FileFormatError(f"{source}: a pose must be a JSON object, got {type(d).__name__}")
    values = {k: _number(d, k, source) for k in _POSE_KEYS}
    try:
        return Pose(**values)
    except ValidationError as e:
        raise FileFormatError(f"{source}: {e}") from e


def read_pose(path: str | Path) -> Pose:
    """Read a pose JSON; ``alt_m`` is the ellipsoidal height in metres."""
    path = Path(path)
    return pose_from_dict(_load_json(path, "pose"), source=f"pose file {path}")


def write_pose(pose: Pose, path: str | Path) -> None:
    """Write a pose JSON."""
    atomic_write_text(path, json.dumps({k: getattr(pose, k) for k in _POSE_KEYS}, indent=2) + "\n")


POSES_CSV_COLUMNS = ("time_s", *_POSE_KEYS)


def read_poses_csv(path: str | Path) -> tuple[list[float], list[Pose]]:
    """Read a poses CSV: header ``time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg``.

    Extra columns are ignored. Every bad line is reported (line number, column, value) in one
    :class:`FileFormatError` rather than stopping at the first.

    Returns
    -------
    times_s, poses : list of float, list of Pose
    """
    from tan_gis._csvio import raise_problems, read_table

    rows, problems = read_table(path, "poses", POSES_CSV_COLUMNS, POSES_CSV_COLUMNS)
    times: list[float] = []
    poses: list[Pose] = []
    for lineno, _, values in rows:
        try:
            poses.append(Pose(**{k: values[k] for k in _POSE_KEYS}))
            times.append(values["time_s"])
        except ValidationError as e:
            problems.append(f"line {lineno}: {e}")
    raise_problems(path, "poses", problems, n_rows=len(poses))
    return times, poses


def write_poses_csv(
    path: str | Path, times_s: list[float], poses: list[Pose], *, files: list[str] | None = None
) -> None:
    """Write poses as CSV (``file`` first when given, then :data:`POSES_CSV_COLUMNS`)."""
    cols = (["file"] if files is not None else []) + list(POSES_CSV_COLUMNS)
    lines = [",".join(cols)]
    for k, (t, p) in enumerate(zip(times_s, poses, strict=True)):
        vals = [
            f"{t:.6f}",
            f"{p.lat_deg:.10f}",
            f"{p.lon_deg:.10f}",
            f"{p.alt_m:.4f}",
            f"{p.roll_deg:.6f}",
            f"{p.pitch_deg:.6f}",
            f"{p.yaw_deg:.6f}",
        ]
        lines.append(",".join(([files[k]] if files is not None else []) + vals))
    atomic_write_text(path, "\n".join(lines) + "\n")


#: Sensor widths (mm) of camera models whose EXIF does not say it, by EXIF ``Model``.
SENSOR_WIDTH_MM: dict[str, float] = {
    "FC350": 6.17,  # DJI Phantom 3 Advanced/Professional, 1/2.3" CMOS
    "FC330": 6.17,  # DJI Phantom 4
    "FC6310": 13.2,  # DJI Phantom 4 Pro, 1"
    "FC220": 6.17,  # DJI Mavic Pro
}


def camera_from_exif(path: str | Path, *, sensor_width_mm: float | None = None) -> PinholeCamera:
    """A distortion-free pinhole camera from a photo's EXIF focal length and image size.

    The sensor width comes from ``sensor_width_mm``, else from :data:`SENSOR_WIDTH_MM` by the
    EXIF model, else from the 35 mm-equivalent focal length (36 mm × f / f35, less exact).
    Pixels are square; the principal point is the image centre. The camera is named after the
    EXIF model.
    """
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    try:
        with Image.open(path) as im:
            width, height = im.size
            exif = im.getexif()
    except FileNotFoundError:
        raise FileFormatError(f"image {path} does not exist") from None
    except (UnidentifiedImageError, OSError) as e:
        raise FileFormatError(f"image {path} cannot be read as an image: {e}") from e
    sub = exif.get_ifd(0x8769)  # the Exif sub-IFD holds FocalLength
    model = str(exif.get(0x0110, "")).strip().strip("\x00")
    focal = sub.get(0x920A)
    if focal is None or float(focal) <= 0:
        raise FileFormatError(f"image {path}: no EXIF FocalLength; give the camera as a JSON file instead")
    focal_mm = float(focal)
    if sensor_width_mm is None:
        sensor_width_mm = SENSOR_WIDTH_MM.get(model)
    if sensor_width_mm is None:
        f35 = sub.get(0xA405)
        if not f35:
            raise FileFormatError(
                f"image {path}: camera model {model!r} has no known sensor width and no 35 mm-equivalent focal length; "
                "pass sensor_width_mm"
            )
        sensor_width_mm = 36.0 * focal_mm / float(f35)
    return PinholeCamera.from_sensor(focal_mm, sensor_width_mm, width, height, name=model or path.stem)
