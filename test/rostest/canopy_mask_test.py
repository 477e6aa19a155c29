#!/usr/bin/python3
"""rostest: CanopyMaskNodelet turns a synthetic orchard snapshot into its canopy mask."""
import tempfile
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import Image

from canopy_mcl.synthetic import DatasetRequest, OrchardSpec, write_dataset
import cv2
import os

RESOLUTION = 0.05  # must match the resolution argument in canopy_mask.test


def to_msg(img, encoding, stamp, frame="uav_camera"):
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.height, msg.width = img.shape[:2]
    msg.encoding = encoding
    msg.step = img.shape[1] * (img.shape[2] if img.ndim == 3 else 1)
    msg.data = img.tobytes()
    return msg


class CanopyMaskNodeletTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("canopy_mask_test")
        cls.tmp = tempfile.TemporaryDirectory()
        spec = OrchardSpec(rows=3, trees_per_row=4, headland=4.0, missing_rate=0.0)
        gt = write_dataset(DatasetRequest(out_dir=cls.tmp.name, seed=7, snapshots=1,
                                          resolution=RESOLUTION, spec=spec, jobs=1),
                           progress=lambda s: None)
        snap = gt["snapshots"][0]
        cls.bgr = cv2.imread(os.path.join(cls.tmp.name, snap["image"]))
        cls.truth = cv2.imread(os.path.join(cls.tmp.name, snap["canopy_mask"]), 0) > 0
        cls.received = []
        cls.sub = rospy.Subscriber("canopy_mask", Image, cls.received.append)
        cls.pub = rospy.Publisher("camera/image", Image, queue_size=2, latch=False)
        deadline = rospy.Time.now() + rospy.Duration(30)
        while cls.pub.get_num_connections() == 0 or cls.sub.get_num_connections() == 0:
            if rospy.Time.now() > deadline:
                raise RuntimeError("the nodelet never connected to the test's topics")
            rospy.sleep(0.1)

    def exchange(self, msg, timeout=20.0):
        del self.received[:]
        self.pub.publish(msg)
        deadline = rospy.Time.now() + rospy.Duration(timeout)
        while not self.received and rospy.Time.now() < deadline:
            rospy.sleep(0.05)
        return self.received[0] if self.received else None

    def mask_of(self, msg):
        self.assertEqual(msg.encoding, "mono8")
        return np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.width) > 0

    def test_mask_matches_ground_truth_and_keeps_the_header(self):
        stamp = rospy.Time(1234, 5678)
        out = self.exchange(to_msg(self.bgr, "bgr8", stamp))
        self.assertIsNotNone(out, "no canopy_mask received")
        self.assertEqual(out.header.stamp, stamp)
        self.assertEqual(out.header.frame_id, "uav_camera")
        mask = self.mask_of(out)
        iou = (mask & self.truth).sum() / float((mask | self.truth).sum())
        self.assertGreaterEqual(iou, 0.9, f"IoU with ground truth {iou:.3f}")

    def test_rgb8_gives_the_same_mask_as_bgr8(self):
        a = self.exchange(to_msg(self.bgr, "bgr8", rospy.Time(1)))
        b = self.exchange(to_msg(np.ascontiguousarray(self.bgr[:, :, ::-1]), "rgb8", rospy.Time(2)))
        self.assertIsNotNone(a)
        self.assertIsNotNone(b)
        np.testing.assert_array_equal(self.mask_of(a), self.mask_of(b))

    def test_unsupported_encoding_is_dropped_and_the_nodelet_keeps_running(self):
        grey = cv2.cvtColor(self.bgr, cv2.COLOR_BGR2GRAY)
        self.assertIsNone(self.exchange(to_msg(grey, "mono8", rospy.Time(3)), timeout=2.0))
        self.assertIsNotNone(self.exchange(to_msg(self.bgr, "bgr8", rospy.Time(4))))


if __name__ == "__main__":
    rostest.rosrun("canopy_mcl", "canopy_mask", CanopyMaskNodeletTest)
