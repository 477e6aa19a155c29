"""The Scene of an image pair: saved and loaded whole, and planning the same trajectories
whichever tool asks (they all plan through Scene.trajectory)."""
import json
import os

import cv2
import numpy as np
import pytest

from canopy_mcl.experiments.scene import SCENE_ARRAYS, SCENE_INDEX, Scene, prepare_scene


@pytest.fixture(scope="module")
def scene(default_orchard):
    folder, gt = default_orchard
    images = [cv2.imread(os.path.join(folder, s["image"])) for s in gt["snapshots"][:2]]
    return prepare_scene(images[0], images[1], gt["resolution"], seed=1)


def test_a_saved_scene_loads_whole_and_plans_the_same_trajectories(scene, tmp_path):
    scene.save(tmp_path)
    back = Scene.load(tmp_path)
    for name in ("cost", "canopy_mask", "map_valid"):
        assert np.array_equal(getattr(back, name), getattr(scene, name)), name
    for instance in ("canopies", "trunks"):
        assert np.array_equal(back.maps[instance], scene.maps[instance])
        assert np.array_equal(back.scan_masks[instance], scene.scan_masks[instance])
    assert back.resolution == scene.resolution and back.crown_radius_m == scene.crown_radius_m
    assert back.geometry.to_dict() == scene.geometry.to_dict() and back.registration == scene.registration
    for vehicle in ("omni", "diff"):
        a, b = scene.trajectory("s_patrol", vehicle, seed=3), back.trajectory("s_patrol", vehicle, seed=3)
        assert np.array_equal(a.poses, b.poses) and a.waypoints == b.waypoints


def test_a_scene_folder_runs_no_code_and_names_what_is_wrong(scene, tmp_path):
    scene.save(tmp_path)
    arrays = dict(np.load(tmp_path / SCENE_ARRAYS))
    arrays["cost"] = np.array([object()], dtype=object)   # what only a pickle can hold
    np.savez(tmp_path / SCENE_ARRAYS, **arrays)
    with pytest.raises(ValueError, match="allow_pickle"):
        Scene.load(tmp_path)
    del arrays["cost"], arrays["map_canopies"]
    np.savez(tmp_path / SCENE_ARRAYS, **arrays)
    with pytest.raises(ValueError, match="has no map_canopies"):
        Scene.load(tmp_path)
    (tmp_path / SCENE_INDEX).write_text(json.dumps([1, 2]))
    with pytest.raises(ValueError, match="not a scene index"):
        Scene.load(tmp_path)
