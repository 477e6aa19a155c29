"""The rosbag path, as a user runs it: record_flight writes a flight bag; localization.launch
localizes while `rosbag play --clock` replays it and `rosbag record` keeps the results;
bag_metrics turns the recorded bag into the experiment's metrics."""
import json
import os
import signal
import subprocess
import time

import cv2
import numpy as np
import rosbag

from canopy_mcl.experiments.scene import prepare_scene
from canopy_mcl.experiments.trajectories import Trajectory, plan

SCRIPTS = os.path.join(os.path.dirname(__file__), "..", "..", "scripts")
SECONDS = 40          # of the narrow passage: the filter settles in about 10


def tool(name, *args, env=None):
    return subprocess.run(["/usr/bin/python3", os.path.join(SCRIPTS, name), *map(str, args)],
                          capture_output=True, text=True, timeout=600, env=env)


def record_flight(default_orchard, tmp_path, seconds):
    """The first `seconds` of the narrow passage as a flight bag (record_flight, 5 Hz images);
    returns (the bag, the map image, the resolution, the tool's result)."""
    folder, gt = default_orchard
    map_img, trk = (os.path.join(folder, s["image"]) for s in gt["snapshots"][:2])
    res = gt["resolution"]
    scene = prepare_scene(cv2.imread(map_img), cv2.imread(trk), res)
    full = plan("narrow_passage", scene.geometry, scene.cost, res, seed=1)
    csv = tmp_path / "route.csv"
    Trajectory("narrow_passage_start", full.poses[:int(seconds * full.rate)], full.rate).write_csv(str(csv))
    flight = tmp_path / "flight.bag"
    p = tool("record_flight", "--map-image", map_img, "--tracking-image", trk, "--resolution", res,
             "--trajectory-csv", csv, "--frame-rate", 5, "--out", flight)
    return flight, map_img, res, p


def start_localization(roscore, map_img, res):
    """localization.launch on the map image, in sim time; returns once its filter answers
    /global_localization (the map is built from the image first)."""
    launch = subprocess.Popen(
        ["roslaunch", "canopy_mcl", "localization.launch", f"map_image:={map_img}", f"map_resolution:={res}",
         "image:=/uav/image", f"stream_resolution:={res}", "origin:=centre", "robot_compass_frame:=odom", "camera_compass_frame:=uav_enu", "use_sim_time:=true"],
        env=roscore, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    deadline = time.time() + 60
    while subprocess.run(["rosservice", "call", "/global_localization"], env=roscore,
                         capture_output=True).returncode != 0:
        if time.time() > deadline or launch.poll() is not None:
            os.killpg(launch.pid, signal.SIGKILL)
            raise AssertionError("localization.launch did not come up")
        time.sleep(1.0)
    return launch


def test_a_recorded_flight_is_localized_from_its_bag(default_orchard, roscore, tmp_path):
    flight, map_img, res, p = record_flight(default_orchard, tmp_path, SECONDS)
    assert p.returncode == 0, p.stderr
    assert "bag:" in p.stdout and not os.path.exists(f"{flight}.part")
    with rosbag.Bag(str(flight)) as bag:
        info = bag.get_type_and_topic_info().topics
    assert info["/uav/image"].msg_type == "sensor_msgs/Image" and info["/uav/image"].message_count == 5 * SECONDS
    assert info["/ground_truth"].message_count == 30 * SECONDS
    assert info["/tf"].message_count == (30 + 5) * SECONDS   # odometry at 30 Hz, the camera's with each image

    launch = start_localization(roscore, map_img, res)
    record = None
    try:
        result = tmp_path / "result.bag"
        record = subprocess.Popen(["rosbag", "record", "-O", str(result), "/amcl_pose", "/ground_truth",
                                   "/localization/filter_stats", "/tf"], env=roscore, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, start_new_session=True)
        time.sleep(2.0)   # subscriptions up
        # -d: wait after advertising, so that the recorder has connected before the first message
        play = subprocess.run(["rosbag", "play", "--clock", "-q", "-d", "2", "-r", "4", str(flight)], env=roscore,
                              capture_output=True, text=True, timeout=300)
        assert play.returncode == 0, play.stderr
        time.sleep(1.5)
    finally:
        for proc in (record, launch):
            if proc is not None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in (record, launch):
            if proc is not None:
                try:
                    proc.wait(20)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
    flight.unlink()   # 140 MB

    out = tmp_path / "metrics"
    p = tool("bag_metrics", result, "--out", out)
    assert p.returncode == 0, p.stderr
    assert "| convergence rate |" in p.stdout
    m = json.loads((out / "metrics.json").read_text())["canopies"]
    print(f"from the bag: settling {m['settling_time']:.1f} s, in-band rate {m['in_band_rate']:.2f}, "
          f"error after settling {m['error_after_settling']:.3f} m, final {m['final_error']:.3f} m")
    assert m["convergence_rate"] == 1.0 and m["settling_time"] < 25.0, m
    # the held pose (the paper's final error) lags up to two updates behind (amcl publishes after
    # every resample_interval = 2 updates of update_min_d = 0.2 m); the composed pose does not
    assert m["final_error"] < 0.5 + 2 * 0.2, m
    # with the odometry in the bag, the error is of the pose a robot would use (the last pose
    # composed with the odometry since): below the held pose's, which lags between updates
    print(f"held pose after settling {m['held_error_after_settling']:.3f} m")
    assert m["error_after_settling"] < m["held_error_after_settling"], m
    # the confidence flag comes through the bag (FilterStats): a robot trusts the pose while it
    # is set. Settling is the first step in band, which the search can pass through while its
    # heaviest cluster still holds a few percent of the weight and then show another place for
    # a moment; the pose a robot acts on is the flagged one, and that is what must be accurate
    assert m["trusted_in_band"] >= 0.99 and m["flagged_after_settling"] > 0.5, m
    rep = np.genfromtxt(out / "canopies" / "repetition_00.csv", delimiter=",", names=True)
    flagged = rep["converged"] > 0
    flagged_error = rep["pose_error"][flagged]
    print(f"flagged converged in {flagged.mean():.2f} of the steps, mean error then {flagged_error.mean():.3f} m")
    assert flagged_error.mean() < 0.2
    assert 0.8 < m["valid_scan_rate"] <= 1.0
    assert cv2.imread(str(out / "error.png")) is not None
    assert len(rep) == 30 * SECONDS and rep["updated"].sum() > 50
    assert np.hypot(rep["pose_x"][-1] - rep["true_x"][-1], rep["pose_y"][-1] - rep["true_y"][-1]) < 0.3


def test_record_flight_and_bag_metrics_name_what_is_wrong(default_orchard, tmp_path):
    folder, gt = default_orchard
    map_img = os.path.join(folder, gt["snapshots"][0]["image"])
    p = tool("record_flight", "--map-image", map_img, "--tracking-image", tmp_path / "missing.jpg",
             "--resolution", gt["resolution"], "--trajectory", "wide_passage", "--out", tmp_path / "f.bag")
    assert p.returncode == 2 and "missing.jpg: no such file" in p.stderr
    p = tool("record_flight", "--map-image", map_img, "--tracking-image", map_img, "--resolution",
             gt["resolution"], "--trajectory", "wide_passage", "--scan-noise", 0.1, "--out", tmp_path / "f.bag")
    assert p.returncode == 2 and "--scan-noise" in p.stderr
    assert not list(tmp_path.glob("f.bag*"))
    p = tool("bag_metrics", tmp_path / "none.bag", "--out", tmp_path / "m")
    assert p.returncode == 2 and "no such bag" in p.stderr
    empty = tmp_path / "empty.bag"
    with rosbag.Bag(str(empty), "w"):
        pass
    p = tool("bag_metrics", empty, "--out", tmp_path / "m")
    assert p.returncode == 2 and "no messages on /amcl_pose" in p.stderr
    assert not (tmp_path / "m").exists()
