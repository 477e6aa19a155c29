#!/usr/bin/python3
"""rostest: the map node (canopy_map_server), CanopyMapNodelet and VirtualScanNodelet on a synthetic
orchard, against the core."""
import math
import os
import subprocess
import tempfile
import unittest

import cv2
import numpy as np
import rospy
import rostest
from nav_msgs.msg import OccupancyGrid
from nav_msgs.srv import GetMap
from nodelet.srv import NodeletLoad
from sensor_msgs.msg import Image, LaserScan

from pipeline_setup import start_map_server
from canopy_mcl import _core
from canopy_mcl.msg import CanopyArray
from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, Vehicle, make_orchard, write_dataset

RES = 0.05
REAL = os.path.abspath(os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "..", "..", "shared",
                                    "data", "real"))


def to_msg(img, encoding="bgr8", stamp=None):
    msg = Image()
    msg.header.stamp = stamp or rospy.Time.now()
    msg.header.frame_id = "uav_camera"
    msg.height, msg.width = img.shape[:2]
    msg.encoding = encoding
    msg.step = img.shape[1] * (img.shape[2] if img.ndim == 3 else 1)
    msg.data = img.tobytes()
    return msg


def load(name, kind, params, remaps=(), loads=True):
    for key, value in params.items():
        rospy.set_param(f"/{name}/{key}", value)
    rospy.wait_for_service("/manager/load_nodelet", 30)
    src, dst = zip(*remaps) if remaps else ((), ())
    try:
        loaded = rospy.ServiceProxy("/manager/load_nodelet", NodeletLoad)(
            name=f"/{name}", type=kind, remap_source_args=list(src), remap_target_args=list(dst),
            my_argv=[], bond_id="").success
    except rospy.ServiceException:   # the nodelet threw in onInit: the manager answers with an error
        loaded = False
    assert loaded == loads, f"{kind}: load {'failed' if loads else 'succeeded'}"


class Collector:
    def __init__(self, topic, kind):
        self.msgs = []
        self.sub = rospy.Subscriber(topic, kind, self.msgs.append)

    def wait(self, count=1, timeout=20.0):
        deadline = rospy.Time.now() + rospy.Duration(timeout)
        while len(self.msgs) < count and rospy.Time.now() < deadline:
            rospy.sleep(0.05)
        return self.msgs[count - 1] if len(self.msgs) >= count else None


class PerceptionNodeletsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("perception_test")
        cls.tmp = tempfile.TemporaryDirectory()
        spec = OrchardSpec(rows=3, trees_per_row=4, headland=4.0, missing_rate=0.0, row_angle_deg=0.0)
        orchard = make_orchard(spec, seed=11)
        x, y = orchard.nominal_position(0.5, 1.5)  # an aisle point between four trees
        cls.gt = write_dataset(DatasetRequest(out_dir=cls.tmp.name, seed=11, snapshots=2,
                                              resolution=RES, spec=spec, jobs=1,
                                              vehicle=Vehicle(float(x), float(y))),
                               progress=lambda s: None)
        snaps = cls.gt["snapshots"]
        cls.map_path = os.path.join(cls.tmp.name, snaps[0]["image"])
        cls.tracking = cv2.imread(os.path.join(cls.tmp.name, snaps[1]["image"]))
        cls.vehicle_px = snaps[1]["vehicle"]["pixel"]
        cls.map_sub = Collector("map", OccupancyGrid)
        start_map_server("canopy_map", cls.map_path, RES, frame_id="map")
        load("virtual_scan", "canopy_mcl/VirtualScanNodelet",
             {"resolution": RES, "origin": "detect", "frame_id": "base_link"},
             remaps=[("/image", "/camera/image")])
        cls.pub = rospy.Publisher("camera/image", Image, queue_size=5)
        cls.scans = Collector("scan", LaserScan)
        deadline = rospy.Time.now() + rospy.Duration(30)
        while cls.pub.get_num_connections() == 0 or cls.scans.sub.get_num_connections() == 0:
            if rospy.Time.now() > deadline:
                raise RuntimeError("the virtual scan nodelet never connected")
            rospy.sleep(0.1)

    def exchange(self, img, encoding="bgr8", timeout=20.0):
        n = len(self.scans.msgs)
        stamp = rospy.Time.now()
        self.pub.publish(to_msg(img, encoding, stamp))
        msg = self.scans.wait(n + 1, timeout)
        if msg is not None:
            self.assertEqual(msg.header.stamp, stamp)
        return msg

    def test_map_is_latched_served_and_equal_to_the_core_map(self):
        grid = self.map_sub.wait()
        self.assertIsNotNone(grid, "no latched map")
        served = rospy.ServiceProxy("static_map", GetMap)().map
        self.assertEqual(served.info.width, grid.info.width)
        img = cv2.imread(self.map_path)
        self.assertEqual((grid.info.height, grid.info.width), img.shape[:2])
        self.assertAlmostEqual(grid.info.resolution, RES, places=6)
        self.assertEqual(grid.header.frame_id, "map")
        extraction = _core.extract_canopies(img, RES)
        core = _core.build_canopy_map(extraction.mask, RES, valid=extraction.valid)["image"]
        expected = np.where(core == 255, 100, np.where(core == 0, 0, -1))[::-1].ravel()
        np.testing.assert_array_equal(np.array(grid.data, np.int8), expected.astype(np.int8))
        np.testing.assert_array_equal(np.array(served.data, np.int8), expected.astype(np.int8))

    def test_a_geotiff_map_takes_its_scale_and_no_data_from_the_file(self):
        tif = os.path.join(REAL, "olive_puglia_6.tif")
        if not os.path.exists(tif):
            self.skipTest(f"no shared data at {REAL}")
        sub = Collector("/geotiff/map", OccupancyGrid)
        start_map_server("geotiff_map", tif, remaps=["map:=/geotiff/map", "map_metadata:=/geotiff/map_metadata",
                                                     "static_map:=/geotiff/static_map"])   # no resolution given
        grid = sub.wait(timeout=120.0)
        self.assertIsNotNone(grid, "no map from the GeoTIFF")
        self.assertAlmostEqual(grid.info.resolution, 0.2, places=6)
        # the map build_canopy_map writes: the no-data area unknown, not free
        out = os.path.join(self.tmp.name, "puglia_6")
        subprocess.run(["rosrun", "canopy_mcl", "build_canopy_map", tif, "--out", out, "--no-preview"], check=True,
                       stdout=subprocess.DEVNULL)
        pgm = cv2.imread(out + ".pgm", cv2.IMREAD_GRAYSCALE)
        data = np.array(grid.data, np.int8)
        self.assertEqual(data.size, pgm.size)
        # its PGM (negate: 1): 0 free, 128 unknown (crown interiors and no-data), 255 occupied
        self.assertEqual(int((data == 0).sum()), int((pgm == 0).sum()))
        self.assertEqual(int((data == -1).sum()), int((pgm == 128).sum()))
        self.assertLess(int((data == 0).sum()), data.size // 2)   # the no-data surround is not free

    def test_an_image_without_a_scale_is_refused_with_the_hint(self):
        plain = os.path.join(self.tmp.name, "plain.jpg")
        cv2.imwrite(plain, cv2.imread(self.map_path))
        rospy.set_param("/plain_map/image", plain)
        done = subprocess.run(["rosrun", "canopy_mcl", "canopy_map_server", "__name:=plain_map", "map:=/plain/map",
                               "map_metadata:=/plain/map_metadata", "static_map:=/plain/static_map"],
                              capture_output=True, text=True, timeout=120)
        self.assertEqual(done.returncode, 1)
        self.assertIn("no ground scale", done.stderr)
        self.assertIn("map_resolution:=", done.stderr)

    def test_scan_from_the_detected_vehicle_equals_the_core_scan(self):
        scan = self.exchange(self.tracking)
        self.assertIsNotNone(scan, "no scan")
        self.assertEqual(scan.header.frame_id, "base_link")
        self.assertAlmostEqual(scan.angle_min, -scan.angle_max, places=6)
        self.assertEqual(len(scan.ranges), 360)
        u, v, heading, _ = _core.detect_vehicle(self.tracking)
        self.assertLess(math.hypot(u + 0.5 - self.vehicle_px[0], v + 0.5 - self.vehicle_px[1]), 2.0)
        # the vehicle faces the world's x axis, and the tracking view is turned a little: its small
        # marker (12 x 9 px at 0.05 m/px) says so within 0.25 rad
        view = np.array(self.gt["snapshots"][1]["to_first"])
        self.assertLess(abs(heading + math.atan2(view[1, 0], view[0, 0])), 0.25)
        # the nodelet extracts where its scan reaches: the default 6.5 m and the window's margin
        mask = _core.extract_canopies_around(self.tracking, u, v, (6.5 + _core.scan_window_margin_m) / RES, RES).mask
        core = _core.virtual_scan(mask, u, v, RES, heading=heading)
        np.testing.assert_array_equal(np.array(scan.ranges, np.float32), core["ranges"])
        self.assertGreater(core["valid_beams"], 100)

    def turned(self, heading, shape="triangle"):
        """The tracking image with the vehicle's marker facing `heading` (rad, y up), or a disc."""
        img = self.tracking.copy()
        u, v = self.vehicle_px[0] - 0.5, self.vehicle_px[1] - 0.5
        img[int(v) - 12:int(v) + 13, int(u) - 12:int(u) + 13] = (70, 95, 135)   # soil over the marker
        c, s = math.cos(heading), math.sin(heading)
        if shape == "disc":
            cv2.circle(img, (int(round(u)), int(round(v))), 5, (217, 101, 43), cv2.FILLED)
            return img
        tri = np.array([[0.4, 0.0], [-0.2, 0.225], [-0.2, -0.225]]) / RES   # 0.6 x 0.45 m, centroid at 0
        pts = np.column_stack([u + c * tri[:, 0] - s * tri[:, 1], v - (s * tri[:, 0] + c * tri[:, 1])])
        cv2.fillPoly(img, [np.round(pts * 16).astype(np.int32)], (217, 101, 43), cv2.LINE_8, 4)
        return img

    def test_a_turned_vehicle_gets_its_scan_in_its_own_frame(self):
        img = self.turned(1.0)
        scan = self.exchange(img)
        self.assertIsNotNone(scan)
        u, v, heading, _ = _core.detect_vehicle(img)
        self.assertLess(abs(heading - 1.0), 0.06)
        mask = _core.extract_canopies_around(img, u, v, (6.5 + _core.scan_window_margin_m) / RES, RES).mask
        np.testing.assert_array_equal(np.array(scan.ranges, np.float32),
                                      _core.virtual_scan(mask, u, v, RES, heading=heading)["ranges"])
        # the image's axes would be another scan: the robot's frame is turned by 1 rad
        axes = _core.virtual_scan(mask, u, v, RES)["ranges"]
        both = np.isfinite(axes) & np.isfinite(np.array(scan.ranges))
        self.assertGreater(np.mean(np.abs(np.array(scan.ranges)[both] - axes[both])), 0.1)

    def test_the_compasses_in_tf_turn_the_scan_and_without_a_heading_there_are_no_ranges(self):
        from geometry_msgs.msg import TransformStamped
        from rosgraph_msgs.msg import Log
        from tf2_msgs.msg import TFMessage
        log = Collector("/rosout", Log)
        load("tf_scan", "canopy_mcl/VirtualScanNodelet",
             {"resolution": RES, "origin": "detect", "frame_id": "robot", "heading_source": "tf",
              "robot_compass_frame": "enu"}, remaps=[("/image", "/tf_test/image"), ("/scan", "/tf_test/scan")])
        pub = rospy.Publisher("/tf_test/image", Image, queue_size=5)
        scans = Collector("/tf_test/scan", LaserScan)
        deadline = rospy.Time.now() + rospy.Duration(30)
        while pub.get_num_connections() == 0 or scans.sub.get_num_connections() == 0:
            self.assertLess(rospy.Time.now(), deadline, "the tf_scan nodelet never connected")
            rospy.sleep(0.1)
        img = self.turned(0.0, "disc")   # no orientation in the image: only the compasses can give it
        pub.publish(to_msg(img))
        nothing = scans.wait(1)
        self.assertIsNotNone(nothing)
        self.assertTrue(all(math.isnan(r) for r in nothing.ranges), "a scan without a heading")
        rospy.sleep(0.5)
        self.assertTrue(any("heading in the image is unknown" in m.msg and "no tf enu -> robot" in m.msg
                            for m in log.msgs), [m.msg for m in log.msgs][-5:])
        # the robot faces 0.7 rad in ENU, the image's x axis points 0.2 rad (a nadir camera)
        static = rospy.Publisher("/tf_static", TFMessage, queue_size=1, latch=True)
        robot, camera = TransformStamped(), TransformStamped()
        for t, parent, child in ((robot, "enu", "robot"), (camera, "enu", "uav_camera")):
            t.header.stamp, t.header.frame_id, t.child_frame_id = rospy.Time(0), parent, child
        robot.transform.rotation.z, robot.transform.rotation.w = math.sin(0.35), math.cos(0.35)
        camera.transform.rotation.x, camera.transform.rotation.y = math.cos(0.1), math.sin(0.1)
        static.publish(TFMessage(transforms=[robot, camera]))
        rospy.sleep(1.0)
        pub.publish(to_msg(img))
        scan = scans.wait(2)
        self.assertIsNotNone(scan)
        u, v = _core.detect_vehicle(img)[:2]
        mask = _core.extract_canopies_around(img, u, v, (6.5 + _core.scan_window_margin_m) / RES, RES).mask
        expected = _core.virtual_scan(mask, u, v, RES, heading=0.5)["ranges"]
        self.assertEqual(scan.header.frame_id, "robot")
        np.testing.assert_allclose(np.array(scan.ranges, np.float32), expected, atol=0.02)

    def test_no_vehicle_in_view_gives_an_all_invalid_scan(self):
        hidden = self.tracking.copy()
        u, v = (int(c) for c in self.vehicle_px)
        hidden[v - 30:v + 30, u - 30:u + 30] = (70, 95, 135)  # soil over the marker
        scan = self.exchange(hidden)
        self.assertIsNotNone(scan)
        self.assertTrue(all(math.isnan(r) for r in scan.ranges))

    def test_bad_images_are_dropped_and_the_nodelet_keeps_running(self):
        grey = cv2.cvtColor(self.tracking, cv2.COLOR_BGR2GRAY)
        self.assertIsNone(self.exchange(grey, "mono8", timeout=2.0))
        self.assertIsNotNone(self.exchange(self.tracking))

    def test_bad_parameters_are_logged_and_the_manager_keeps_running(self):
        load("bad_scan", "canopy_mcl/VirtualScanNodelet", {"resolution": -1.0, "beams": 0},
             remaps=[("/image", "/bad/image"), ("/scan", "/bad/scan")])
        # auto-mode values the extractor table refuses: logged, the defaults kept
        load("bad_extraction", "canopy_mcl/VirtualScanNodelet",
             {"resolution": RES, "seed_separation": -1.0, "opening_m": "wide"},
             remaps=[("/image", "/bad_extraction/image"), ("/scan", "/bad_extraction/scan")])
        # a map that cannot be loaded fails the load (as map_server exits), the manager stays up
        load("bad_map", "canopy_mcl/CanopyMapNodelet", {"map_yaml": "/nonexistent/map.yaml"},
             remaps=[("/map", "/bad/map")], loads=False)
        self.assertIsNotNone(self.exchange(self.tracking), "the good nodelets still work")

    def test_debug_image_and_canopies_are_published_to_subscribers(self):
        debug = Collector("debug_image", Image)
        canopies = Collector("canopies", CanopyArray)
        rospy.sleep(1.0)  # let the subscriptions connect
        self.exchange(self.tracking)
        img = debug.wait()
        arr = canopies.wait()
        self.assertIsNotNone(img, "no debug image")
        self.assertEqual((img.height, img.width, img.encoding), self.tracking.shape[:2] + ("bgr8",))
        self.assertIsNotNone(arr, "no canopies")
        # those the scan's window holds (the nodelet extracts there only)
        u, v = _core.detect_vehicle(self.tracking)[:2]
        around = _core.extract_canopies_around(self.tracking, u, v, (6.5 + _core.scan_window_margin_m) / RES, RES)
        self.assertEqual(len(arr.canopies), len(around.canopies))
        self.assertGreaterEqual(len(arr.canopies), 4)
        # metres relative to the vehicle: the nearest canopy centre is a few metres away
        nearest = min(math.hypot(c.centroid.x, c.centroid.y) for c in arr.canopies)
        self.assertTrue(2.0 < nearest < 6.0, nearest)


if __name__ == "__main__":
    rostest.rosrun("canopy_mcl", "perception_nodelets", PerceptionNodeletsTest)
