from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tan_gis._errors import CameraModelError, FileFormatError, ValidationError
from tan_gis.camera import (
    CAHVORCamera,
    Mount,
    PinholeCamera,
    read_camera,
    read_pose,
    read_rig,
    tiled_rig,
    write_camera,
    write_pose,
    write_rig,
)
from tan_gis.frames import Pose

PIN = PinholeCamera(
    2400, 1800, 1404.2, 1404.2, 1199.5, 899.5, k1=-0.01, p2=1e-4, mount=Mount(pitch_deg=5.0), name="dji"
)
CAHVOR = CAHVORCamera(
    1024,
    768,
    C=(1.0, 2.0, 3.0),
    A=(0.0, 0.0, 1.0),
    H=(800.0, 0.0, 511.5),
    V=(0.0, 800.0, 383.5),
    O=(0.0, 0.0, 1.0),
    R=(0.0, -0.1, 0.01),
    mount=Mount(base="identity"),
)

# A model in the JPL text layout, as written by JPL/MIPL and mrcal tools: comments, the covariance
# block S and the derived Hs/Hc/Vs/Vc/Theta lines, which the reader ignores.
JPL_TEXT = """# CAHVOR model of a navcam, left eye
Model = CAHVOR = perspective, distortion

Dimensions = 1024 1024

C =      0.442893      0.028412     -1.331283
A =      0.992967      0.034675      0.113203
H =    467.383478   1163.018182     59.856772
V =    378.893728     11.229546   1196.801692
O =      0.993034      0.035545      0.112336
R =      0.000001    -0.000105     0.000137

S =
   1.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0

Hs    =  1146.0
Hc    =   511.2
Vs    =  1146.2
Vc    =   512.1
Theta =    -1.5708
"""


def test_json_round_trips(tmp_path: Path) -> None:
    for cam in (PIN, CAHVOR):
        path = tmp_path / f"{cam.model_name}.json"
        write_camera(cam, path)
        assert read_camera(path) == cam
    pose = Pose(41.59, -83.72, 310.0, 1.0, -2.0, 187.5)
    write_pose(pose, tmp_path / "pose.json")
    assert read_pose(tmp_path / "pose.json") == pose
    rig = tiled_rig()
    write_rig(rig, tmp_path / "rig.json")
    assert read_rig(tmp_path / "rig.json") == rig


def test_cahvor_text_round_trip(tmp_path: Path) -> None:
    nadir = CAHVORCamera(**{**CAHVOR.__dict__, "mount": Mount()})
    write_camera(nadir, tmp_path / "cam.cahvor")
    back = read_camera(tmp_path / "cam.cahvor")
    assert isinstance(back, CAHVORCamera)
    for k in "CAHVOR":
        np.testing.assert_allclose(getattr(back, k), getattr(CAHVOR, k), atol=1e-12)
    with pytest.raises(ValidationError, match="no place for the camera mount"):
        write_camera(CAHVOR, tmp_path / "mounted.cahvor")  # the text format would lose the mount
    assert not (tmp_path / "mounted.cahvor").exists()


def test_reads_jpl_layout(tmp_path: Path) -> None:
    path = tmp_path / "navcam.cahvor"
    path.write_text(JPL_TEXT)
    cam = read_camera(path)
    assert isinstance(cam, CAHVORCamera) and (cam.width, cam.height) == (1024, 1024)
    assert cam.hs == pytest.approx(1146.0, abs=0.01) and cam.vc == pytest.approx(512.1, abs=0.01)
    uv = np.array([[10.0, 20.0], [511.0, 512.0], [1000.0, 900.0]])
    np.testing.assert_allclose(cam.project(cam.center + 5 * cam.unproject(uv)), uv, atol=1e-8)


def test_minimal_pinhole_json_defaults(tmp_path: Path) -> None:
    path = tmp_path / "cam.json"
    path.write_text(
        json.dumps(
            {"model": "pinhole", "width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 319.5, "cy": 239.5}
        )
    )
    cam = read_camera(path)
    assert isinstance(cam, PinholeCamera) and not cam.has_distortion and cam.mount == Mount()


@pytest.mark.parametrize(
    ("content", "error", "match"),
    [
        ("{not json", FileFormatError, "not valid JSON"),
        (
            '{"model": "pinhole", "width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 320}',
            FileFormatError,
            "'cy' is missing",
        ),
        (
            '{"model": "pinhole", "width": 640, "height": 480, "fx": "500", "fy": 500, "cx": 320, "cy": 240}',
            FileFormatError,
            "'fx' must be a number",
        ),
        (
            '{"model": "pinhole", "width": 640, "height": 480, "fx": NaN, "fy": 500, "cx": 320, "cy": 240}',
            FileFormatError,
            "'fx' must be finite",
        ),
        (
            '{"model": "pinhole", "width": 640, "height": 480, "fx": 0, "fy": 500, "cx": 320, "cy": 240}',
            CameraModelError,
            "focal length fx",
        ),
        (
            '{"model": "pinhole", "width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 9000, "cy": 240}',
            CameraModelError,
            "principal point cx",
        ),
        (
            '{"model": "pinhole", "width": -1, "height": 480, "fx": 500, "fy": 500, "cx": 320, "cy": 240}',
            FileFormatError,
            "'width' must be a positive",
        ),
        (
            '{"model": "pinhole", "width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 320, "cy": 240, "distortion": {"k9": 1}}',
            FileFormatError,
            "unknown distortion key",
        ),
        (
            '{"model": "pinhole", "width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 320, "cy": 240, "mount": "sideways"}',
            FileFormatError,
            "'mount' must be",
        ),
        ('{"model": "fisheye"}', FileFormatError, "'model' must be"),
        (
            '{"model": "cahvor", "width": 64, "height": 48, "C": [0, 0, 0], "A": [0, 0, 1], "H": [50, 0, 32], "V": [10, 50, 24]}',
            CameraModelError,
            "not orthogonal",
        ),
        (
            '{"model": "cahvor", "width": 64, "height": 48, "C": [0, 0], "A": [0, 0, 1], "H": [50, 0, 32], "V": [0, 50, 24]}',
            FileFormatError,
            "'C' must be a list of 3",
        ),
        ("[1, 2, 3]", FileFormatError, "must be a JSON object"),
        ("", FileFormatError, "is empty"),
        ("[" * 100_000, FileFormatError, "nested too deeply"),
        (
            '{"model": "pinhole", "width": 640, "height": 480, "fx": 1'
            + "0" * 400
            + ', "fy": 500, "cx": 320, "cy": 240}',
            FileFormatError,
            "too large",
        ),
        (
            '{"model": "pinhole", "width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 320, "cy": 240, "distorsion": {"k1": -0.2}}',
            FileFormatError,
            "unknown key.*distorsion",
        ),
        (
            '{"model": "cahvor", "width": 64, "height": 48, "C": [0, 0, 1e999], "A": [0, 0, 1], "H": [50, 0, 32], "V": [0, 50, 24]}',
            FileFormatError,
            r"C\[2\] must be a finite number",
        ),
    ],
)
def test_bad_camera_files(tmp_path: Path, content: str, error: type[Exception], match: str) -> None:
    path = tmp_path / "bad_camera.json"
    path.write_text(content)
    with pytest.raises(error, match=match) as info:
        read_camera(path)
    assert "bad_camera.json" in str(info.value)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("Dimensions = 10 10\nC = 0 0 0\nA = 0 0 1\nH = 5 0 4.5\n", "the V vector is missing"),
        ("Dimensions = 10 10\nC = 0 0 0\nA = 0 0 1\nH = 5 0 4.5\nV = 0 5 x\n", "non-numeric"),
        ("C = 0 0 0\nA = 0 0 1\nH = 5 0 4.5\nV = 0 5 4.5\n", "Dimensions"),
        ("Model = CAHVORE3,1 = general\nDimensions = 10 10\n", "CAHVORE"),
        ("Dimensions = 10 10\nthis line is junk\n", "expected 'Key = values'"),
        ("Dimensions = inf 1024\nC = 0 0 0\nA = 0 0 1\nH = 5 0 4.5\nV = 0 5 4.5\n", "Dimensions"),
        ("Dimensions = 10 10\nC = 0 0 0\nA = 0 0 1\nH = 5 0 4.5\nV = 0 5 4.5\nE = 0 0 0\n", "CAHVORE"),
    ],
)
def test_bad_cahvor_text(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "bad.cahvor"
    path.write_text(text)
    with pytest.raises(FileFormatError, match=match):
        read_camera(path)


def test_missing_files_and_bad_poses(tmp_path: Path) -> None:
    with pytest.raises(FileFormatError, match="does not exist"):
        read_camera(tmp_path / "nope.json")
    with pytest.raises(FileFormatError, match="is a directory"):
        read_camera(tmp_path)
    (tmp_path / "pose.json").write_text(
        '{"lat_deg": 95, "lon_deg": 0, "alt_m": 0, "roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0}'
    )
    with pytest.raises(FileFormatError, match=r"pose\.json.*lat_deg"):
        read_pose(tmp_path / "pose.json")
    (tmp_path / "pose2.json").write_text('{"lat_deg": 10, "lon_deg": 0, "alt_m": 0}')
    with pytest.raises(FileFormatError, match="'roll_deg' is missing"):
        read_pose(tmp_path / "pose2.json")
    (tmp_path / "rig.json").write_text('{"cameras": []}')
    with pytest.raises(FileFormatError, match="non-empty list"):
        read_rig(tmp_path / "rig.json")
