#!/usr/bin/python3
"""rostest: map + virtual scans + localization on a synthetic orchard, global start, kidnapping."""
import math
import os
import tempfile
import time
import unittest

import cv2
import numpy as np
import rospy
import rostest
from geometry_msgs.msg import PoseWithCovarianceStamped, TransformStamped
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Clock, Log
from sensor_msgs.msg import Image, LaserScan
from std_srvs.srv import Empty
from tf2_msgs.msg import TFMessage

from pipeline_setup import start_map_server
from canopy_mcl.ros.flight import crop_around
from canopy_mcl.msg import FilterStats
from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, aisle_ends, write_dataset

RES = 0.026
RATE = 10.0            # stream frames per simulated second
CROP = 541             # px: 2 x 250 px scan radius plus a margin, odd so the centre is a pixel
KIDNAP_AT = 45.0       # s
RELOCALIZE_WITHIN = 30.0


def aisle(gt, lower_row):
    """Start, unit direction and length of an aisle of the ground truth's orchard."""
    first, last = aisle_ends(gt, lower_row)
    return first, (last - first) / np.linalg.norm(last - first), np.linalg.norm(last - first)


class LocalizationPipelineTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("localization_test")
        cls.tmp = tempfile.TemporaryDirectory()
        spec = OrchardSpec(rows=4, trees_per_row=9, missing_rate=0.05)
        cls.gt = gt = write_dataset(DatasetRequest(out_dir=cls.tmp.name, seed=21, snapshots=2, spec=spec),
                                    progress=lambda s: None)
        snap0, snap1 = gt["snapshots"]
        w, h = snap0["size_px"]
        cls.height = h
        tracking = cv2.imread(os.path.join(cls.tmp.name, snap1["image"]))
        cls.aligned = cv2.warpAffine(tracking, np.array(snap1["to_first"]), (w, h))
        cls.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        cls.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
        cls.image_pub = rospy.Publisher("camera/image", Image, queue_size=5)
        cls.poses, cls.stats = [], []
        rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped, cls.poses.append)
        rospy.Subscriber("localization/filter_stats", FilterStats, cls.stats.append)
        cls.log = []
        rospy.Subscriber("/rosout", Log, cls.log.append)
        cls.now = 1.0
        cls.tick()
        start_map_server("test_map", os.path.join(cls.tmp.name, snap0["image"]), RES)
        rospy.wait_for_message("map", OccupancyGrid, 60)
        deadline = time.time() + 30
        while cls.image_pub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)  # the localizer receives the latched map
        cls.truth = {}
        cls.drive()

    @classmethod
    def tick(cls):
        cls.clock_pub.publish(Clock(clock=rospy.Time.from_sec(cls.now)))

    @classmethod
    def publish_step(cls, odom_xy, true_xy):
        stamp = rospy.Time.from_sec(cls.now)
        cls.tick()
        t = TransformStamped()
        t.header.stamp = stamp
        t.header.frame_id = "odom"
        t.child_frame_id = "base_link"
        t.transform.translation.x, t.transform.translation.y = odom_xy
        t.transform.rotation.w = 1.0
        cls.tf_pub.publish(TFMessage(transforms=[t]))
        u = true_xy[0] / RES - 0.5
        v = cls.height - true_xy[1] / RES - 0.5
        crop = crop_around(cls.aligned, u, v, CROP)  # beyond the image: no-data white
        msg = Image(height=CROP, width=CROP, encoding="bgr8", step=CROP * 3, data=crop.tobytes())
        msg.header.stamp = stamp
        msg.header.frame_id = "uav_camera"
        time.sleep(0.005)  # let tf arrive before the image
        cls.image_pub.publish(msg)
        cls.truth[round(cls.now, 3)] = tuple(true_xy)
        time.sleep(0.03)

    @classmethod
    def odometry_step(cls, xy):
        """The clock a step on, and the odometry at xy then (no image: the test sends the scans)."""
        cls.now += 1.0 / RATE
        cls.tick()
        t = TransformStamped()
        t.header.stamp = rospy.Time.from_sec(cls.now)
        t.header.frame_id, t.child_frame_id = "odom", "base_link"
        t.transform.translation.x, t.transform.translation.y = xy
        t.transform.rotation.w = 1.0
        cls.tf_pub.publish(TFMessage(transforms=[t]))
        time.sleep(0.05)
        return t.header.stamp

    @classmethod
    def drive(cls):
        rows = cls.gt["orchard"]["rows"]
        start_a, dir_a, length = aisle(cls.gt, rows // 2 - 1)
        start_b, _, _ = aisle(cls.gt, rows // 2)  # the next aisle, 7.1 m away
        speed = 1.0
        t0 = cls.now
        s = 0.0
        while cls.now - t0 < KIDNAP_AT + 35.0:
            elapsed = cls.now - t0
            s_along = s % (2 * length)
            along = s_along if s_along < length else 2 * length - s_along
            base = start_a if elapsed < KIDNAP_AT else start_b
            true_xy = base + dir_a * along
            # the wheels know nothing of the kidnapping: odometry continues along aisle A
            cls.publish_step(start_a + dir_a * along, true_xy)
            s += speed / RATE
            cls.now += 1.0 / RATE
        cls.kidnap_time = t0 + KIDNAP_AT
        time.sleep(1.0)

    def errors(self):
        out = []
        for p in self.poses:
            key = round(p.header.stamp.to_sec(), 3)
            if key in self.truth:
                x, y = self.truth[key]
                out.append((key, math.hypot(p.pose.pose.position.x - x, p.pose.pose.position.y - y)))
        return out

    def test_1_converges_from_global_localization(self):
        errs = [e for t, e in self.errors() if t < self.kidnap_time]
        self.assertGreater(len(errs), 20, "too few amcl_pose messages before the kidnapping")
        first_in = next((i for i, e in enumerate(errs) if e < 1.0), None)
        self.assertIsNotNone(first_in, f"never within 1 m before the kidnapping; last {errs[-5:]}")
        self.assertLess(errs[-1], 0.5, f"error just before the kidnapping {errs[-1]:.2f} m")

    def test_2_relocalizes_after_kidnapping(self):
        after = [(t, e) for t, e in self.errors() if t > self.kidnap_time + 0.5]
        back = next((t for t, e in after if e < 1.0), None)
        self.assertIsNotNone(back, f"never re-localized; errors {[round(e, 2) for _, e in after[-5:]]}")
        print(f"re-localized {back - self.kidnap_time:.1f} s after the kidnapping")
        print("errors after:", [(round(t - self.kidnap_time, 1), round(e, 2)) for t, e in after][::4])
        print("stats after:", [(round(s.header.stamp.to_sec() - self.kidnap_time, 1), s.particles, s.random_particles)
                               for s in self.stats if s.header.stamp.to_sec() > self.kidnap_time][::4])
        self.assertLessEqual(back - self.kidnap_time, RELOCALIZE_WITHIN)
        self.assertLess(after[-1][1], 0.5, f"final error {after[-1][1]:.2f} m")

    def test_3_filter_stats_are_published(self):
        self.assertGreater(len(self.stats), 20)
        s = self.stats[-1]
        self.assertGreater(s.particles, 0)
        self.assertGreater(s.effective_sample_size, 0)
        self.assertGreater(s.valid_beams, 0)
        self.assertGreater(s.update_time, 0)

    def test_4_bad_input_is_survived(self):
        cls = type(self)  # the clock lives on the class (the helpers are classmethods)
        scan_pub = rospy.Publisher("scan", LaserScan, queue_size=2)
        time.sleep(0.5)
        n = len(self.poses)
        # a scan with another beam count, and one whose odometry tf is missing (no tf at that time)
        cls.now += 100.0
        self.tick()
        bad = LaserScan(angle_min=-3.1, angle_max=3.1, angle_increment=0.062, range_min=0.1,
                        range_max=6.5, ranges=[1.0] * 100)
        bad.header.stamp = rospy.Time.from_sec(cls.now)
        scan_pub.publish(bad)
        good = LaserScan(angle_min=-3.1329, angle_max=3.1329, angle_increment=2 * math.pi / 360,
                         range_min=0.078, range_max=6.5, ranges=[float("nan")] * 360)
        good.header.stamp = rospy.Time.from_sec(cls.now)
        scan_pub.publish(good)
        # an initial pose outside the map
        init_pub = rospy.Publisher("initialpose", PoseWithCovarianceStamped, queue_size=2)
        time.sleep(0.5)
        far = PoseWithCovarianceStamped()
        far.header.frame_id = "map"
        far.pose.pose.position.x = -500.0
        far.pose.pose.orientation.w = 1.0
        init_pub.publish(far)
        # odometry with NaN through tf (tf2 refuses it: the scan finds no odometry), and a map
        # without a single free cell (rejected: the filter keeps the map it has)
        cls.now += 1.0
        self.tick()
        t = TransformStamped()
        t.header.stamp = rospy.Time.from_sec(cls.now)
        t.header.frame_id, t.child_frame_id = "odom", "base_link"
        t.transform.translation.x = float("nan")
        t.transform.rotation.w = 1.0
        cls.tf_pub.publish(TFMessage(transforms=[t]))
        good.header.stamp = t.header.stamp
        good.ranges = [1.0] * 360
        scan_pub.publish(good)
        map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1, latch=True)
        time.sleep(0.5)
        full = OccupancyGrid()
        full.info.width, full.info.height, full.info.resolution = 50, 40, 0.1
        full.info.origin.orientation.w = 1.0
        full.data = [100] * (50 * 40)
        map_pub.publish(full)
        time.sleep(1.0)
        self.assertEqual(len(self.poses), n, "no update from bad input")
        # time going backwards (a bag loop: 181 s -> 120 s), then normal driving: still updates
        cls.now -= 61.0
        rows = self.gt["orchard"]["rows"]
        start, direction, _ = aisle(self.gt, rows // 2)
        for k in range(40):
            xy = start + direction * (k * 0.1)
            self.publish_step(xy, xy)
            cls.now += 1.0 / RATE
        time.sleep(1.0)
        self.assertGreater(len(self.poses), n, "the filter stopped after bad input")
        rospy.ServiceProxy("global_localization", Empty)()
        rospy.ServiceProxy("request_nomotion_update", Empty)()

    def test_5_each_bad_scan_is_named_and_the_next_good_one_updates(self):
        # (case, what is wrong with the scan, part of the warning or None when it is a valid scan)
        cases = [
            ("100000 beams", dict(beams=100000), None),
            ("angle_increment 0", dict(increment=0.0), "angle_increment is 0 with 360 beams"),
            ("no beams", dict(beams=0), "scan is empty"),
            ("stamped ahead of the clock", dict(ahead=100.0), "s ahead of the clock"),
            ("all ranges NaN", dict(value=float("nan")), None),
        ]
        cls = type(self)
        scan_pub = rospy.Publisher("scan", LaserScan, queue_size=10)
        time.sleep(0.5)
        rows = self.gt["orchard"]["rows"]
        start, direction, _ = aisle(self.gt, rows // 2)
        s = 0.0
        first = len(self.log)

        def step():
            nonlocal s
            s += 0.05
            self.odometry_step(start + direction * s)

        def scan(beams=360, increment=2 * math.pi / 360, ahead=0.0, value=2.0):
            msg = LaserScan(angle_min=-math.pi, angle_max=math.pi, angle_increment=increment, range_min=0.078,
                            range_max=6.5, ranges=[value] * beams)
            msg.header.stamp = rospy.Time.from_sec(cls.now + ahead)
            msg.header.frame_id = "base_link"
            scan_pub.publish(msg)

        for case, bad, warning in cases:
            step()
            logged = len(self.log)
            scan(**bad)
            time.sleep(0.5)
            said = [m.msg for m in self.log[logged:] if m.name == "/canopy_mcl_manager" and m.level >= Log.WARN]
            if warning:
                self.assertTrue(any(warning in m for m in said), (case, said))
            step()
            updates = len(self.stats)
            rospy.ServiceProxy("request_nomotion_update", Empty)()
            scan()
            deadline = time.time() + 5.0
            while len(self.stats) == updates and time.time() < deadline:
                time.sleep(0.05)
            self.assertGreater(len(self.stats), updates, f"no update on the good scan after: {case}")
        # a refused scan reached the node: not a lost one
        self.assertFalse([m.msg for m in self.log[first:] if "scans lost" in m.msg])

    def test_6_messages_that_once_killed_the_manager_are_survived(self):
        # an image whose height x step overflows 32 bits, an initial pose spread over 1e8 m, a
        # map with a NaN origin: each logged, and the next good scan updates
        cls = type(self)
        scan_pub = rospy.Publisher("scan", LaserScan, queue_size=10)
        init_pub = rospy.Publisher("initialpose", PoseWithCovarianceStamped, queue_size=2)
        map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1)
        time.sleep(0.5)
        rows = self.gt["orchard"]["rows"]
        start, direction, _ = aisle(self.gt, rows // 2)
        s = 0.0

        def good_scan_updates():
            nonlocal s
            s += 0.05
            stamp = self.odometry_step(start + direction * s)
            updates = len(self.stats)
            rospy.ServiceProxy("request_nomotion_update", Empty)()
            msg = LaserScan(angle_min=-math.pi, angle_max=math.pi, angle_increment=2 * math.pi / 360,
                            range_min=0.078, range_max=6.5, ranges=[2.0] * 360)
            msg.header.stamp = stamp
            msg.header.frame_id = "base_link"
            scan_pub.publish(msg)
            deadline = time.time() + 5.0
            while len(self.stats) == updates and time.time() < deadline:
                time.sleep(0.05)
            return len(self.stats) > updates

        def said(since):
            return [m.msg for m in self.log[since:] if m.name == "/canopy_mcl_manager" and m.level >= Log.WARN]

        logged = len(self.log)
        huge = Image(height=65536, width=21845, encoding="bgr8", step=65537, data=bytes(65536))
        huge.header.stamp = rospy.Time.from_sec(cls.now)
        self.image_pub.publish(huge)
        time.sleep(1.0)
        self.assertTrue(any("image sizes disagree" in m for m in said(logged)), said(logged))
        self.assertTrue(good_scan_updates(), "no update after the oversized image")
        for variance in (1e4, 1e8, 1e12, 1e16, 1e30):
            logged = len(self.log)
            wide = PoseWithCovarianceStamped()
            wide.header.frame_id = "map"
            wide.pose.pose.position.x, wide.pose.pose.position.y = start + direction * s
            wide.pose.pose.orientation.w = 1.0
            wide.pose.covariance = [variance if i in (0, 7, 35) else 0.0 for i in range(36)]
            init_pub.publish(wide)
            time.sleep(0.5)
            self.assertTrue(any("spreads wider than the map" in m for m in said(logged)), said(logged))
            self.assertTrue(good_scan_updates(), f"no update after an initial pose of covariance {variance:g}")
        logged = len(self.log)
        nan_origin = OccupancyGrid()
        nan_origin.info.width, nan_origin.info.height, nan_origin.info.resolution = 50, 40, 0.1
        nan_origin.info.origin.position.x = float("nan")
        nan_origin.info.origin.orientation.w = 1.0
        nan_origin.data = [0] * (50 * 40 - 10) + [100] * 10
        map_pub.publish(nan_origin)
        time.sleep(1.0)
        self.assertTrue(any("origin and resolution must be finite" in m for m in said(logged)), said(logged))
        self.assertTrue(good_scan_updates(), "no update after a map with a NaN origin")
        # odometry jumping 1 km (a reset encoder): said, and the filter searches again
        logged = len(self.log)
        start = start + np.array([1000.0, 0.0])
        self.assertTrue(good_scan_updates(), "no update after an odometry jump")
        self.assertTrue(any("odometry jumped" in m and "global localization" in m for m in said(logged)), said(logged))
        logged = len(self.log)   # and back
        start = start - np.array([1000.0, 0.0])
        self.assertTrue(good_scan_updates(), "no update after the odometry jumped back")
        self.assertTrue(any("odometry jumped" in m for m in said(logged)), said(logged))


if __name__ == "__main__":
    rostest.rosrun("canopy_mcl", "localization_pipeline", LocalizationPipelineTest)
