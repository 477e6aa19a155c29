"""The live experiment's engine: one trajectory played into running LocalizationNodelets (one per
instance, in namespaces `canopies` and `trunks`) in simulated time, their amcl_pose recorded back.

Per step it publishes `/clock`, tf odom -> base_link (the odometry, with its noise),
`/ground_truth` and per instance a virtual scan (`NS/scan`, cast on the registered tracking image
by the C++ core, in the robot's frame); each instance's map is latched on `NS/map`. Each
repetition restarts the filters with the offline runner's seed (service
`NS/localization/restart`) and replays the same odometry draw, so the live and offline paths run
the same experiment."""
import threading
import time

import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage

from canopy_mcl import _core
from canopy_mcl.experiments import noise as sensor_noise
from canopy_mcl.experiments.runner import RepetitionResult
from canopy_mcl.frames import world_to_pixel
from canopy_mcl.msg import FilterStats
from canopy_mcl.ros import messages as ros_messages
from canopy_mcl.ros.flight import run_from_poses
from canopy_mcl.srv import Restart

# Scans the player may run ahead of the filters (2 s of stream; the filters queue 100): faster
# than the filters can go, the rate factor becomes an upper bound and no scan is dropped.
WINDOW = 60


class LiveError(RuntimeError):
    """The running filters cannot take the experiment (no restart service, no map yet)."""


class Recorder:
    """Each instance's amcl_pose messages (ros_messages.pose_record tuples) and filter_stats."""

    def __init__(self, instances):
        self.lock = threading.Lock()
        self.poses = {ns: [] for ns in instances}
        self.updated_to = {ns: 0.0 for ns in instances}   # stamp of each filter's latest update
        self.stats = {ns: [] for ns in instances}         # (stamp, converged, cluster_weight)
        self.last_arrival = time.perf_counter()
        self.subs = [rospy.Subscriber(f"{ns}/amcl_pose", PoseWithCovarianceStamped, self._pose, ns, queue_size=1000)
                     for ns in instances]
        self.subs += [rospy.Subscriber(f"{ns}/localization/filter_stats", FilterStats, self._stats, ns, queue_size=100)
                      for ns in instances]

    def _pose(self, msg, ns):
        with self.lock:
            self.poses[ns].append(ros_messages.pose_record(msg))
            self.last_arrival = time.perf_counter()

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


class LivePlayer:
    """Plays a scene's trajectory into the instances' running filters, repetition by repetition."""

    def __init__(self, scene, instances, service_timeout=60.0):
        self.scene, self.instances, self.now = scene, list(instances), 1.0
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
        self.truth_pub = rospy.Publisher("ground_truth", PoseStamped, queue_size=100)
        self.map_pubs = {ns: rospy.Publisher(f"{ns}/map", OccupancyGrid, queue_size=1, latch=True) for ns in instances}
        self.scan_pubs = {ns: rospy.Publisher(f"{ns}/scan", LaserScan, queue_size=1000) for ns in instances}
        self.recorder = Recorder(instances)
        self.clock_pub.publish(Clock(clock=rospy.Time.from_sec(self.now)))
        for ns in instances:
            self.map_pubs[ns].publish(ros_messages.occupancy_grid(scene.maps[ns], scene.resolution, f"{ns}/map"))
        self.restart = {ns: self._restart_service(ns, service_timeout) for ns in instances}
        deadline = time.time() + 30
        while time.time() < deadline and any(p.get_num_connections() == 0 for p in self.scan_pubs.values()):
            time.sleep(0.1)
        time.sleep(1.0)   # the latched maps reach the localizers

    @staticmethod
    def _restart_service(ns, timeout):
        name = f"{ns}/localization/restart"
        try:
            rospy.wait_for_service(name, timeout=timeout)
        except rospy.ROSException:
            raise LiveError(f"no service {name} after {timeout:.0f} s: is {ns}/localization running?") from None
        return rospy.ServiceProxy(name, Restart)

    def repetition(self, trajectory, noise, seed, rate_factor):
        """One repetition at `seed` (the offline runner's odometry draw, filters restarted with
        it; the scan noise drawn here, same law, other values): {instance: RepetitionResult},
        or None when ROS shut down meanwhile."""
        rng = np.random.default_rng(seed)
        odom = sensor_noise.odometry(trajectory.poses, noise, rng)
        self.recorder.settle()
        for ns in self.instances:
            if not self.restart[ns](seed=seed):
                raise LiveError(f"{ns}/localization/restart failed (no map yet?)")
        dt = 1.0 / trajectory.rate
        t_start, wall0 = self.now + dt, time.perf_counter()
        times, valid = [], {ns: [] for ns in self.instances}
        for k, (pose, od) in enumerate(zip(trajectory.poses, odom)):
            if rospy.is_shutdown():
                return None
            if k >= WINDOW:   # never more than WINDOW scans ahead of the filters: none is lost
                self.recorder.wait_for_filters(times[k - WINDOW])
            self.now += dt
            self._publish_step(rospy.Time.from_sec(self.now), pose, od, noise, rng, valid)
            times.append(self.now)
            lag = (self.now - t_start) / rate_factor - (time.perf_counter() - wall0)
            if lag > 0:
                time.sleep(lag)
        self.recorder.settle()   # the last updates arrive
        return {ns: RepetitionResult(instance=ns, repetition=0, seed=seed, seconds=time.perf_counter() - wall0,
                                     run=run_from_poses(self.recorder.take(ns, t_start, self.now), np.array(times),
                                                        trajectory.poses, np.array(valid[ns]), odometry=odom,
                                                        stats=self.recorder.take_stats(ns, t_start, self.now)))
                for ns in self.instances}

    def _publish_step(self, stamp, pose, odom, noise, rng, valid):
        scene = self.scene
        self.clock_pub.publish(Clock(clock=stamp))
        self.tf_pub.publish(ros_messages.odometry_tf(stamp, odom))
        self.truth_pub.publish(ros_messages.ground_truth(stamp, pose))
        u, v = world_to_pixel(pose[:2], scene.resolution, scene.shape[0])
        for ns in self.instances:
            scan = _core.virtual_scan(scene.scan_masks[ns], u, v, scene.resolution, valid=scene.scan_valid,
                                      heading=pose[2])   # in the robot's frame, as a lidar's
            ranges = sensor_noise.noisy_ranges(scan["ranges"], noise.scan_sigma, rng, scan["range_min"])
            valid[ns].append(not scan["origin_in_canopy"])
            self.scan_pubs[ns].publish(ros_messages.laser_scan(stamp, scan, ranges))
