"""``tan demo``: run the main job on the embedded default world."""

from __future__ import annotations

from pathlib import Path

import click

from tan_gis.cli._progress import progress_renderer


@click.command()
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("tan_demo_output"),
    show_default=True,
    help="Output folder.",
)
@click.option("--quick", is_flag=True, help="Coarser, faster run of the same stages (used by the tests).")
@click.option(
    "--world-size-km",
    type=click.FloatRange(0.6, 10.0),
    help="Side of the procedural world (default 3 km, 1 km with --quick).",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of every random generator.")
@click.pass_context
def demo(ctx: click.Context, out_dir: Path, quick: bool, world_size_km: float | None, seed: int) -> None:
    """Run every stage on the embedded default world and write the outputs.

    The world, a flight over it with its frames, feature extraction, reference DBs from the
    world's vectors and from its imagery, registration of the frames, navigation without GNSS
    (INS + optical flow + registration fixes), a WAMI rig calibrated from the DB with movers
    geo-corrected, terrain and camera footprints; then report.md/report.html, figures and a QGIS
    project.
    """
    from tan_gis.demo import run_demo

    with progress_renderer(ctx.obj["progress"]) as progress:
        result = run_demo(out_dir, quick=quick, world_size_km=world_size_km, seed=seed, progress=progress)
    s = result.summary
    rig = s["wami_rig"]
    w, fl = s["world"], s["flight"]
    click.echo(
        f"world        {w['size_m'] / 1000:.1f} × {w['size_m'] / 1000:.1f} km at {w['gsd_m']} m/px ({w['crs']}), two epochs, "
        f"{w['notes']['lakes']} lakes, a {w['notes']['star_branches']}-branch junction; built in {w['seconds']:.1f} s"
    )
    fe = s["features"]
    rs = fe["roads_vs_world_vectors"]
    click.echo(
        f"features     {fe['counts']['intersections']} intersections, {fe['counts']['road_centrelines']} centrelines, "
        f"{fe['counts']['water_bodies']} water bodies from the epoch-1 ortho in {fe['seconds']:.1f} s; roads vs the world's "
        f"vectors: completeness {rs['completeness']:.2f}, correctness {rs['correctness']:.2f}, quality {rs['quality']:.2f}"
    )
    click.echo(
        f"flight       {fl['frames']} frames over epoch 2 at {fl['alt_agl_m']:.0f} m AGL, {fl['ms_per_frame']:.0f} ms per frame"
    )
    for name, d in s["reference_db"].items():
        c = d["counts"]
        click.echo(
            f"ref DB       from {name}: {c['intersections']} intersections, {c['road_centrelines']} centrelines, "
            f"{c['water_bodies']} water bodies; {d['size_mb']:.2f} MB in {d['seconds']:.1f} s"
        )
    for name, d in s["registration"].items():
        med = "–" if d["median_error_m"] is None else f"{d['median_error_m']:.2f} m"
        click.echo(
            f"register     {d['registered']}/{d['frames']} frames to the {name} DB from priors {d['prior_error_m']} m off: "
            f"median error {med}, {d['false_fixes_over_5m']} false fixes, {d['ms_per_frame']:.0f} ms per frame"
        )
    nav = s["navigation"]
    click.echo(
        f"navigate     {nav['duration_s']:.0f} s without GNSS: RMSE {nav['rmse_h_m']:.2f} m with flow + "
        f"{nav['fixes_accepted']} registration fixes ({nav['fixes_rejected']} rejected) vs {nav['ins_only_rmse_h_m']:.2f} m INS only"
    )
    wm = s["wami"]
    click.echo(
        f"wami         movers {wm['mover_error_mean_m_before']:.1f} m → {wm['mover_error_mean_m_after']:.2f} m mean after "
        f"calibrating the rig from {wm['correspondences']} DB correspondences; {wm['tracks']} tracks"
    )
    click.echo(
        f"terrain      {s['terrain']['cells'][1]}×{s['terrain']['cells'][0]} cells of {s['terrain']['cell_m']:.0f} m, "
        f"{s['terrain']['height_range_m'][0]:.0f}–{s['terrain']['height_range_m'][1]:.0f} m"
    )
    cam = s["uav_camera"]
    click.echo(
        f"uav camera   DJI FC350 at 120 m AGL: footprint {cam['footprint_area_m2']:.0f} m²; "
        f"pinhole→CAHVOR residual {cam['pinhole_to_cahvor_max_px']:.1e} px, back {cam['cahvor_to_pinhole_max_px']:.1e} px"
    )
    click.echo(
        f"wami rig     {rig['cameras']} cameras at 5 km AGL: union {rig['union_area_km2']:.2f} km², "
        f"extent {rig['union_extent_m'][0]:.0f} × {rig['union_extent_m'][1]:.0f} m, overlap {100 * rig['overlap_fraction']:.1f} %, "
        f"GSD {min(rig['gsd_centre_m']):.2f}–{max(rig['gsd_centre_m']):.2f} m"
    )
    for fp in s["footprints"]:
        click.echo(
            f"  {fp['platform']:<5} {fp['camera_id']:<10} footprint {fp['area_m2'] / 1e6:7.4f} km²  GSD {fp['gsd_centre_m']:.3f} m/px"
        )
    click.echo(f"outputs      {result.out_dir.resolve()}  ({s['seconds']:.1f} s)")
    for name, path in result.outputs.items():
        click.echo(f"  {name:<11} {path}")
