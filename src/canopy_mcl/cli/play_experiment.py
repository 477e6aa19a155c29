"""play_experiment: the experiment's live ROS path (launch/experiment.launch runs it).

Plays one trajectory, repetition after repetition, into running LocalizationNodelets (one per
instance, in namespaces `canopies` and `trunks`), in simulated time at `~rate_factor` x real
time: `/clock`, tf odom -> base_link (the odometry, with its noise), `/ground_truth`
(geometry_msgs/PoseStamped), per instance its map (latched `NS/map`) and its virtual scans
(`NS/scan`, cast on the registered tracking image by the C++ core). It records each instance's
`NS/amcl_pose` and writes the same results as run_experiment (per-repetition CSVs,
metrics.json, pictures) into `~out`. Each repetition restarts the filters with the offline
runner's seed (service `NS/localization/restart`) and replays its odometry, so the two paths run
the same experiment (test/python/test_live_experiment.py states how closely they agree).

Private parameters: map_image, tracking_image, resolution, trajectory (default wide_passage),
vehicle (omni: the paper's; diff: a differential-drive robot that turns, its scans in its frame),
repetitions (3), seed (1), rate_factor (10), instances ("canopies,trunks"), registration
(auto), scan_noise, odom_sigma_x/y, odom_mu_x/y, out.
"""
import argparse
import os
import sys
import threading
import time

import numpy as np
import rosgraph
import rospy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage

from canopy_mcl import _core
from canopy_mcl.cli.common import ToolError

from canopy_mcl.experiments import metrics, noise as sensor_noise

from canopy_mcl.ros import messages as ros_messages
from canopy_mcl.perception.imagery import read_top_view
from canopy_mcl.experiments.metrics import format_table
from canopy_mcl.experiments.runner import INSTANCES, RepetitionResult, check_out_dir, prepare_scene, write_experiment
from canopy_mcl.ros.flight import run_from_poses
from canopy_mcl.frames import world_to_pixel
from canopy_mcl.msg import FilterStats
from canopy_mcl.srv import Restart
from canopy_mcl.experiments.trajectories import plan
from canopy_mcl.experiments.vehicles import DEFAULT_VEHICLE, VEHICLES, drive


# Scans the player may run ahead of the filters (2 s of stream; the filters queue 100): faster
# than the filters can go, the rate factor becomes an upper bound and no scan is dropped.
WINDOW = 60


class Recorder:
    """Each instance's amcl_pose messages, as ros_messages.pose_record tuples."""

    def __init__(self, instances):
        self.lock = threading.Lock()
        self.poses = {ns: [] for ns in instances}
        self.updated_to = {ns: 0.0 for ns in instances}   # stamp of each filter's latest update
        self.stats = {ns: [] for ns in instances}         # (stamp, converged, cluster_weight)
        self.last_arrival = time.perf_counter()
        self.subs = [rospy.Subscriber(f"{ns}/amcl_pose", PoseWithCovarianceStamped, self._cb, ns, queue_size=1000)
                     for ns in instances]
        self.subs += [rospy.Subscriber(f"{ns}/localization/filter_stats", FilterStats, self._stats, ns, queue_size=100)
                      for ns in instances]

    def _stats(self, msg, ns):
        with self.lock:
            self.updated_to[ns] = max(self.updated_to[ns], msg.header.stamp.to_sec())
            self.stats[ns].append((msg.header.stamp.to_sec(), msg.converged, msg.cluster_weight))

    def wait_for_filters(self, stamp, limit=0.5):
        """Flow control: wait until every filter has updated on a scan at or after `stamp`
        (at most `limit` s of wall time: a robot standing still gives no updates)."""
        deadline = time.perf_counter() + limit
        while time.perf_counter() < deadline and not rospy.is_shutdown():
            with self.lock:
                if min(self.updated_to.values()) >= stamp - 1e-6:
                    return
            time.sleep(0.001)

    def _cb(self, msg, ns):
        with self.lock:
            self.poses[ns].append(ros_messages.pose_record(msg))
            self.last_arrival = time.perf_counter()

    def settle(self, quiet=0.5, limit=10.0):
        """Wait until no pose has arrived for `quiet` s (the localizers have caught up)."""
        deadline = time.perf_counter() + limit
        while time.perf_counter() < deadline and time.perf_counter() - self.last_arrival < quiet:
            time.sleep(0.05)

    def take(self, ns, t_start, t_end):
        with self.lock:
            return [r for r in self.poses[ns] if t_start - 1e-6 <= r[0] <= t_end + 1e-6]

    def take_stats(self, ns, t_start, t_end):
        with self.lock:
            return [r for r in self.stats[ns] if t_start - 1e-6 <= r[0] <= t_end + 1e-6]


def main(argv=None):
    # --help and the master check before init_node, which would wait for a master forever.
    args = rospy.myargv(sys.argv if argv is None else ["play_experiment"] + list(argv))[1:]
    argparse.ArgumentParser(prog="play_experiment", description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter).parse_args(args)
    if not rosgraph.is_master_online():
        raise ToolError(f"no ROS master at {rosgraph.get_master_uri()}: run it with roslaunch (launch/experiment.launch "
                        "starts one) or start roscore first")
    rospy.init_node("play_experiment")
    g = lambda name, default=None: rospy.get_param(f"~{name}", default)
    for required in ("map_image", "tracking_image", "resolution", "out"):
        if g(required) in (None, ""):
            rospy.logfatal(f"play_experiment: the parameter ~{required} is required")
            return 2
    check_out_dir(g("out"), overwrite=True)   # before the experiment, not after it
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
    map_view, tracking_view = read_top_view(g("map_image")), read_top_view(g("tracking_image"))
    scene = prepare_scene(map_view.bgr, tracking_view.bgr, res, g("registration", "auto"), seed=seed,
                          map_valid=map_view.valid, tracking_valid=tracking_view.valid)
    vehicle = g("vehicle", DEFAULT_VEHICLE)
    if vehicle not in VEHICLES:
        raise ToolError(f"~vehicle must be one of {', '.join(VEHICLES)}, got '{vehicle}'")
    trajectory = drive(plan(g("trajectory", "wide_passage"), scene.geometry, scene.cost, res, seed=seed,
                            under_canopy=scene.under_canopy_cost, no_rows_reason=scene.geometry_error), vehicle)
    rospy.loginfo(f"play_experiment: {trajectory.name}, {trajectory.duration:.0f} s x {repetitions} "
                  f"repetitions at {rate_factor:g}x real time, instances {instances}")

    clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
    tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
    truth_pub = rospy.Publisher("ground_truth", PoseStamped, queue_size=100)
    map_pubs = {ns: rospy.Publisher(f"{ns}/map", OccupancyGrid, queue_size=1, latch=True) for ns in instances}
    scan_pubs = {ns: rospy.Publisher(f"{ns}/scan", LaserScan, queue_size=1000) for ns in instances}
    recorder = Recorder(instances)
    now = 1.0
    clock_pub.publish(Clock(clock=rospy.Time.from_sec(now)))
    for ns in instances:
        map_pubs[ns].publish(ros_messages.occupancy_grid(scene.maps[ns], res, f"{ns}/map"))
    restart = {}
    for ns in instances:
        name = f"{ns}/localization/restart"
        try:
            rospy.wait_for_service(name, timeout=60)
        except rospy.ROSException:
            rospy.logfatal(f"play_experiment: no service {name} after 60 s: is {ns}/localization running?")
            return 1
        restart[ns] = rospy.ServiceProxy(name, Restart)
    deadline = time.time() + 30
    while time.time() < deadline and any(p.get_num_connections() == 0 for p in scan_pubs.values()):
        time.sleep(0.1)
    time.sleep(1.0)   # the latched maps reach the localizers

    height = scene.shape[0]
    results = {ns: [] for ns in instances}
    dt = 1.0 / trajectory.rate
    for rep in range(repetitions):
        # The offline runner's repetition: the same odometry draw, a filter restarted with the
        # same seed (the scan noise is drawn here, not by the core: same law, other values).
        rng = np.random.default_rng(seed + rep)
        odom = sensor_noise.odometry(trajectory.poses, noise, rng)
        recorder.settle()
        for ns in instances:
            if not restart[ns](seed=seed + rep):
                rospy.logfatal(f"play_experiment: {ns}/localization/restart failed (no map yet?)")
                return 1
        t_start = now + dt
        times, valid = [], {ns: [] for ns in instances}
        wall0 = time.perf_counter()
        for k, (pose, od) in enumerate(zip(trajectory.poses, odom)):
            if rospy.is_shutdown():
                return 1
            if k >= WINDOW:   # never more than WINDOW scans ahead of the filters: none is lost
                recorder.wait_for_filters(times[k - WINDOW])
            now += dt
            stamp = rospy.Time.from_sec(now)
            clock_pub.publish(Clock(clock=stamp))
            tf_pub.publish(ros_messages.odometry_tf(stamp, od))
            truth_pub.publish(ros_messages.ground_truth(stamp, pose))
            u, v = world_to_pixel(pose[:2], res, height)
            for ns in instances:
                scan = _core.virtual_scan(scene.scan_masks[ns], u, v, res, valid=scene.scan_valid,
                                          heading=pose[2])   # in the robot's frame, as a lidar's
                ranges = sensor_noise.noisy_ranges(scan["ranges"], noise.scan_sigma, rng, scan["range_min"])
                valid[ns].append(not scan["origin_in_canopy"])
                scan_pubs[ns].publish(ros_messages.laser_scan(stamp, scan, ranges))
            times.append(now)
            lag = (now - t_start) / rate_factor - (time.perf_counter() - wall0)
            if lag > 0:
                time.sleep(lag)
        recorder.settle()   # the last updates arrive
        for ns in instances:
            run = run_from_poses(recorder.take(ns, t_start, now), np.array(times), trajectory.poses,
                                 np.array(valid[ns]), odometry=odom, stats=recorder.take_stats(ns, t_start, now))
            results[ns].append(RepetitionResult(instance=ns, repetition=rep, seed=seed + rep, run=run,
                                                seconds=time.perf_counter() - wall0))
        summary = []
        for ns in instances:
            m = metrics.compute([results[ns][-1].as_metrics_input()])
            summary.append(f"{ns} " + (f"in band after {m.settling_time:.1f} s, in-band rate {m.in_band_rate:.2f}"
                                       if m.settling_time is not None else "never in band")
                           + f", final error {m.final_error:.2f} m")
        rospy.loginfo(f"play_experiment: repetition {rep + 1}/{repetitions}: " + "; ".join(summary))
    write_experiment(scene, trajectory, g("out"), results, noise, seed, None, overwrite=True,
                     inputs={"map_image": g("map_image"), "tracking_image": g("tracking_image"),
                             "resolution": res, "path": "live ROS", "rate_factor": rate_factor})
    print(format_table({ns: metrics.compute([r.as_metrics_input() for r in reps]) for ns, reps in results.items()}))
    print(f"results in {os.path.abspath(g('out'))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
