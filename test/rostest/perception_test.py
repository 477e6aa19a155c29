#!/usr/bin/python3
"""rostest: CanopyMapNodelet and VirtualScanNodelet on a synthetic orchard, against the core."""
import math
import os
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

from canopy_mcl import _core
from canopy_mcl.msg import CanopyArray
from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, Vehicle, make_orchard, write_dataset

RES = 0.05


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
        load("canopy_map", "canopy_mcl/CanopyMapNodelet",
             {"image": cls.map_path, "resolution": RES, "frame_id": "map"})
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
        core = _core.build_canopy_map(_core.extract_canopies(img, RES)["mask"], RES)["image"]
        expected = np.where(core == 255, 100, np.where(core == 0, 0, -1))[::-1].ravel()
        np.testing.assert_array_equal(np.array(grid.data, np.int8), expected.astype(np.int8))
        np.testing.assert_array_equal(np.array(served.data, np.int8), expected.astype(np.int8))

    def test_scan_from_the_detected_vehicle_equals_the_core_scan(self):
        scan = self.exchange(self.tracking)
        self.assertIsNotNone(scan, "no scan")
        self.assertEqual(scan.header.frame_id, "base_link")
        self.assertAlmostEqual(scan.angle_min, -scan.angle_max, places=6)
        self.assertEqual(len(scan.ranges), 360)
        u, v = _core.detect_vehicle(self.tracking)[:2]
        self.assertLess(math.hypot(u + 0.5 - self.vehicle_px[0], v + 0.5 - self.vehicle_px[1]), 2.0)
        # the nodelet extracts where its scan reaches: the default 6.5 m and the window's margin
        mask = _core.extract_canopies_around(self.tracking, u, v, (6.5 + _core.scan_window_margin_m) / RES, RES)["mask"]
        core = _core.virtual_scan(mask, u, v, RES)
        np.testing.assert_array_equal(np.array(scan.ranges, np.float32), core["ranges"])
        self.assertGreater(core["valid_beams"], 100)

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
        self.assertEqual(len(arr.canopies), len(around["canopies"]))
        self.assertGreaterEqual(len(arr.canopies), 4)
        # metres relative to the vehicle: the nearest canopy centre is a few metres away
        nearest = min(math.hypot(c.centroid.x, c.centroid.y) for c in arr.canopies)
        self.assertTrue(2.0 < nearest < 6.0, nearest)


if __name__ == "__main__":
    rostest.rosrun("canopy_mcl", "perception_nodelets", PerceptionNodeletsTest)
