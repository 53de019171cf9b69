"""Frame-to-frame motion: synthetic shifts with a known answer, and the real Toledo frames."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from tan_gis.camera import PinholeCamera, read_camera
from tan_gis.cli.motion import motion
from tan_gis.navigation import LocalNED
from tan_gis.navigation.flow import frame_motion
from tests.conftest import ROOT, shared_file


def _texture(h: int, w: int, seed: int = 0) -> np.ndarray:
    import cv2

    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), 2.0)
    return np.asarray(255 * (img - img.min()) / np.ptp(img), dtype=np.uint8)


def test_known_shift_gives_known_displacement() -> None:
    big = _texture(700, 900)
    cam = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)
    a = big[100:580, 100:740]
    b = big[100 - 30 : 580 - 30, 100 + 40 : 740 + 40]  # B is 40 px right and 30 px up of A
    m = frame_motion(a, b, cam, 250.0)
    assert m
    assert m.d_right_m == pytest.approx(40 * 250 / 500, abs=0.1)
    assert m.d_forward_m == pytest.approx(30 * 250 / 500, abs=0.1)
    assert abs(m.rotation_deg) < 0.1 and m.n_inliers > 50


def test_featureless_frames_fail_with_a_reason() -> None:
    cam = PinholeCamera(320, 240, 300.0, 300.0, 159.5, 119.5)
    flat = np.full((240, 320), 90, np.uint8)
    m = frame_motion(flat, flat, cam, 100.0)
    assert not m and "features" in m.reason


@pytest.mark.realdata
def test_toledo_consecutive_frames_match_gps() -> None:
    """4 same-pass pairs of the real DJI survey agree with GPS within 3 m (of 20–35 m).

    The median over all 17 same-pass pairs (1.35 m, under the 1.5 m target) is measured by
    ``benchmarks/bench_navigation.py``; this subset is kept small for speed.
    """
    import cv2

    meta = pd.read_csv(shared_file("drone_toledo/frames_metadata.csv"))
    cam = read_camera(ROOT / "examples" / "cameras" / "dji_fc350.json")
    fr = LocalNED(float(meta.lat[0]), float(meta.lon[0]), 0.0)
    ned = fr.from_geodetic(meta.lat.to_numpy(), meta.lon.to_numpy(), np.zeros(len(meta)))
    errs = []
    for i in (0, 4, 9, 17):  # DJI_0061/65/70/78: pairs of the same pass (checked in the benchmark)
        a = cv2.imread(str(shared_file(f"drone_toledo/{meta.file[i]}")), cv2.IMREAD_GRAYSCALE)
        b = cv2.imread(str(shared_file(f"drone_toledo/{meta.file[i + 1]}")), cv2.IMREAD_GRAYSCALE)
        m = frame_motion(a, b, cam, float(meta.gps_alt_m[i]), max_side_px=1200)  # type: ignore[arg-type]
        assert m, m
        errs.append(m.displacement_m - float(np.hypot(*(ned[i + 1, :2] - ned[i, :2]))))
        assert abs(m.rotation_deg) < 5.0  # same pass: the heading barely changes
    assert np.max(np.abs(errs)) <= 3.0


def test_cli_json(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import cv2

    from tan_gis.camera import write_camera

    big = _texture(700, 900, seed=2)
    cv2.imwrite(str(tmp_path / "a.png"), big[100:580, 100:740])
    cv2.imwrite(str(tmp_path / "b.png"), big[120:600, 60:700])
    write_camera(PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5), tmp_path / "cam.json")
    args = [str(tmp_path / "a.png"), str(tmp_path / "b.png"), "--camera", str(tmp_path / "cam.json")]
    r = CliRunner().invoke(motion, [*args, "--alt-agl-m", "100", "--json"])
    assert r.exit_code == 0, r.output
    import json

    out = json.loads(r.output)
    assert out["ok"] is True
    assert out["d_right_m"] == pytest.approx(-40 * 100 / 500, abs=0.1)
    assert out["d_forward_m"] == pytest.approx(-20 * 100 / 500, abs=0.1)
    flat = tmp_path / "flat.png"
    cv2.imwrite(str(flat), np.full((480, 640), 80, np.uint8))
    r = CliRunner().invoke(motion, [str(flat), str(flat), *args[2:], "--alt-agl-m", "100", "--json"])
    assert r.exit_code == 1 and json.loads(r.output)["ok"] is False


@pytest.mark.parametrize("value", [-1, 5])
def test_a_bad_downscale_is_refused(value: int) -> None:
    from tan_gis._errors import ValidationError

    cam = PinholeCamera(64, 48, 60.0, 60.0, 31.5, 23.5, name="tiny")
    img = np.zeros((48, 64, 3), np.uint8)
    with pytest.raises(ValidationError, match=r"max_side_px \(--max-side-px\) must be 0 \(full size\)"):
        frame_motion(img, img, cam, 100.0, max_side_px=value)
