#!/usr/bin/python3
"""rostest: a flight bag played with `rosbag play --loop` into localization.launch. At each loop
time goes back and the robot is back at the start: every loop must localize about as fast as the
first, with the same filter updates, and no scan may be lost or dropped."""
import math
import os
import signal
import subprocess
import tempfile
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from rosgraph_msgs.msg import Log

from canopy_mcl.msg import FilterStats
from pipeline_setup import load_map
from flights import record_narrow_passage

LOOPS = 3
SECONDS = 20         # of the narrow passage per loop; the first loop settles in 2-4
PLAY_RATE = 2.0
SETTLING_MARGIN = 10.0  # s of the flight a later loop may take beyond the first loop's settling


class PerLoop:
    """Messages of one topic split into loops: a loop begins where the header stamps go back."""

    def __init__(self, topic, kind):
        self.loops, self.last = [[]], None
        self.sub = rospy.Subscriber(topic, kind, self.add, queue_size=200)

    def add(self, msg):
        t = msg.header.stamp.to_sec()
        if self.last is not None and t < self.last:
            self.loops.append([])
        self.last = t
        self.loops[-1].append(msg)


class BagLoopTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("bag_loop_test")
        cls.tmp = tempfile.TemporaryDirectory()
        flight, map_img, res = record_narrow_passage(cls.tmp.name, SECONDS, frame_rate=5)

        cls.truth = PerLoop("/ground_truth", PoseStamped)
        cls.poses = PerLoop("/amcl_pose", PoseWithCovarianceStamped)
        cls.stats = PerLoop("/localization/filter_stats", FilterStats)
        cls.log = []
        rospy.Subscriber("/rosout", Log, cls.log.append)

        load_map("loop_map", map_img, res)

        # -d: the subscribers connect before the first message
        play = subprocess.Popen(["rosbag", "play", "--clock", "--loop", "-q", "-d", "2", "-r", str(PLAY_RATE),
                                 flight], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
        deadline = time.time() + 2 + LOOPS * SECONDS / PLAY_RATE * 3 + 60
        while len(cls.truth.loops) <= LOOPS and time.time() < deadline and play.poll() is None:
            time.sleep(0.2)
        time.sleep(2.0)   # the last scans of the last loop reach the filter
        os.killpg(play.pid, signal.SIGINT)
        try:
            play.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(play.pid, signal.SIGKILL)

    def loop(self, k):
        """(settling s of the flight, filter updates, stats) of loop k (0-based)."""
        truth = {round(m.header.stamp.to_sec(), 6): (m.pose.position.x, m.pose.position.y)
                 for m in self.truth.loops[k]}
        t0 = min(truth)
        inside = [m.header.stamp.to_sec() - t0 for m in self.poses.loops[k]
                  if round(m.header.stamp.to_sec(), 6) in truth and
                  math.dist((m.pose.pose.position.x, m.pose.pose.position.y),
                            truth[round(m.header.stamp.to_sec(), 6)]) < 1.0]
        return (min(inside) if inside else None), len(self.stats.loops[k]), self.stats.loops[k]

    def test_1_every_loop_is_played_and_localized(self):
        self.assertGreater(len(self.truth.loops), LOOPS, f"only {len(self.truth.loops)} loops played")
        self.assertGreaterEqual(len(self.poses.loops), LOOPS, "the filter's poses do not show the loops")
        first, updates0, _ = self.loop(0)
        self.assertIsNotNone(first, "the first loop never came within 1 m")
        settling, updates = [first], [updates0]
        for k in range(1, LOOPS):
            s, u, _ = self.loop(k)
            self.assertIsNotNone(s, f"loop {k + 1} never came within 1 m")
            settling.append(s)
            updates.append(u)
        print(f"settling per loop (s of the flight): {[round(s, 1) for s in settling]}; filter updates {updates}")
        self.assertTrue(all(s <= first + SETTLING_MARGIN for s in settling[1:]), settling)
        # the same flight, the same updates: a loop that dropped scans would have fewer
        self.assertTrue(all(abs(u - updates0) <= 2 for u in updates[1:]), updates)

    def test_2_no_scan_lost_or_dropped(self):
        for k in range(LOOPS):
            stats = self.loop(k)[2]
            self.assertTrue(stats, f"no filter update in loop {k + 1}")
            self.assertEqual(max(s.lost_scans for s in stats), 0, f"loop {k + 1} lost scans")
            self.assertEqual(max(s.dropped_scans for s in stats), 0, f"loop {k + 1} dropped scans")

    def test_3_each_loop_said_once_and_nothing_else_warned(self):
        mine = [m.msg for m in self.log if m.name == "/canopy_mcl_manager" and m.level >= Log.WARN]
        backwards = [m for m in mine if "time went backwards" in m]
        self.assertGreaterEqual(len(backwards), LOOPS - 1, mine)
        self.assertLessEqual(len(backwards), len(self.truth.loops) - 1, mine)
        others = [m for m in mine if "time went backwards" not in m]
        self.assertEqual(others, [], "warnings besides the loops")


if __name__ == "__main__":
    rostest.rosrun("canopy_mcl", "bag_loop", BagLoopTest)
