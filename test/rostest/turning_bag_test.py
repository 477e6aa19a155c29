#!/usr/bin/python3
"""rostest: a differential-drive robot's flight bag (record_flight --vehicle diff, the narrow
passage, its heading following the path) localized by localization.launch with an amcl user's
diff-drive settings and a full-heading global start. After settling, every step the filter
flags converged is within 1 m of the truth (the pose a robot uses: the last estimate composed
with the odometry since), and no scan goes without a heading."""
import math
import os
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np
import rosbag
import rospy
import rostest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import NavSatFix
from tf2_msgs.msg import TFMessage

from canopy_mcl.msg import FilterStats
from pipeline_setup import load_map
from canopy_mcl.ros.bags import odometry_at, read_bag, scan_validity
from canopy_mcl.ros.flight import run_from_poses

REAL = os.path.abspath(os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "..", "..", "shared",
                                    "data", "real"))
PLAY_RATE = 4.0


def record(folder, case, flight_profile):
    """(flight bag, map image, resolution): the narrow passage as a diff-drive robot drives it
    (through a flying camera with a flight profile)."""
    if case == "synthetic":
        from flights import record_narrow_passage
        return record_narrow_passage(folder, 1e9, frame_rate=5, vehicle="diff", flight_profile=flight_profile)
    image = os.path.join(REAL, f"{case}.tif")
    flight = os.path.join(folder, "flight.bag")
    subprocess.run(["rosrun", "canopy_mcl", "record_flight", "--map-image", image, "--tracking-image", image,
                    "--registration", "none", "--trajectory", "narrow_passage", "--vehicle", "diff",
                    "--frame-rate", "5", "--out", flight], check=True, stdout=subprocess.DEVNULL, timeout=600)
    return flight, image, 0.2


class TurningBagTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("turning_bag_test")
        cls.case = rospy.get_param("~case", "synthetic")
        cls.flight_profile = rospy.get_param("~flight", None)   # a camera that flies (camera_bag.test)
        cls.min_flagged = rospy.get_param("~min_flagged", 0.5)
        play_rate = rospy.get_param("~play_rate", PLAY_RATE)
        cls.skip = None
        if cls.case != "synthetic" and not os.path.isdir(REAL):
            cls.skip = f"real orchard data not found at {REAL}"
            return
        cls.tmp = tempfile.TemporaryDirectory()
        flight, map_img, res = record(cls.tmp.name, cls.case, cls.flight_profile)
        cls.log = []
        rospy.Subscriber("/rosout", Log, cls.log.append)
        load_map("canopy_map", map_img, res, timeout=120.0)   # the launch's name: pose_to_fix reads its georeference
        # what a `rosbag record` of these topics would hold, kept here and written as one bag
        # for bag_metrics' reader (the -d of the play lets these subscribers connect first)
        kept = []
        cls.map_image = map_img
        for topic, kind in (("/amcl_pose", PoseWithCovarianceStamped), ("/ground_truth", PoseStamped),
                            ("/localization/filter_stats", FilterStats), ("/tf", TFMessage), ("/amcl_fix", NavSatFix)):
            rospy.Subscriber(topic, kind, lambda m, t=topic: kept.append((t, m)), queue_size=1000)
        subprocess.run(["rosbag", "play", "--clock", "-q", "-d", "2", "-r", str(play_rate), flight],
                       check=True, stdout=subprocess.DEVNULL, timeout=600)
        time.sleep(2.0)   # the last scans reach the filter
        result = os.path.join(cls.tmp.name, "result.bag")
        cls.fixes = [m for t, m in kept if t == "/amcl_fix"]
        cls.poses = {m.header.stamp.to_nsec(): m for t, m in kept if t == "/amcl_pose"}
        cls.truths = {m.header.stamp.to_nsec(): m for t, m in kept if t == "/ground_truth"}
        with rosbag.Bag(result, "w") as bag:
            for topic, msg in list(kept):
                bag.write(topic, msg, rospy.Time(0) if topic == "/tf" else msg.header.stamp)
        truth, poses, skipped, stats, odom, _ = read_bag(result, "/amcl_pose", "/ground_truth",
                                                      "/localization/filter_stats")
        times = truth[:, 0]
        cls.flight = run_from_poses(poses, times, truth[:, 1:], scan_validity(times, skipped),
                                 odometry=odometry_at(times, odom), stats=stats)
        cls.turned = float(np.abs(np.diff(np.unwrap(truth[:, 3]))).sum())

    def setUp(self):
        if self.skip:
            self.skipTest(self.skip)

    def test_1_every_step_flagged_converged_after_settling_is_within_a_metre(self):
        r = self.flight
        self.assertGreater(self.turned, 1.0, "the robot hardly turned: not the case under test")
        _, err = r.pose_errors()
        inside = np.nonzero(err < 1.0)[0]
        self.assertTrue(len(inside), "never within 1 m")
        settled = inside[0]
        flagged = np.asarray(r.converged, bool).copy()
        flagged[:settled] = False
        worst = float(np.nanmax(err[flagged])) if flagged.any() else math.nan
        print(f"{self.case}: turned {self.turned:.1f} rad; settled at {r.times[settled]:.1f} s; flagged converged "
              f"after it in {flagged[settled:].mean():.2f} of the steps, worst error then {worst:.3f} m, mean error "
              f"after settling {np.nanmean(err[settled:]):.3f} m", file=sys.stderr)
        self.assertGreater(flagged[settled:].mean(), self.min_flagged, "the flag is hardly ever set")
        self.assertLess(worst, 1.0)
        self.assertLess(np.nanmean(err[settled:]), 0.5, "the error after settling")

    def test_2_every_scan_had_a_heading(self):
        mine = [m.msg for m in self.log if m.name == "/canopy_mcl_manager" and m.level >= Log.WARN]
        self.assertEqual([m for m in mine if "heading" in m or "transform" in m], [], mine)
        self.assertGreater(self.flight.scan_valid.mean(), 0.5)

    def test_3_on_a_geotiff_the_fix_is_the_pose_on_the_earth(self):
        """amcl_fix (pose_to_fix) taken back to the GeoTIFF's UTM zone by pyproj, against the
        truth placed there by the file's own geotransform: as far from it as the pose is from the
        truth in the map, at every fix."""
        if self.case == "synthetic":
            self.skipTest("the synthetic orchard has no georeference")
        import pyproj
        from osgeo import gdal
        ds = gdal.Open(self.map_image)
        gt, height = ds.GetGeoTransform(), ds.RasterYSize
        to_utm = pyproj.Transformer.from_crs("EPSG:4326", pyproj.CRS.from_wkt(ds.GetProjection()), always_xy=True)
        self.assertGreater(len(self.fixes), 0.5 * len(self.poses), "few or no fixes")
        differences, pose_errors = [], []
        for fix in self.fixes:
            stamp = fix.header.stamp.to_nsec()
            pose, truth = self.poses.get(stamp), self.truths.get(stamp)
            if pose is None or truth is None:
                continue
            e, n = to_utm.transform(fix.longitude, fix.latitude)
            # the map frame's origin is the image's bottom-left corner (a north-up GeoTIFF here)
            te, tn = gt[0] + truth.pose.position.x, gt[3] + height * gt[5] + truth.pose.position.y
            fix_error = math.hypot(e - te, n - tn)
            p = pose.pose.pose.position
            pose_error = math.hypot(p.x - truth.pose.position.x, p.y - truth.pose.position.y)
            differences.append(abs(fix_error - pose_error))
            pose_errors.append(pose_error)
        self.assertGreater(len(differences), 10)
        print(f"{self.case}: {len(differences)} fixes; |fix error - pose error| at most {max(differences):.4f} m "
              f"(pose errors median {np.median(pose_errors):.3f} m)", file=sys.stderr)
        self.assertLess(max(differences), 0.01)


if __name__ == "__main__":
    rostest.rosrun("canopy_mcl", "turning_bag", TurningBagTest)
