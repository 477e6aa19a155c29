"""rviz_on_map: rviz with the package's display config (config/localization.rviz), opened on the
map: the top-down view centred on the map and scaled to show it whole. It waits for the map's
metadata (map_metadata, latched), writes the config with that view into a temporary file and
runs rviz on it in this node's namespace (the config's topics are relative)."""
import os
import shutil
import sys
import tempfile

import yaml

VIEW_PIXELS = 800   # the map's longer side on the screen


def centred_config(config_text, origin_x, origin_y, width_m, height_m):
    """The rviz config with its current view centred on the map's rectangle and scaled to it."""
    config = yaml.safe_load(config_text)
    view = config["Visualization Manager"]["Views"]["Current"]
    view["Class"] = "rviz/TopDownOrtho"
    view["X"] = float(origin_x + width_m / 2)
    view["Y"] = float(origin_y + height_m / 2)
    view["Scale"] = float(VIEW_PIXELS / max(width_m, height_m, 1e-6))
    view["Angle"] = 0.0
    return yaml.safe_dump(config, sort_keys=False)


def main():
    import rospkg
    import rospy
    from nav_msgs.msg import MapMetaData
    rospy.init_node("rviz_on_map", anonymous=True)
    rviz = shutil.which("rviz")
    if rviz is None:
        rospy.logfatal("rviz_on_map: rviz is not installed (apt-get install rviz)")
        return 1
    template = os.path.join(rospkg.RosPack().get_path("canopy_mcl"), "config", "localization.rviz")
    try:
        info = rospy.wait_for_message("map_metadata", MapMetaData, timeout=120)
    except rospy.ROSException:
        rospy.logwarn("rviz_on_map: no map_metadata in 120 s: rviz opens on the map frame's origin")
        info = None
    with open(template) as f:
        text = f.read()
    if info is not None:
        text = centred_config(text, info.origin.position.x, info.origin.position.y,
                              info.width * info.resolution, info.height * info.resolution)
    out = tempfile.NamedTemporaryFile("w", prefix="canopy_mcl_", suffix=".rviz", delete=False)
    with out:
        out.write(text)
    remaps = [a for a in sys.argv[1:] if ":=" in a]   # roslaunch's __name, __log and remappings
    os.execv(rviz, [rviz, "-d", out.name, *remaps])


if __name__ == "__main__":
    sys.exit(main())
