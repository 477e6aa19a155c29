"""A robot that turns: how a diff-drive robot drives a planned path, its wheel odometry in its own
frame, and that it localizes offline from a global start with an unknown heading."""
import json
import math
import os
import subprocess

import numpy as np
import pandas as pd
import pytest

from canopy_mcl.experiments import noise as sensor_noise
from canopy_mcl.experiments.trajectories import Trajectory
from canopy_mcl.experiments.vehicles import DiffDrive, diff_drive_poses, drive

SCRIPTS = os.path.join(os.path.dirname(__file__), "..", "..", "scripts")
RATE = 30.0


def _line(a, b, step=1 / RATE):
    n = int(round(math.dist(a, b) / step))
    return np.linspace(a, b, n, endpoint=False)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


# Along a row, a right-angle turn at the headland, back down the next aisle, then back the same
# way to the headland (a patrol's way back: the path doubles back on itself).
PATH = np.vstack([_line((0, 0), (20, 0)), _line((20, 0), (20, 6)), _line((20, 6), (0, 6)),
                  _line((0, 6), (10, 6)), [(10, 6)]])


def test_a_diff_drive_robot_moves_only_along_its_heading_and_turns_on_the_spot_where_the_path_doubles_back():
    poses = diff_drive_poses(PATH, 1.0, RATE)
    step = np.diff(poses, axis=0)
    sideways = -np.sin(poses[:-1, 2]) * step[:, 0] + np.cos(poses[:-1, 2]) * step[:, 1]
    forward = np.cos(poses[:-1, 2]) * step[:, 0] + np.sin(poses[:-1, 2]) * step[:, 1]
    assert np.abs(sideways).max() < 1e-3                      # no strafing
    assert forward.min() > -1e-9 and forward.max() <= 1.0 / RATE + 1e-9   # forwards, at most the speed
    assert np.abs(_wrap(step[:, 2])).max() <= DiffDrive.turn_rate / RATE + 1e-9
    # the way back is a turn on the spot of about pi, at the tip (20 m along the last aisle's way)
    on_spot = np.hypot(step[:, 0], step[:, 1]) < 1e-9
    turned = np.abs(_wrap(step[on_spot, 2])).sum()
    assert turned == pytest.approx(math.pi, abs=0.3)
    spot = poses[:-1][on_spot]
    assert np.abs(spot[:, 0]).max() < 0.5 and np.abs(spot[:, 1] - 6).max() < 0.5
    # the heading follows the path: east along the first row, west along the second, then east
    spin = int(np.argmax(on_spot))
    first = poses[(poses[:, 0] > 2) & (poses[:, 0] < 15) & (poses[:, 1] < 0.1)]
    west, east = poses[:spin], poses[spin:]
    west = west[(west[:, 0] > 2) & (west[:, 0] < 15) & (west[:, 1] > 5.9)]
    east = east[(east[:, 0] > 2) & (east[:, 0] < 8)]
    assert len(first) > 300 and len(west) > 300 and len(east) > 100
    assert np.abs(_wrap(first[:, 2])).max() < 0.05
    assert np.abs(_wrap(west[:, 2] - math.pi)).max() < 0.05
    assert np.abs(_wrap(east[:, 2])).max() < 0.1
    # it stays near the path (the arcs cut the corners) and ends where the path ends
    nearest = np.min(np.hypot(*(poses[:, None, :2] - PATH[None, ::10, :]).transpose(2, 0, 1)), axis=1)
    assert nearest.max() < 0.5
    assert math.dist(poses[-1, :2], PATH[-1]) < 0.05


def test_the_omni_vehicle_keeps_the_planned_poses():
    t = Trajectory("p", np.column_stack([PATH, np.zeros(len(PATH))]), RATE)
    assert drive(t, "omni") is t
    d = drive(t, "diff")
    assert d.rate == t.rate and d.name == t.name and np.ptp(d.poses[:, 2]) > 3
    with pytest.raises(ValueError, match="unknown vehicle 'tank'"):
        drive(t, "tank")


def test_wheel_odometry_is_measured_and_disturbed_in_the_robots_frame():
    # a robot driving a circle of radius 5 m at 1 m/s, starting at (3, 4) facing north
    k = np.arange(int(2 * math.pi * 5 * RATE))
    a = k / RATE / 5
    poses = np.column_stack([3 + 5 * np.cos(a) - 5, 4 + 5 * np.sin(a), _wrap(a + math.pi / 2)])
    clean = sensor_noise.odometry(poses, sensor_noise.NoiseModel(), np.random.default_rng(1))
    # the odom frame starts at the robot's first pose: odometry is the truth relative to it
    c, s = math.cos(-poses[0, 2]), math.sin(-poses[0, 2])
    rel = poses[:, :2] - poses[0, :2]
    expected = np.column_stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]])
    np.testing.assert_allclose(clean[:, :2], expected, atol=1e-6)
    np.testing.assert_allclose(_wrap(clean[:, 2] - (poses[:, 2] - poses[0, 2])), 0, atol=1e-9)
    # a drift along x is along the robot's heading: over the circle it adds up to 0 sideways,
    # and each step is longer, not turned
    drift = sensor_noise.odometry(poses, sensor_noise.NoiseModel(odom_mu_x=0.001), np.random.default_rng(1))
    steps = np.hypot(*np.diff(drift[:, :2], axis=0).T)
    np.testing.assert_allclose(steps, 1 / RATE + 0.001, rtol=1e-3)
    np.testing.assert_allclose(drift[:, 2], clean[:, 2])


def _run_experiment(*args):
    return subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, "run_experiment"), *map(str, args)],
                          capture_output=True, text=True, timeout=900)


def test_a_diff_drive_robot_that_turns_localizes_from_an_unknown_heading(default_orchard, tmp_path):
    folder, gt = default_orchard
    map_img, trk = (os.path.join(folder, s["image"]) for s in gt["snapshots"][:2])
    out = tmp_path / "s_patrol"
    p = _run_experiment("--map-image", map_img, "--tracking-image", trk, "--resolution", gt["resolution"],
                        "--trajectory", "s_patrol", "--vehicle", "diff", "--heading", "full",
                        "--instance", "canopies", "--repetitions", 2, "--odom-sigma-x", 0.01, "--out", out)
    assert p.returncode == 0, p.stderr
    assert "diff drive" in p.stdout
    traj = pd.read_csv(out / "trajectory.csv")
    assert np.abs(np.diff(np.unwrap(traj.yaw))).sum() > 2 * math.pi   # it turns at the headlands
    m = json.loads((out / "metrics.json").read_text())["canopies"]
    assert m["convergence_rate"] == 1.0 and m["in_band_rate"] > 0.9
    assert m["error_after_settling"] < 0.2
    assert json.loads((out / "experiment.json").read_text())["inputs"]["vehicle"] == "diff"


def test_a_path_that_curls_tighter_than_the_robot_turns_is_still_followed_to_its_end():
    # a coverage sweep's kink: east, a loop of 0.4 m radius, then on east (an arc of lookahead
    # 1 m cuts across the loop and leaves the robot off the path next to it)
    a = np.linspace(0, 2 * np.pi, int(2 * np.pi * 0.4 * RATE), endpoint=False)
    loop = np.column_stack([5 + 0.4 * np.sin(a), 0.4 - 0.4 * np.cos(a)])
    path = np.vstack([_line((0, 0), (5, 0)), loop, _line((5, 0), (12, 0)), [(12, 0)]])
    poses = diff_drive_poses(path, 1.0, RATE)
    assert math.dist(poses[-1, :2], (12, 0)) < 0.05
    assert len(poses) < 2 * len(path)
