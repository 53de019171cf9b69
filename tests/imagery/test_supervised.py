from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from tan_gis._errors import FileFormatError, ValidationError
from tan_gis.cli.main import cli
from tan_gis.imagery.classify import ROAD
from tan_gis.imagery.supervised import SupervisedRoadClassifier, load_model, save_model
from tests.conftest import shared_file
from tests.imagery.test_read_classify import _synthetic_scene


def _road_mask(shape: tuple[int, int]) -> np.ndarray:
    m = np.zeros(shape, bool)
    m[100:116, :] = True
    m[:, 150:164] = True
    return m


def test_fit_classify_save_load(tmp_path: Path) -> None:
    img = _synthetic_scene()
    clf = SupervisedRoadClassifier(n_estimators=10, samples_per_image=6000).fit(
        [img], [_road_mask(img.shape)]
    )
    cls = clf.classify(img)
    assert (cls.labels[104:112, 20:140] == ROAD).mean() > 0.9 and (
        cls.labels[180:230, 200:300] == ROAD
    ).mean() < 0.05
    path = save_model(clf, tmp_path / "m.skops")
    again = load_model(path).classify(img)
    assert np.array_equal(again.memberships, cls.memberships)


def test_bad_models_and_inputs(tmp_path: Path) -> None:
    img = _synthetic_scene()
    with pytest.raises(ValidationError, match="both road and non-road"):
        SupervisedRoadClassifier().fit([img], [np.zeros(img.shape, bool)])
    with pytest.raises(ValidationError, match="does not match"):
        SupervisedRoadClassifier().fit([img], [np.zeros((3, 3), bool)])
    (tmp_path / "x.skops").write_bytes(b"not a model")
    with pytest.raises(FileFormatError, match="not a skops model file"):
        load_model(tmp_path / "x.skops")
    # A skops file holding another kind of object is refused before anything is built.
    import skops.io as sio
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler

    sio.dump({"version": 1, "model": Pipeline([("s", StandardScaler())])}, tmp_path / "other.skops")
    with pytest.raises(FileFormatError, match="not a tan_gis road model"):
        load_model(tmp_path / "other.skops")


@pytest.mark.realdata
def test_train_cli_on_deepglobe(tmp_path: Path) -> None:
    a, b = shared_file("deepglobe_roads/104_sat.jpg"), shared_file("deepglobe_roads/104_mask.png")
    r = CliRunner().invoke(
        cli,
        [
            "classify",
            "train",
            "--image",
            str(a),
            "--mask",
            str(b),
            "--gsd-m",
            "0.5",
            "-o",
            str(tmp_path / "dg.skops"),
        ],
        obj={},
    )
    assert r.exit_code == 0, r.stderr
    assert load_model(tmp_path / "dg.skops").feature_names_[0] == "L"
