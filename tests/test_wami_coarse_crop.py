"""The coarse search of a small radius keeps the whole-frame template of a wide one."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tan_gis.wami.correspond import MatchParams, frame_correspondences
from tan_gis.wami.demo import demo_spec
from tan_gis.wami.io import load_map_features, read_frame_gray, read_wami


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    from tan_gis.refdb.build_io import build_reference_db
    from tan_gis.wami.io import write_wami_scenario

    d = tmp_path_factory.mktemp("wami_crop") / "w"
    sc = write_wami_scenario(d, demo_spec(quick=True, seed=0))
    build_reference_db(d / "ref.gpkg", vectors=[d / "world" / "vectors.gpkg"])
    return d, sc


def _found(d, sc, params: MatchParams) -> np.ndarray:
    """Correspondences per camera over the scenario's frames, through the *true* model (so a
    15 m search contains the right shift)."""
    w, feats = read_wami(d), load_map_features(d / "ref.gpkg")
    n = np.zeros(len(w.rig), int)
    for r in w.frames.itertuples():
        i, k = int(r.camera_index), int(r.frame)
        obs = frame_correspondences(
            read_frame_gray(r.path), sc.true_rig.cameras[i], i, k, sc.true_poses[k], feats, params
        )
        n[i] += len(obs)
    return n


def test_small_radius_finds_what_the_wide_template_finds(quick) -> None:
    d, sc = quick
    fine = replace(MatchParams(), search_m=15.0)
    with_crop = _found(d, sc, fine)
    without = _found(d, sc, replace(fine, coarse_crop_m=0.0))  # the template grown to the frame
    # the quick demo's grid cameras: the near-whole-frame template scores ~0.1 at the right
    # shift and fails the coarse test; the cropped one passes in more cameras
    assert (with_crop > 0).sum() > (without > 0).sum(), (with_crop, without)
    assert (with_crop >= without).all(), (with_crop, without)
