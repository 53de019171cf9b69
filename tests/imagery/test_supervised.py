from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from tan_gis._errors import FileFormatError, ValidationError
from tan_gis.cli.main import cli
from tan_gis.imagery import GeoImage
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
    assert load_model(tmp_path / "dg.skops").feature_names_[0] == "L_relative"


def _track_scene(
    background: tuple[float, float, float], track: tuple[float, float, float]
) -> tuple[GeoImage, np.ndarray]:
    """A 0.5 m scene of textured fields crossed by a 3 m straight track and a curved one."""
    import cv2
    from affine import Affine
    from pyproj import CRS

    rng = np.random.default_rng(5)
    h, w = 256, 256
    img = np.empty((h, w, 3), np.float32)
    img[:] = background
    img += cv2.GaussianBlur(rng.normal(0, 0.06, (h, w)).astype(np.float32), (0, 0), 1.5)[..., None]
    road = np.zeros((h, w), np.uint8)
    cv2.line(road, (0, 60), (255, 90), 1, 6)
    cv2.ellipse(road, (128, 256), (110, 110), 0, 200, 340, 1, 6)
    img[road > 0] = track
    img += rng.normal(0, 0.02, img.shape).astype(np.float32)
    geo = GeoImage(
        np.clip(img, 0, 1),
        np.ones((h, w), bool),
        Affine(0.5, 0, 5e5, 0, -0.5, 6e6),
        CRS.from_epsg(32633),
        0.5,
    )
    return geo, road > 0


def test_a_track_brighter_than_its_scene_is_found_in_another_colour_of_scene() -> None:
    # trained on a grey track through green fields, applied to a brighter track through an
    # ochre desert: absolute colours never seen in training, but the track is still a bright
    # ridge with parallel edges, and brighter than the scene's median (ridge, coherence and
    # relative-colour features)
    train, label = _track_scene((0.30, 0.50, 0.22), (0.55, 0.55, 0.50))
    test, truth = _track_scene((0.62, 0.45, 0.20), (0.85, 0.70, 0.50))
    clf = SupervisedRoadClassifier(n_estimators=20, samples_per_image=8000).fit([train], [label])
    p = clf.classify(test).memberships[..., ROAD]
    assert (p[truth] > 0.5).mean() > 0.7
    assert (p[~truth] > 0.5).mean() < 0.1


@pytest.mark.realdata
def test_deepglobe_model_trained_on_other_images_ranks_road_pixels() -> None:
    from sklearn.metrics import roc_auc_score

    from tan_gis.imagery.io import read_mask, read_plain_image

    def pair(k: int) -> tuple[GeoImage, np.ndarray]:
        img = read_plain_image(shared_file(f"deepglobe_roads/{k}_sat.jpg"), gsd_m=0.5)
        return img, read_mask(shared_file(f"deepglobe_roads/{k}_mask.png"), img.shape)

    (a, ma), (b, mb), (c, mc) = pair(113), pair(343), pair(104)
    clf = SupervisedRoadClassifier(n_estimators=20, samples_per_image=20_000).fit([a, b], [ma, mb])
    p = clf.classify(c).memberships[..., ROAD]
    pick = np.random.default_rng(0).choice(p.size, 100_000, replace=False)
    # 0.82 with tone, colour and box-filter texture alone; 0.87 with ridges, coherence and
    # scene-relative colour (DeepGlobe leave-one-out, benchmarks/bench_extract.py)
    assert roc_auc_score(mc.reshape(-1)[pick], p.reshape(-1)[pick]) > 0.85
