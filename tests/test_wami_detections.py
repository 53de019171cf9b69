"""The WAMI detections CSV: every bad line named, pixels checked against the camera's image."""

from __future__ import annotations

from pathlib import Path

import pytest

from tan_gis._errors import FileFormatError
from tan_gis.camera.rig import tiled_rig
from tan_gis.wami.io import read_detections

RIG = tiled_rig(width=400, height=300)
CAM = RIG.cameras[0].name


def _read(tmp_path: Path, body: str) -> object:
    p = tmp_path / "det.csv"
    p.write_text("frame,camera,col,row,time\n" + body)
    return read_detections(p, RIG, n_frames=3)


def test_good_detections_are_read(tmp_path: Path) -> None:
    df = _read(tmp_path, f"0,{CAM},10.5,20.0,0.0\n2,{CAM},399.4,-0.5,2.0\n")
    assert list(df.frame) == [0, 2] and list(df.col) == [10.5, 399.4]  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (f"0.7,{CAM},10,20,0\n", "line 2: frame '0.7' is not a whole number"),  # was truncated to 0
        (f"0,{CAM},inf,20,0\n", "line 2: col 'inf' is not finite"),
        (f"0,{CAM},10,20,nan\n", "line 2: time 'nan' is not finite"),
        (f"0,{CAM},1e9,20,0\n1,{CAM},10,-5,1\n", "line 2: pixel (col 1e+09, row 20) is off camera"),
        (f"0,{CAM},10,-5,0\n", "400 × 300 px image"),
    ],
)
def test_bad_detections_are_named(tmp_path: Path, body: str, message: str) -> None:
    with pytest.raises(FileFormatError) as e:
        _read(tmp_path, body)
    assert message in str(e.value) and "det.csv" in str(e.value)


def test_line_numbers_count_blank_lines(tmp_path: Path) -> None:
    # pandas skips blank lines: the messages must still name the file's own line
    with pytest.raises(FileFormatError, match=r"line 4: col 'x' is not a number"):
        _read(tmp_path, f"0,{CAM},10,20,0\n\n0,{CAM},x,20,0\n\n")


def test_auto_calibration_counts_the_frame_sets_it_had(monkeypatch: pytest.MonkeyPatch) -> None:
    # three frame sets and the default four asked for: "all 3", not "the first 4"
    import pandas as pd

    from tan_gis._errors import ValidationError
    from tan_gis.wami import pipeline

    monkeypatch.setattr(pipeline, "_correspondences", lambda *a, **k: [])
    frames = pd.DataFrame({"frame": [0, 0, 1, 2]})
    with pytest.raises(ValidationError, match="only 0 DB intersections found in all 3 frame sets"):
        pipeline.auto_calibrate(frames, None, RIG, [], None)  # type: ignore[arg-type]
