"""The amcl comparison protocol (experiments.map_drive): its scans, and the filter's global start
on the real CearLab canopy map with the paper's parameters (docs/localization.md's amcl comparison protocol)."""
import math
import os

import cv2
import numpy as np
import pytest

from canopy_mcl.experiments import map_drive

from conftest import REAL_DATA


def test_a_scan_cast_on_the_map_hits_the_first_canopy_pixel():
    image = np.zeros((200, 300), np.uint8)
    image[:, 150] = 128      # a wall 1.5 m east of the robot at column 120 (0.05 m/px)
    image[60, :] = 255       # and one 2 m north of it at row 100
    pose = ((120 + 0.5) * 0.05, (200 - 100 - 0.5) * 0.05, 0.0)
    ranges = map_drive.cast(image, 0.05, pose, beams=360, range_max=6.5)
    # to the near edge of the canopy pixel, within the 0.25 px sampling step
    assert ranges[180] == pytest.approx(29.5 * 0.05, abs=0.0125)    # beam 180 points along +x
    assert ranges[270] == pytest.approx(39.5 * 0.05, abs=0.0125)    # beam 270 along +y (north)
    assert np.isinf(ranges[0])                                      # west: open to the border
    turned = map_drive.cast(image, 0.05, (*pose[:2], math.pi / 2), beams=360, range_max=6.5)
    assert turned[180] == pytest.approx(ranges[270])                # beams turn with the robot


def test_the_drive_follows_the_freest_column():
    image = np.full((100, 50), 255, np.uint8)
    image[:, 17] = 0
    d = map_drive.column_drive(image, 0.1, beams=36)
    assert map_drive.freest_column(image) == 17
    assert np.allclose(d.poses[:, 0], 1.75) and d.poses[0, 1] == pytest.approx((100 - 20 - 0.5) * 0.1)
    assert np.allclose(np.diff(d.poses[:, 1]), -0.2) and d.ranges.shape == (len(d.poses), 36)


@pytest.fixture(scope="module")
def cearlab():
    path = os.path.join(REAL_DATA, "cearlab_maps", "map_canopies.pgm")
    if not os.path.isfile(path):
        pytest.skip(f"real CearLab map not found at {path} (see shared/data/README.md)")
    image = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    return image, map_drive.column_drive(image, 0.05)   # the YAML's 0.0125 is a placeholder


def test_an_unknown_heading_is_found_from_every_seed(cearlab):
    image, drive = cearlab
    full = {"initial_heading_min": -math.pi, "initial_heading_max": math.pi}
    results = map_drive.seeds(image, 0.05, drive, full, range(1, 21))
    s = map_drive.summary(results)
    print("full heading:", s)
    assert s["converged"] == 20
    assert s["error_at_updates"] < 0.10


def test_the_paper_heading_settles_within_amcls_time(cearlab):
    image, drive = cearlab
    s = map_drive.summary(map_drive.seeds(image, 0.05, drive, None, range(1, 11)))
    print("narrow heading:", s)
    assert s["converged"] == 10
    assert s["settling_median"] <= 0.73        # ROS amcl's on this protocol
    assert s["error_at_updates"] < 0.10
