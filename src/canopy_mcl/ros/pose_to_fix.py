"""pose_to_fix: the localized pose on the Earth, as sensor_msgs/NavSatFix.

The map node of a georeferenced map (a GeoTIFF's: canopy_map_server, or CanopyMapNodelet on
build_canopy_map's YAML) sets its georeference as parameters; this node turns each amcl_pose
into latitude and longitude with it (perception.georeference, pyproj).

Subscribes  amcl_pose          geometry_msgs/PoseWithCovarianceStamped, in the map frame
Publishes   amcl_fix           sensor_msgs/NavSatFix: latitude, longitude (altitude NaN), the
                               pose's position covariance turned into east-north (approximated)
Parameters  ~georeference      the map node's georeference parameters (default
                               canopy_map/georeference, the launch files' map node), read once
                               they appear
            ~frame_id          the fix's frame (default base_link)
"""
import math
import sys
import time

import numpy as np
import rospy
from geometry_msgs.msg import PoseWithCovarianceStamped
from sensor_msgs.msg import NavSatFix

from canopy_mcl.perception.georeference import Georeference, GeoreferenceError
from canopy_mcl.ros.messages import nav_sat_fix


class PoseToFix:
    def __init__(self, georeference: Georeference, frame_id):
        self.georeference, self.frame_id = georeference, frame_id
        self.pub = rospy.Publisher("amcl_fix", NavSatFix, queue_size=10)

    def on_pose(self, msg):
        p = msg.pose.pose.position
        lat, lon = self.georeference.to_wgs84(p.x, p.y)
        c = np.array(msg.pose.covariance).reshape(6, 6)[:2, :2]
        yaw = self.georeference.yaw   # map axes -> grid east-north
        r = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        self.pub.publish(nav_sat_fix(msg.header.stamp, self.frame_id, float(lat), float(lon), r @ c @ r.T))


def wait_for_georeference(name):
    """The Georeference under parameter `name` once the map node has set it; None at shutdown."""
    logged = False
    while not rospy.is_shutdown():
        if rospy.has_param(name):
            return Georeference.from_dict(rospy.get_param(name))
        if not logged:
            rospy.loginfo(f"pose_to_fix: waiting for {rospy.resolve_name(name)} (a georeferenced map: a GeoTIFF's)")
            logged = True
        time.sleep(0.5)   # wall time: a simulated clock may not run yet
    return None


def main():
    rospy.init_node("pose_to_fix")
    name = rospy.get_param("~georeference", "canopy_map/georeference")
    try:
        georeference = wait_for_georeference(name)
    except GeoreferenceError as e:
        rospy.logfatal(f"pose_to_fix: {name}: {e}")
        return 1
    if georeference is None:
        return 0
    node = PoseToFix(georeference, rospy.get_param("~frame_id", "base_link"))
    rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped, node.on_pose, queue_size=10)
    rospy.loginfo(f"pose_to_fix: amcl_pose -> amcl_fix through {georeference.crs}")
    rospy.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
