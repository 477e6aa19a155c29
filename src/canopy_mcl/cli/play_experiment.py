"""play_experiment: the experiment's live ROS path (launch/experiment.launch runs it).

Plays one trajectory, repetition after repetition, into running LocalizationNodelets (one per
instance, in namespaces `canopies` and `trunks`), in simulated time at `~rate_factor` x real
time: `/clock`, tf odom -> base_link (the odometry, with its noise), `/ground_truth`
(geometry_msgs/PoseStamped), per instance its map (latched `NS/map`) and its virtual scans
(`NS/scan`, cast on the registered tracking image by the C++ core). It records each instance's
`NS/amcl_pose` and writes the same results as run_experiment (per-repetition CSVs,
metrics.json, pictures) into `~out`.

Private parameters: map_image, tracking_image, resolution, trajectory (default wide_passage),
repetitions (3), seed (1), rate_factor (10), instances ("canopies,trunks"), registration
(auto), scan_noise, odom_sigma_x/y, odom_mu_x/y, out.
"""
import os
import sys
import threading
import time

import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, TransformStamped
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Header
from std_srvs.srv import Empty
from tf2_msgs.msg import TFMessage

from canopy_mcl import _core, sensor_noise
from canopy_mcl.cli.common import read_bgr
from canopy_mcl.experiment import INSTANCES, RepetitionResult, prepare_scene, write_experiment
from canopy_mcl.frames import world_to_pixel
from canopy_mcl.simulation import RunResult
from canopy_mcl.trajectories import plan


class Recorder:
    """Each instance's amcl_pose messages: (stamp, x, y, yaw, covariance 3x3)."""

    def __init__(self, instances):
        self.lock = threading.Lock()
        self.poses = {ns: [] for ns in instances}
        self.subs = [rospy.Subscriber(f"{ns}/amcl_pose", PoseWithCovarianceStamped, self._cb, ns, queue_size=100)
                     for ns in instances]

    def _cb(self, msg, ns):
        p = msg.pose.pose
        yaw = 2 * np.arctan2(p.orientation.z, p.orientation.w)
        c = np.array(msg.pose.covariance).reshape(6, 6)[np.ix_([0, 1, 5], [0, 1, 5])]
        with self.lock:
            self.poses[ns].append((msg.header.stamp.to_sec(), p.position.x, p.position.y, yaw, c))

    def take(self, ns, t_start, t_end):
        with self.lock:
            return [r for r in self.poses[ns] if t_start - 1e-6 <= r[0] <= t_end + 1e-6]


def forward_fill(records, times, truth, scan_valid):
    """Per-step arrays from the poses published at some steps: the estimate held between them."""
    n = len(times)
    est = np.full((n, 3), np.nan)
    cov = np.full((n, 3, 3), np.nan)
    updated = np.zeros(n, bool)
    for r in records:
        i = int(np.searchsorted(times, r[0] - 1e-6))
        if i < n:
            est[i], cov[i], updated[i] = r[1:4], r[4], True
    for i in range(1, n):
        if not updated[i] and not np.isnan(est[i - 1, 0]):
            est[i], cov[i] = est[i - 1], cov[i - 1]
    return RunResult(times=times - times[0], truth=truth, estimates=est, covariances=cov,
                     particles=np.zeros(n, np.int32), scan_valid=scan_valid, updated=updated)


def occupancy_grid(map_image, resolution, frame):
    h, w = map_image.shape
    msg = OccupancyGrid()
    msg.header.frame_id = frame
    msg.info.resolution, msg.info.width, msg.info.height = resolution, w, h
    msg.info.origin.orientation.w = 1.0
    msg.data = _core.occupancy_data(map_image).tolist()
    return msg


def main():
    rospy.init_node("play_experiment")
    g = lambda name, default=None: rospy.get_param(f"~{name}", default)
    for required in ("map_image", "tracking_image", "resolution", "out"):
        if g(required) in (None, ""):
            rospy.logfatal(f"play_experiment: the parameter ~{required} is required")
            return 2
    res = float(g("resolution"))
    instances = [s.strip() for s in str(g("instances", ",".join(INSTANCES))).split(",") if s.strip()]
    bad = [s for s in instances if s not in INSTANCES]
    if bad:
        rospy.logfatal(f"play_experiment: unknown instance(s) {bad} (known: {', '.join(INSTANCES)})")
        return 2
    noise = sensor_noise.NoiseModel(float(g("scan_noise", 0.0)), float(g("odom_sigma_x", 0.0)),
                                    float(g("odom_sigma_y", 0.0)), float(g("odom_mu_x", 0.0)),
                                    float(g("odom_mu_y", 0.0)))
    repetitions, seed, rate_factor = int(g("repetitions", 3)), int(g("seed", 1)), float(g("rate_factor", 10.0))
    scene = prepare_scene(read_bgr(g("map_image")), read_bgr(g("tracking_image")), res,
                          g("registration", "auto"), seed=seed)
    trajectory = plan(g("trajectory", "wide_passage"), scene.geometry, scene.cost, res, seed=seed)
    rospy.loginfo(f"play_experiment: {trajectory.name}, {trajectory.duration:.0f} s x {repetitions} "
                  f"repetitions at {rate_factor:g}x real time, instances {instances}")

    clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
    tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
    truth_pub = rospy.Publisher("ground_truth", PoseStamped, queue_size=100)
    map_pubs = {ns: rospy.Publisher(f"{ns}/map", OccupancyGrid, queue_size=1, latch=True) for ns in instances}
    scan_pubs = {ns: rospy.Publisher(f"{ns}/scan", LaserScan, queue_size=100) for ns in instances}
    recorder = Recorder(instances)
    now = 1.0
    clock_pub.publish(Clock(clock=rospy.Time.from_sec(now)))
    for ns in instances:
        map_pubs[ns].publish(occupancy_grid(scene.maps[ns], res, f"{ns}/map"))
    global_loc = {}
    for ns in instances:
        rospy.wait_for_service(f"{ns}/global_localization", timeout=60)
        global_loc[ns] = rospy.ServiceProxy(f"{ns}/global_localization", Empty)
    deadline = time.time() + 30
    while time.time() < deadline and any(p.get_num_connections() == 0 for p in scan_pubs.values()):
        time.sleep(0.1)
    time.sleep(1.0)   # the latched maps reach the localizers

    height = scene.shape[0]
    odom_end = np.zeros(3)
    results = {ns: [] for ns in instances}
    dt = 1.0 / trajectory.rate
    for rep in range(repetitions):
        rng = np.random.default_rng(seed + rep)
        odom = sensor_noise.odometry(trajectory.poses, noise, rng) + odom_end  # continuous odometry
        for ns in instances:
            global_loc[ns]()
        t_start = now + dt
        times, valid = [], {ns: [] for ns in instances}
        wall0 = time.perf_counter()
        for k, (pose, od) in enumerate(zip(trajectory.poses, odom)):
            if rospy.is_shutdown():
                return 1
            now += dt
            stamp = rospy.Time.from_sec(now)
            clock_pub.publish(Clock(clock=stamp))
            t = TransformStamped()
            t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, "odom", "base_link"
            t.transform.translation.x, t.transform.translation.y = od[0], od[1]
            t.transform.rotation.z, t.transform.rotation.w = np.sin(od[2] / 2), np.cos(od[2] / 2)
            tf_pub.publish(TFMessage(transforms=[t]))
            gt = PoseStamped()
            gt.header.stamp, gt.header.frame_id = stamp, "map"
            gt.pose.position.x, gt.pose.position.y = pose[0], pose[1]
            gt.pose.orientation.w = 1.0
            truth_pub.publish(gt)
            u, v = world_to_pixel(pose[:2], res, height)
            for ns in instances:
                s = _core.virtual_scan(scene.scan_masks[ns], u, v, res)
                ranges = sensor_noise.noisy_ranges(s["ranges"], noise.scan_sigma, rng, s["range_min"])
                valid[ns].append(not s["origin_in_canopy"])
                scan_pubs[ns].publish(LaserScan(
                    header=Header(stamp=stamp, frame_id="base_link"),
                    angle_min=s["angle_min"], angle_max=s["angle_max"], angle_increment=s["angle_increment"],
                    range_min=s["range_min"], range_max=s["range_max"], ranges=ranges.tolist()))
            times.append(now)
            lag = (now - t_start) / rate_factor - (time.perf_counter() - wall0)
            if lag > 0:
                time.sleep(lag)
        odom_end = odom[-1]
        time.sleep(1.0)   # the last updates arrive
        for ns in instances:
            run = forward_fill(recorder.take(ns, t_start, now), np.array(times), trajectory.poses,
                               np.array(valid[ns]))
            results[ns].append(RepetitionResult(instance=ns, repetition=rep, seed=seed + rep, run=run,
                                                seconds=time.perf_counter() - wall0))
        rospy.loginfo(f"play_experiment: repetition {rep + 1}/{repetitions} played")
    write_experiment(scene, trajectory, g("out"), results, noise, seed, None, overwrite=True,
                     inputs={"map_image": g("map_image"), "tracking_image": g("tracking_image"),
                             "resolution": res, "path": "live ROS", "rate_factor": rate_factor})
    from canopy_mcl.cli.run_experiment import format_table
    from canopy_mcl import metrics
    print(format_table({ns: metrics.compute([r.as_metrics_input() for r in reps]) for ns, reps in results.items()}))
    print(f"results in {os.path.abspath(g('out'))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
