#!/usr/bin/python3
"""rostest: what a restart of the LocalizationNodelet does with amcl's save_pose_rate on.

The filter saves its estimate as ~initial_pose_x/y/a and ~initial_cov_* while it runs; a restart
(here: the nodelet's loader stopped and started again, the parameter server kept) resumes from
that pose, and the first scan confirms it. Parameters that no longer hold (the robot carried
elsewhere, or left by an earlier launch) are refused by the first scan, with a warning, and a
global search finds the robot."""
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
from flights import record_narrow_passage
from pipeline_setup import start_map_server

SECONDS = 40             # of the narrow passage: three parts of it, one per run of the nodelet
PARTS = ((0, 15), (15, 10), (25, 15))  # (start, duration) s of the flight
SAVE_POSE_RATE = 5.0     # Hz: the saved pose lags the robot by at most 0.2 s of the flight
STALE_OFFSET = 18.8      # m: how far the stale pose lies from the robot
REFUSAL = "fit a place elsewhere better"


class Recorder:
    def __init__(self):
        self.truth, self.poses, self.stats, self.log = {}, [], [], []
        rospy.Subscriber("/ground_truth", PoseStamped, self.on_truth, queue_size=500)
        rospy.Subscriber("/amcl_pose", PoseWithCovarianceStamped, self.poses.append, queue_size=500)
        rospy.Subscriber("/localization/filter_stats", FilterStats, self.stats.append, queue_size=500)
        rospy.Subscriber("/rosout", Log, self.log.append, queue_size=500)

    def on_truth(self, msg):
        self.truth[round(msg.header.stamp.to_sec(), 6)] = (msg.pose.position.x, msg.pose.position.y)

    def mark(self):
        return len(self.poses), len(self.stats), len(self.log)

    def error(self, pose):
        xy = self.truth.get(round(pose.header.stamp.to_sec(), 6))
        return None if xy is None else math.dist(xy, (pose.pose.pose.position.x, pose.pose.pose.position.y))

    def warnings(self, logs):
        return [m.msg for m in logs if m.level >= Log.WARN]


def start_localizer():
    """The LocalizationNodelet in the manager, as localization.launch loads it; stopping the
    returned loader unloads it."""
    return subprocess.Popen(["rosrun", "nodelet", "nodelet", "load", "canopy_mcl/LocalizationNodelet",
                             "/canopy_mcl_manager", "__name:=localization"], start_new_session=True)


def stop(process):
    os.killpg(process.pid, signal.SIGINT)
    try:
        process.wait(20)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
    time.sleep(1.0)  # the manager unloads it


def play(bag, start, duration):
    subprocess.run(["rosbag", "play", "--clock", "-q", "-d", "2", "-s", str(start), "-u", str(duration), bag],
                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, check=True, timeout=duration * 3 + 60)
    time.sleep(2.0)  # the last scans reach the filter, the last pose is saved


def wait_for_localizer(timeout=60.0):
    rospy.wait_for_service("/global_localization", timeout)


class RestartTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("restart_test")
        cls.tmp = tempfile.TemporaryDirectory()
        cls.bag, map_img, res = record_narrow_passage(cls.tmp.name, SECONDS, frame_rate=5)
        cls.rec = Recorder()
        rospy.set_param("/localization/save_pose_rate", SAVE_POSE_RATE)
        for key in ("initial_pose_x", "initial_pose_y", "initial_pose_a"):
            if rospy.has_param(f"/localization/{key}"):
                rospy.delete_param(f"/localization/{key}")
        cls.marks, cls.saved = [], []
        loader = start_localizer()
        wait_for_localizer()
        start_map_server("restart_map", map_img, res)
        for k, (start, duration) in enumerate(PARTS):
            if k > 0:  # a restart: the parameter server keeps what the last run saved
                stop(loader)
                if k == 2:  # the robot was carried away while the node was down: the saved pose is stale
                    x, y = rospy.get_param("/localization/initial_pose_x"), rospy.get_param("/localization/initial_pose_y")
                    cls.stale_from = (x, y)
                    rospy.set_param("/localization/initial_pose_y", y + STALE_OFFSET if y < 40 else y - STALE_OFFSET)
                loader = start_localizer()
                wait_for_localizer()
            cls.marks.append(cls.rec.mark())
            play(cls.bag, start, duration)
            cls.saved.append({key: rospy.get_param(f"/localization/{key}", None)
                              for key in ("initial_pose_x", "initial_pose_y", "initial_pose_a", "initial_cov_xx")})
        cls.marks.append(cls.rec.mark())
        stop(loader)

    def part(self, k):
        (p0, s0, l0), (p1, s1, l1) = self.marks[k], self.marks[k + 1]
        return self.rec.poses[p0:p1], self.rec.stats[s0:s1], self.rec.log[l0:l1]

    def test_1_the_running_filter_saves_its_pose(self):
        poses, _, _ = self.part(0)
        self.assertTrue(poses, "no pose in the first run")
        saved = self.saved[0]
        self.assertIsNotNone(saved["initial_pose_x"], "save_pose_rate: ~initial_pose_x never set")
        last = self.rec.error(poses[-1])
        self.assertIsNotNone(last)
        self.assertLess(last, 0.5, "the first run never localized")
        self.assertLess(math.dist((saved["initial_pose_x"], saved["initial_pose_y"]),
                                  (poses[-1].pose.pose.position.x, poses[-1].pose.pose.position.y)), 0.5)
        self.assertLess(saved["initial_cov_xx"], 0.25)

    def test_2_a_restart_resumes_from_the_saved_pose(self):
        poses, stats, logs = self.part(1)
        self.assertTrue(poses and stats, "no pose after the restart")
        first = self.rec.error(poses[0])
        print(f"after the restart: first pose {first:.3f} m off, last {self.rec.error(poses[-1]):.3f} m")
        self.assertLess(first, 1.0, "the restart did not resume from the saved pose")
        self.assertFalse(any(s.seeded for s in stats), "the restart ran a global search")
        self.assertEqual([m for m in self.rec.warnings(logs) if REFUSAL in m], [])
        self.assertTrue(all(self.rec.error(p) < 1.0 for p in poses if self.rec.error(p) is not None))

    def test_3_a_stale_saved_pose_is_refused_and_the_robot_found(self):
        poses, stats, logs = self.part(2)
        self.assertTrue(poses and stats, "no pose after the second restart")
        refusals = [m for m in self.rec.warnings(logs) if REFUSAL in m]
        self.assertEqual(len(refusals), 1, self.rec.warnings(logs))
        self.assertTrue(any(s.seeded for s in stats[:5]), "no global search after the refusal")
        errors = [self.rec.error(p) for p in poses]
        errors = [e for e in errors if e is not None]
        print(f"stale pose {STALE_OFFSET} m off: errors first {errors[0]:.2f} m, last {errors[-1]:.3f} m")
        self.assertLess(errors[-1], 0.5, "the robot was not found after the refusal")


if __name__ == "__main__":
    rostest.rosrun("canopy_mcl", "restart", RestartTest)
