#!/usr/bin/python3
"""rostest: an amcl user's YAML loads into the LocalizationNodelet without a word about any of its
keys (amcl's own beam-model keys included), a key that is neither ours nor amcl's is warned
about once by name, and with use_map_topic false the map comes from the static_map service."""
import os
import time
import unittest

import rospy
import rostest
import yaml
from nav_msgs.msg import OccupancyGrid
from nav_msgs.srv import GetMap, GetMapResponse
from nodelet.srv import NodeletLoad
from rosgraph_msgs.msg import Log

YAML = os.path.join(os.path.dirname(os.path.realpath(__file__)), "config", "amcl_diff_robot.yaml")


def small_map():
    grid = OccupancyGrid()
    grid.header.frame_id = "map"
    grid.info.width, grid.info.height, grid.info.resolution = 60, 40, 0.1
    grid.info.origin.orientation.w = 1.0
    data = [0] * (60 * 40)
    for r in range(15, 25):        # one block of canopy outline in free space
        for c in range(25, 35):
            data[r * 60 + c] = 100
    grid.data = data
    return grid


class AmclParamsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("amcl_params_test")
        cls.log = []
        rospy.Subscriber("/rosout", Log, cls.log.append)
        cls.map_requests = 0

        def serve(_):
            cls.map_requests += 1
            return GetMapResponse(map=small_map())
        rospy.Service("static_map", GetMap, serve)
        with open(YAML) as f:
            params = yaml.safe_load(f)
        params["laser_z_hitt"] = 0.5          # a typo
        for key, value in params.items():
            rospy.set_param(f"/amcl_user/{key}", value)
        time.sleep(1.0)   # the /rosout subscription connects
        rospy.wait_for_service("/manager/load_nodelet", 30)
        assert rospy.ServiceProxy("/manager/load_nodelet", NodeletLoad)(
            name="/amcl_user", type="canopy_mcl/LocalizationNodelet", remap_source_args=[], remap_target_args=[],
            my_argv=[], bond_id="").success
        deadline = time.time() + 30
        while time.time() < deadline and not any("localizing on" in m.msg for m in cls.log):
            time.sleep(0.2)
        time.sleep(1.0)

    def messages(self, level):
        return [m.msg for m in self.log if m.name == "/manager" and m.level >= level]

    def test_only_the_typo_is_warned_about(self):
        warnings = self.messages(Log.WARN)
        about_keys = [m for m in warnings if "is not a parameter" in m]
        self.assertEqual(len(about_keys), 1, warnings)
        self.assertIn("~laser_z_hitt", about_keys[0])
        self.assertEqual([m for m in self.messages(Log.ERROR)], [])

    def test_the_map_comes_from_the_static_map_service(self):
        self.assertGreaterEqual(self.map_requests, 1)
        self.assertTrue(any("localizing on a 60 x 40 map" in m for m in self.messages(Log.INFO)), self.messages(Log.INFO))

    def test_diagnostics_say_no_scans_come(self):
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        deadline, mine = time.time() + 15, None
        while time.time() < deadline:
            msg = rospy.wait_for_message("/diagnostics", DiagnosticArray, timeout=10)
            mine = [s for s in msg.status if s.name.lstrip("/").startswith("amcl_user")]
            self.assertEqual(len(mine), 1, [s.name for s in msg.status])
            if mine[0].message == "no scans for 5 s":
                break
        self.assertEqual(mine[0].message, "no scans for 5 s")
        self.assertEqual(mine[0].level, DiagnosticStatus.WARN)
        values = {v.key: v.value for v in mine[0].values}
        self.assertEqual(values["scan rate (Hz)"], "0")
        self.assertEqual(values["converged"], "False")

    def test_set_map_takes_a_new_map_and_a_pose_on_it(self):
        from geometry_msgs.msg import PoseWithCovarianceStamped
        from nav_msgs.srv import SetMap
        rospy.wait_for_service("set_map", 10)
        grid = small_map()
        grid.info.width, grid.data = 61, [0] * (61 * 40)
        grid.data[20 * 61 + 30] = 100
        pose = PoseWithCovarianceStamped()
        pose.header.frame_id = "map"
        pose.pose.pose.position.x, pose.pose.pose.position.y = 2.0, 2.0
        pose.pose.pose.orientation.w = 1.0
        pose.pose.covariance = [0.1 if i in (0, 7, 35) else 0.0 for i in range(36)]
        self.assertTrue(rospy.ServiceProxy("set_map", SetMap)(map=grid, initial_pose=pose).success)
        outside = PoseWithCovarianceStamped()
        outside.header.frame_id = "map"
        outside.pose.pose.position.x, outside.pose.pose.orientation.w = 100.0, 1.0
        self.assertFalse(rospy.ServiceProxy("set_map", SetMap)(map=grid, initial_pose=outside).success)
        time.sleep(0.5)
        self.assertTrue(any("set_map: a 61 x 40 map" in m for m in self.messages(Log.INFO)))

    def test_the_filter_parameters_are_reconfigurable(self):
        from dynamic_reconfigure.client import Client
        client = Client("/amcl_user", timeout=10)
        config = client.update_configuration({"laser_sigma_hit": 0.3, "odom_model_type": "diff-corrected"})
        self.assertAlmostEqual(config["laser_sigma_hit"], 0.3)
        self.assertEqual(config["odom_model_type"], "diff-corrected")
        self.assertEqual(config["max_particles"], 3000)   # the YAML's, kept
        # a value the table refuses leaves the parameters as they were
        config = client.update_configuration({"laser_sigma_hit": -1.0})
        self.assertAlmostEqual(config["laser_sigma_hit"], 0.3)
        time.sleep(0.5)
        self.assertTrue(any("reconfigure refused" in m and "laser_sigma_hit" in m for m in self.messages(Log.ERROR)))
        self.assertTrue(any("reconfigured:" in m for m in self.messages(Log.INFO)))

    def test_global_localization_spreads_headings_over_the_full_circle(self):
        # amcl's default: the YAML (amcl's keys only) sets no heading range
        import math
        from geometry_msgs.msg import PoseArray
        from std_srvs.srv import Empty
        clouds = []
        rospy.Subscriber("/particlecloud", PoseArray, clouds.append)
        time.sleep(1.0)   # the subscription connects (and the latched cloud of the YAML's pose comes)
        before = len(clouds)
        rospy.wait_for_service("/global_localization", 10)
        rospy.ServiceProxy("/global_localization", Empty)()
        deadline = time.time() + 10
        while time.time() < deadline and len(clouds) == before:
            time.sleep(0.1)
        self.assertGreater(len(clouds), before, "no particlecloud after global_localization")
        yaws = [2 * math.atan2(p.orientation.z, p.orientation.w) for p in clouds[-1].poses]
        wide = sum(abs(math.remainder(y, 2 * math.pi)) > 1.0 for y in yaws)
        self.assertGreater(wide, len(yaws) / 3, "headings within +-1 rad: not amcl's +-pi")

    def test_the_yamls_values_are_taken(self):
        # the start pose of the YAML (amcl's habit), not a global start
        self.assertTrue(any("initial pose" in m for m in self.messages(Log.INFO)), self.messages(Log.INFO))


if __name__ == "__main__":
    rostest.rosrun("canopy_mcl", "amcl_params", AmclParamsTest)
