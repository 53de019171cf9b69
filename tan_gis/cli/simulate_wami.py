"""``tan simulate wami``: a simulated WAMI scenario (6-camera rig orbiting a procedural world)."""

from __future__ import annotations

from pathlib import Path

import click

from tan_gis.cli._progress import progress_renderer


@click.command("wami")
@click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), required=True)
@click.option("--seed", type=int, default=0, show_default=True, help="Seeds the world, errors and movers.")
@click.option("--frames", "n_frames", type=click.IntRange(1, 10_000), default=20, show_default=True)
@click.option("--altitude-m", type=float, default=5000.0, show_default=True, help="Above the flat ground.")
@click.option(
    "--gsd-m",
    type=float,
    default=4.0,
    show_default=True,
    help="Frame GSD (0.5 = full 3600×2700 px cameras at 5 km).",
)
@click.option("--movers", "n_movers", type=int, default=60, show_default=True)
@click.pass_context
def wami(
    ctx: click.Context,
    out_dir: Path,
    seed: int,
    n_frames: int,
    altitude_m: float,
    gsd_m: float,
    n_movers: int,
) -> None:
    """Write world/, rig.json (nominal), nav.csv (recorded, errors included), frames/, movers_truth.csv."""
    from tan_gis.wami.io import write_wami_scenario
    from tan_gis.wami.scenario import WamiSpec

    spec = WamiSpec(seed=seed, n_frames=n_frames, altitude_m=altitude_m, gsd_m=gsd_m, n_movers=n_movers)
    with progress_renderer(ctx.obj["progress"] if ctx.obj else "none") as progress:
        sc = write_wami_scenario(out_dir, spec, progress=progress)
    click.echo(
        f"{n_frames} frame sets of {len(sc.nominal_rig)} cameras "
        f"({sc.nominal_rig.cameras[0].width}×{sc.nominal_rig.cameras[0].height} px) -> {out_dir}"
    )
