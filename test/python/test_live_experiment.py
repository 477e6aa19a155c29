"""The live ROS path (experiment.launch: LocalizationNodelets fed by play_experiment in simulated
time, 10x real time) against the offline runner, on the same seeded experiment.

Tolerance. The two paths run the same C++ filter with the same seeds, odometry and scans, but
not bit for bit: the map goes through nav_msgs/OccupancyGrid (float32 resolution) and the
odometry's yaw through a tf quaternion, and a difference of one ulp changes a resampling draw
sooner or later (the particle filter is chaotic). So the exact checks are on the stream (every
scan reaches the filter: the same update steps; the same first estimate), and the metrics must
agree within the filter's randomness: measured with the offline runner on this trajectory over
10 seeds (1-10), the in-band rate of one repetition has a standard deviation of 0.15 (canopies:
seed 1 first locks onto the neighbouring row, 44 s) and 0.22 (trunks: most repetitions either
lock on or never do), the error after settling of the canopies 0.01 m. Means over 3 repetitions,
as if the paths were independent (once they diverge they are): in-band rates within 2.5
standard deviations of the difference of two 3-repetition means, sd * sqrt(2/3), i.e. 0.31
(canopies) and 0.45 (trunks); error after settling within 0.05 m; the canopies converging in
every repetition both ways.
"""
import json
import os
import subprocess

import numpy as np
import pandas as pd

from canopy_mcl.experiments.runner import run_experiment

from canopy_mcl.experiments.scene import prepare_scene
from canopy_mcl.experiments.trajectories import plan
import cv2

REPETITIONS = 3
IN_BAND_TOLERANCE = {"canopies": 0.31, "trunks": 0.45}   # see the tolerance above


def test_live_and_offline_paths_agree(default_orchard, roscore, tmp_path):
    folder, gt = default_orchard
    map_img, trk = (os.path.join(folder, s["image"]) for s in gt["snapshots"][:2])
    res = gt["resolution"]
    live = tmp_path / "live"
    p = subprocess.run(["roslaunch", "canopy_mcl", "experiment.launch", f"map_image:={map_img}",
                        f"tracking_image:={trk}", f"resolution:={res}", "trajectory:=wide_passage",
                        f"repetitions:={REPETITIONS}", "rate_factor:=10", f"out:={live}"],
                       env=roscore, capture_output=True, text=True, timeout=600)
    assert (live / "metrics.json").exists(), p.stdout[-3000:] + p.stderr[-3000:]
    assert "| convergence rate |" in p.stdout

    scene = prepare_scene(cv2.imread(map_img), cv2.imread(trk), res)
    trajectory = plan("wide_passage", scene.geometry, scene.cost, res, seed=1)
    offline = tmp_path / "offline"
    run_experiment(scene, trajectory, offline, repetitions=REPETITIONS, progress=None)

    m_live = json.loads((live / "metrics.json").read_text())
    m_off = json.loads((offline / "metrics.json").read_text())
    for ns in ("canopies", "trunks"):
        for k in range(REPETITIONS):
            a = pd.read_csv(offline / ns / f"repetition_{k:02d}.csv")
            b = pd.read_csv(live / ns / f"repetition_{k:02d}.csv")
            assert len(a) == len(b)
            # every scan reached the filter, none was dropped or doubled: as many updates as
            # offline, at the same steps but for at most one update a step early or late (seen
            # once in four full `make test` runs, not reproduced alone or under load; the cause
            # is open, see the issue-14 closing note)
            assert b.updated.sum() == a.updated.sum(), f"{ns} repetition {k}: updates lost or doubled"
            assert np.count_nonzero(a.updated.values != b.updated.values) <= 2, f"{ns} repetition {k}"
            np.testing.assert_array_equal(a.scan_valid, b.scan_valid)
            np.testing.assert_allclose(b[["true_x", "true_y"]], a[["true_x", "true_y"]], atol=1e-4)
            # the same seed spreads the same particles: the first estimate is the same
            first = np.argmax(a.updated.values)
            np.testing.assert_allclose(b.loc[first, ["est_x", "est_y"]], a.loc[first, ["est_x", "est_y"]],
                                       atol=1e-3, err_msg=f"{ns} repetition {k}: first estimate")
        assert abs(m_live[ns]["in_band_rate"] - m_off[ns]["in_band_rate"]) <= IN_BAND_TOLERANCE[ns], \
            (ns, m_live[ns], m_off[ns])
    c_live, c_off = m_live["canopies"], m_off["canopies"]
    assert c_live["convergence_rate"] == c_off["convergence_rate"] == 1.0
    assert abs(c_live["error_after_settling"] - c_off["error_after_settling"]) <= 0.05
    # the live path records the filter's confidence flag (FilterStats) as the offline one does
    assert c_live["flagged_after_settling"] is not None
    assert abs(c_live["flagged_after_settling"] - c_off["flagged_after_settling"]) <= 0.1
    print(f"in-band rate live/offline: canopies {c_live['in_band_rate']:.3f}/{c_off['in_band_rate']:.3f}, "
          f"trunks {m_live['trunks']['in_band_rate']:.3f}/{m_off['trunks']['in_band_rate']:.3f}; "
          f"canopies error after settling {c_live['error_after_settling']:.3f}/{c_off['error_after_settling']:.3f} m")
