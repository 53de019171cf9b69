"""``tan motion``: ground displacement between two overlapping nadir frames."""

from __future__ import annotations

import json
from pathlib import Path

import click

from tan_gis._errors import FileFormatError, ValidationError

_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


def _read(path: Path):  # type: ignore[no-untyped-def]
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise FileFormatError(f"{path} cannot be read as an image")
    return img


@click.command()
@click.argument("frame_a", type=_FILE)
@click.argument("frame_b", type=_FILE)
@click.option(
    "--camera", "camera_path", type=_FILE, required=True, help="Pinhole camera JSON of both frames."
)
@click.option(
    "--alt-agl-m", type=float, required=True, help="Camera height above the ground at frame A, metres."
)
@click.option(
    "--max-side-px", type=int, default=1200, show_default=True, help="Downscale for speed (0: full size)."
)
@click.option(
    "--json", "as_json", is_flag=True, help="Print JSON: {ok, displacement_m, d_right_m, d_forward_m, …}."
)
def motion(
    frame_a: Path, frame_b: Path, camera_path: Path, alt_agl_m: float, max_side_px: int, as_json: bool
) -> None:
    """Ground displacement from FRAME_A to FRAME_B (metres, in A's camera axes) and rotation."""
    from tan_gis.camera import read_camera
    from tan_gis.camera.pinhole import PinholeCamera
    from tan_gis.navigation.flow import frame_motion

    cam = read_camera(camera_path)
    if not isinstance(cam, PinholeCamera):
        raise ValidationError(f"{camera_path}: motion needs a pinhole camera, got {cam.model_name}")
    m = frame_motion(_read(frame_a), _read(frame_b), cam, alt_agl_m, max_side_px=max_side_px)
    if as_json:
        click.echo(json.dumps(m.as_dict()))
    elif m:
        for k, v in m.as_dict().items():
            if k != "ok":
                click.echo(f"{k:<15} {v:.3f}" if isinstance(v, float) else f"{k:<15} {v}")
    else:
        click.echo(f"no motion: {m.reason}")  # type: ignore[union-attr]
    if not m:
        raise SystemExit(1)
