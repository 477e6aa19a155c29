"""Shared by the rostests that drive localization.launch: its map nodelet loaded with an image."""
import time

import rospy
from nodelet.srv import NodeletLoad
from std_srvs.srv import Empty


def load_map(name, image, resolution, timeout=60.0):
    """A CanopyMapNodelet `/name` on `image` in the launch's manager; returns once the localizer
    holds its map (global_localization is refused until then)."""
    rospy.set_param(f"/{name}/image", image)
    rospy.set_param(f"/{name}/resolution", resolution)
    rospy.wait_for_service("/canopy_mcl_manager/load_nodelet", 30)
    assert rospy.ServiceProxy("/canopy_mcl_manager/load_nodelet", NodeletLoad)(
        name=f"/{name}", type="canopy_mcl/CanopyMapNodelet", remap_source_args=[], remap_target_args=[],
        my_argv=[], bond_id="").success
    rospy.wait_for_service("/global_localization", 30)
    deadline = time.time() + timeout
    while True:
        try:
            rospy.ServiceProxy("/global_localization", Empty)()
            return
        except rospy.ServiceException:
            assert time.time() < deadline, "the localizer never got its map"
            time.sleep(0.5)
