"""The demo's report: a trajectory map and ``report.md`` / ``report.html`` with the figures and
the headline numbers of ``summary.json`` (all written atomically into the output folder)."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import numpy as np

from tan_gis._atomic import atomic_path, atomic_write_text

__all__ = ["trajectory_map", "write_report"]


def trajectory_map(png: Path, ortho: Path, trajectory_gpkg: Path, truth_csv: Path | None) -> Path:
    """PNG map: the orthophoto, the true and estimated trajectories, accepted and rejected fixes."""
    import geopandas as gpd
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd
    import rasterio
    from rasterio.enums import Resampling

    line = gpd.read_file(trajectory_gpkg, layer="trajectory_line")
    fixes = gpd.read_file(trajectory_gpkg, layer="fixes")
    crs = line.crs
    bx0, by0, bx1, by1 = line.total_bounds
    half = max(bx1 - bx0, (by1 - by0) * 1.3) / 2 * 1.2 + 60.0  # a 1.3:1 window around the flight
    cx, cy = (bx0 + bx1) / 2, (by0 + by1) / 2
    x0, x1, y0, y1 = cx - half, cx + half, cy - half / 1.3, cy + half / 1.3
    pad = 0.0
    with rasterio.open(ortho) as src:
        win = rasterio.windows.from_bounds(x0 - pad, y0 - pad, x1 + pad, y1 + pad, src.transform)
        scale = max(1.0, max(win.width, win.height) / 1400.0)
        img = src.read(
            [1, 2, 3],
            window=win,
            out_shape=(3, int(win.height / scale), int(win.width / scale)),
            resampling=Resampling.average,
            boundless=True,
        )
    fig, ax = plt.subplots(figsize=(9, 7), dpi=110)
    ax.imshow(np.moveaxis(img, 0, -1), extent=(x0 - pad, x1 + pad, y0 - pad, y1 + pad))
    if truth_csv is not None and truth_csv.exists():
        t = pd.read_csv(truth_csv)
        tr = gpd.GeoSeries(gpd.points_from_xy(t.lon_deg, t.lat_deg), crs="EPSG:4326").to_crs(crs)
        ax.plot(tr.x, tr.y, color="white", lw=2.5, label="truth")
    for geom in line.geometry:
        xy = np.asarray(geom.coords)
        ax.plot(xy[:, 0], xy[:, 1], color="#1f77b4", lw=1.6, label="EKF estimate")
    if len(fixes):
        ok = fixes[fixes["accepted"].astype(bool)] if "accepted" in fixes else fixes
        bad = fixes[~fixes["accepted"].astype(bool)] if "accepted" in fixes else fixes.iloc[:0]
        ok = ok[ok.geometry.notna()]
        bad = bad[bad.geometry.notna()]
        ax.scatter(
            ok.geometry.x,
            ok.geometry.y,
            s=28,
            c="#2ca02c",
            edgecolors="k",
            lw=0.5,
            label="fix accepted",
            zorder=3,
        )
        if len(bad):
            ax.scatter(
                bad.geometry.x, bad.geometry.y, s=36, c="#d62728", marker="x", label="fix rejected", zorder=3
            )
    ax.set_title("UAV without GNSS: INS + optical flow + registration fixes (epoch-2 orthophoto)")
    ax.set_xlabel(f"easting (m, {crs.name})")
    ax.set_ylabel("northing (m)")
    handles, labels = ax.get_legend_handles_labels()
    keep = dict(zip(labels, handles, strict=True))
    ax.legend(keep.values(), keep.keys(), loc="lower right", framealpha=0.85)
    ax.ticklabel_format(useOffset=False, style="plain")
    fig.tight_layout()
    with atomic_path(png) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return png


def _fmt(v: Any, unit: str = "", digits: int = 2) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}f}{(' ' + unit) if unit else ''}"
    return f"{v}{(' ' + unit) if unit else ''}"


def _sections(s: dict[str, Any]) -> list[tuple[str, list[tuple[str, str]], list[tuple[str, str]]]]:
    """(title, rows of (what, value), figures of (file, caption))."""
    f, rdb, reg, nav, wami = s["features"], s["reference_db"], s["registration"], s["navigation"], s["wami"]
    rf = f["roads_vs_world_vectors"]
    out = [
        (
            "World",
            [
                (
                    "size",
                    f"{s['world']['size_m'] / 1000:.1f} km at {s['world']['gsd_m']} m/px, CRS {s['world']['crs']}",
                ),
                ("seed", str(s["seed"])),
            ],
            [
                ("world_epoch1.png", "epoch 1 (the reference)"),
                ("world_epoch2.png", "epoch 2 (another season)"),
            ],
        ),
        (
            "Feature extraction (epoch-1 orthophoto vs the world's road vectors, 2 m buffer)",
            [
                (
                    "completeness / correctness / quality",
                    f"{rf['completeness']:.2f} / {rf['correctness']:.2f} / {rf['quality']:.2f}",
                ),
                ("features", ", ".join(f"{v} {k}" for k, v in f["counts"].items())),
            ],
            [],
        ),
        (
            "Reference DBs",
            [
                (
                    f"from {name}",
                    f"{', '.join(f'{v} {k}' for k, v in d['counts'].items())}; {d['size_mb']:.2f} MB; {d['seconds']:.1f} s",
                )
                for name, d in rdb.items()
            ],
            [],
        ),
        (
            "Registration of the flight's epoch-2 frames (priors 30–60 m and ±3° off)",
            [
                (
                    f"{name} DB",
                    f"{d['registered']}/{d['frames']} registered, median error {_fmt(d['median_error_m'], 'm')}, "
                    f"max {_fmt(d['max_error_m'], 'm')}, {d['false_fixes_over_5m']} false fixes (> 5 m), "
                    f"{d['ms_per_frame']:.0f} ms per frame",
                )
                for name, d in reg.items()
            ],
            [],
        ),
        (
            "Navigation without GNSS (INS + optical flow + registration fixes against the vector DB)",
            [
                ("flight", f"{nav['duration_s']:.0f} s, {nav['frames']} frames at 300 m"),
                (
                    "horizontal error, fused",
                    f"RMSE {_fmt(nav.get('rmse_h_m'), 'm')}, max {_fmt(nav.get('max_h_m'), 'm')}",
                ),
                (
                    "horizontal error, INS only",
                    f"RMSE {_fmt(nav.get('ins_only_rmse_h_m'), 'm')}, max {_fmt(nav.get('ins_only_max_h_m'), 'm')}",
                ),
                (
                    "fixes",
                    f"{nav['fixes_accepted']} accepted, {nav['fixes_rejected']} rejected by the NIS gate, {nav['fix_failures']} frames without a fix",
                ),
                (
                    "optical flow",
                    f"{nav['flow_accepted']} accepted, {nav['flow_rejected']} rejected, {nav['flow_failures']} failures",
                ),
            ],
            [
                ("trajectory_map.png", "trajectory and fixes"),
                ("navigation_error.png", "error and 3σ over time"),
            ],
        ),
        (
            "WAMI: 6-camera rig calibrated from the DB, movers geo-corrected (simulated)",
            [
                (
                    "mover error before",
                    f"mean {_fmt(wami['mover_error_mean_m_before'], 'm')}, max {_fmt(wami['mover_error_max_m_before'], 'm')}",
                ),
                (
                    "mover error after",
                    f"mean {_fmt(wami['mover_error_mean_m_after'], 'm')}, max {_fmt(wami['mover_error_max_m_after'], 'm')}",
                ),
                (
                    "correspondences",
                    f"{wami['correspondences']} (consistent across cameras: {wami['consistent']})",
                ),
                ("tracks", str(wami["tracks"])),
                ("thesis, for comparison", "76.95 m before; 1.34–3.32 m full system; expert 8-point 5.07 m"),
            ],
            [("wami/mover_errors.png", "mover error per camera, before and after")],
        ),
    ]
    return out


def write_report(out: Path, summary: dict[str, Any]) -> dict[str, Path]:
    """``report.md`` and ``report.html`` in ``out`` from the demo summary (figures by relative path)."""
    secs = _sections(summary)
    md = [
        "# tan_gis demo report",
        "",
        f"tan_gis {summary['version']}, seed {summary['seed']}, {'quick' if summary['quick'] else 'full'} demo, "
        f"{summary['seconds']:.0f} s. All numbers are measured in this run (simulated world; see "
        "`benchmarks/results.md` for real-data figures).",
        "",
    ]
    body = [
        "<h1>tan_gis demo report</h1>",
        f"<p>{html.escape(md[2])}</p>",
    ]
    for title, rows, figs in secs:
        md += [f"## {title}", "", "| | |", "|---|---|"]
        md += [f"| {a} | {b} |" for a, b in rows]
        md.append("")
        md += [f"![{c}]({p})" for p, c in figs if (out / p).exists()]
        md.append("")
        body.append(f"<h2>{html.escape(title)}</h2><table>")
        body += [f"<tr><th>{html.escape(a)}</th><td>{html.escape(b)}</td></tr>" for a, b in rows]
        body.append("</table>")
        body += [
            f'<figure><img src="{html.escape(p)}" alt="{html.escape(c)}"><figcaption>{html.escape(c)}</figcaption></figure>'
            for p, c in figs
            if (out / p).exists()
        ]
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>tan_gis demo report</title><style>"
        "body{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse}th,td{border:1px solid #ccc;padding:4px 8px;text-align:left}"
        "img{max-width:100%}figure{margin:1em 0}</style></head><body>" + "\n".join(body) + "</body></html>\n"
    )
    atomic_write_text(out / "report.md", "\n".join(md) + "\n")
    atomic_write_text(out / "report.html", page)
    return {"report_md": out / "report.md", "report_html": out / "report.html"}
