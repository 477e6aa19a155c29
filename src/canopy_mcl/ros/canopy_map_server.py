"""canopy_map_server: the canopy map of a top-view image, or a map_server YAML, served as
map_server serves a map.

The image is read as build_canopy_map reads it (perception.imagery): a GeoTIFF's ground scale and
no-data area (no-data cells are unknown in the map), any other image with its scale given. The
extraction is the core's, with the perception parameters (config/perception.yaml).

Parameters  ~image        the top-view image (GeoTIFF, or any format OpenCV reads), or
            ~map_yaml     a map_server YAML (ours from build_canopy_map, or map_saver's), read
                          by the core as CanopyMapNodelet reads it
            ~resolution   its metres per pixel; unset: the GeoTIFF's georeference, or
            ~row_spacing, ~tree_spacing  the orchard's spacings (m) to calibrate it from the trees
            ~frame_id     default "map"
            ~utm_frame_id default "utm": for a GeoTIFF, the static ~utm_frame_id -> ~frame_id
                          transform (the map's place in a UTM zone) and ~georeference/{crs,
                          easting, northing, yaw}
            ~mode, ~soil_hue, ~hsv_lower, ~hsv_upper, ~min_canopy_area, ~separate_touching
            ~working_resolution_m, ...  the auto mode's table (_core.extractor_parameters())
Publishes   map           nav_msgs/OccupancyGrid, latched
            map_metadata  nav_msgs/MapMetaData, latched
Services    static_map    nav_msgs/GetMap
A map that cannot be read, or an image without a scale, ends the node with the reason (exit status 1),
as map_server does with a bad map: the launch files mark it required.
"""
import sys

import rospy
from nav_msgs.msg import MapMetaData, OccupancyGrid
from nav_msgs.srv import GetMap, GetMapResponse
from tf2_msgs.msg import TFMessage

from canopy_mcl import _core
from canopy_mcl.experiments.scene import check_extraction
from canopy_mcl.perception.georeference import Georeference
from canopy_mcl.perception.imagery import ImageError, read_top_view, scale_of
from canopy_mcl.ros.messages import georeference_tf, occupancy_grid

SCALE_NAMES = ("map_resolution:=", "~row_spacing", "~tree_spacing")  # the launch argument, the node's parameters
EXTRACTION_KEYS = {"mode": "mode", "soil_hue": "soil_hue", "hsv_lower": "hsv_lower", "hsv_upper": "hsv_upper",
                   "min_canopy_area": "min_canopy_area_m2", "separate_touching": "separate_touching"}


def _auto_options():
    """The auto mode's table parameters (_core.extractor_parameters()) that are set: the core
    checks each against its range, and one outside it ends the node naming it, as a bad map does."""
    return {p["name"]: rospy.get_param("~" + p["name"]) for p in _core.extractor_parameters()
            if rospy.has_param("~" + p["name"])}


def _optional_float(name):
    """A private parameter as a float; None when unset or empty (a launch argument left empty)."""
    value = rospy.get_param(name, "")
    if value == "" or value is None:
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ImageError(f"{name} must be a number, got {value!r}") from None


def build_grid(image, resolution=None, row_spacing=None, tree_spacing=None, frame_id="map", extraction=None):
    """(OccupancyGrid, its Georeference or None, a line saying what was built) for `image`;
    ImageError (unreadable, no scale) or ExperimentError (no canopies, no ground) names the
    problem."""
    view = read_top_view(image)
    resolution, how = scale_of(view, resolution, row_spacing, tree_spacing, SCALE_NAMES)
    result = _core.extract_canopies(view.bgr, resolution, valid=view.valid, **(extraction or {}))
    check_extraction(result, image, resolution, need_ground=True)
    built = _core.build_canopy_map(result.mask, resolution, valid=result.valid)
    grid = occupancy_grid(built["image"], resolution, frame_id, rospy.Time.now())
    unknown_outside = 0 if view.valid is None else int((view.valid == 0).sum())
    h, w = built["image"].shape
    line = (f"canopy map: {len(result.canopies)} canopies, {w} x {h} cells at {resolution:.4g} m "
            f"({how}) from {image}" + (f"; {unknown_outside} no-data cells unknown" if unknown_outside else ""))
    if view.georeference_note:
        line += f"; not georeferenced: {view.georeference_note}"
    return grid, view.georeference, line


def load_grid(yaml, frame_id="map", stamp=None):
    """(OccupancyGrid, its Georeference or None, a line saying what was served) for a map_server
    YAML; ValueError or RuntimeError names the problem (the core's reading, as the nodelet's)."""
    loaded = _core.load_canopy_map(yaml)
    grid = occupancy_grid(loaded["image"], loaded["resolution"], frame_id, stamp, loaded["origin"])
    georeference = loaded["georeference"] and Georeference.from_dict(loaded["georeference"])
    h, w = loaded["image"].shape
    return grid, georeference, f"canopy map: {w} x {h} cells at {loaded['resolution']:.4g} m from {yaml}"


def publish_georeference(georeference, utm_frame, map_frame):
    """The static utm -> map transform (latched on /tf_static, as tf2_ros's static broadcaster
    does), and the georeference as ~georeference/{crs,easting,northing,yaw} for pose_to_fix."""
    rospy.set_param("~georeference", georeference.as_dict())
    publisher = rospy.Publisher("/tf_static", TFMessage, queue_size=1, latch=True)
    publisher.publish(georeference_tf(georeference, utm_frame, map_frame, rospy.Time.now()))
    rospy.loginfo(f"georeferenced: {utm_frame} -> {map_frame}, the map's origin at easting {georeference.easting:.2f}, "
                  f"northing {georeference.northing:.2f} in {georeference.crs}, yaw {georeference.yaw:.4f} rad")
    return publisher


def main():
    rospy.init_node("canopy_map")
    extraction = {}
    for key, arg in EXTRACTION_KEYS.items():
        if rospy.has_param("~" + key):
            extraction[arg] = rospy.get_param("~" + key)
    options = _auto_options()
    if options:
        extraction["options"] = options
    frame_id = rospy.get_param("~frame_id", "map")
    try:
        image, yaml = rospy.get_param("~image", ""), rospy.get_param("~map_yaml", "")
        if image and yaml:
            raise ImageError(f"both ~image ({image}) and ~map_yaml ({yaml}) are set: serve one map")
        if yaml:
            grid, georeference, line = load_grid(yaml, frame_id, rospy.Time.now())
        elif image:
            grid, georeference, line = build_grid(image, _optional_float("~resolution"), _optional_float("~row_spacing"),
                                                  _optional_float("~tree_spacing"), frame_id, extraction)
        else:
            raise ImageError("neither ~image (a top-view image to build the map from) nor ~map_yaml is set")
    except (ValueError, OSError, RuntimeError) as e:  # ImageError, ExperimentError: the input's
        rospy.logfatal(f"no canopy map: {e}")
        return 1
    rospy.loginfo(line)
    map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1, latch=True)
    meta_pub = rospy.Publisher("map_metadata", MapMetaData, queue_size=1, latch=True)
    map_pub.publish(grid)
    meta_pub.publish(grid.info)
    rospy.Service("static_map", GetMap, lambda _req: GetMapResponse(map=grid))
    if georeference is not None:
        tf_static = publish_georeference(georeference, rospy.get_param("~utm_frame_id", "utm"), frame_id)  # kept while the node runs
    rospy.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
