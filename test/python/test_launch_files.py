"""The launch files as a ROS user drives them: topics renamed by argument, relative names in the
rviz config (it works under a namespace), and rviz opened on the map."""
import os

import pytest
import yaml

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
roslaunch = pytest.importorskip("roslaunch")


def config_of(launch, *args):
    from roslaunch.config import ROSLaunchConfig
    from roslaunch.xmlloader import XmlLoader
    config = ROSLaunchConfig()
    XmlLoader().load(os.path.join(ROOT, "launch", launch), config, argv=["roslaunch", *args], verbose=False)
    return config


def nodes_of(launch, *args):
    return {n.name: n for n in config_of(launch, *args).nodes}


def test_scan_and_map_topics_are_renamed_by_argument():
    nodes = nodes_of("localization.launch", "map_image:=/data/MAP.tif", "scan_topic:=canopy_scan",
                     "map_topic:=canopy_map")
    remaps = {name: dict(n.remap_args) for name, n in nodes.items()}
    assert remaps["localization"]["scan"] == "canopy_scan" and remaps["localization"]["map"] == "canopy_map"
    assert remaps["virtual_scan"]["scan"] == "canopy_scan"
    assert remaps["virtual_scan"]["map_metadata"] == "canopy_map_metadata"
    assert remaps["canopy_map"]["map"] == "canopy_map"
    assert nodes["canopy_map"].type == "canopy_map_server"   # an image: the map node reads it
    assert "pose_to_fix" in nodes
    # the defaults are amcl's names
    defaults = {name: dict(n.remap_args) for name, n in nodes_of("localization.launch", "map_image:=/M.tif").items()}
    assert defaults["localization"]["scan"] == "scan" and defaults["localization"]["map"] == "map"


def test_a_map_yaml_is_served_by_the_map_node_and_an_image_needs_no_resolution():
    # a process of its own: a map that cannot be loaded ends it, not the nodelet manager
    config = config_of("localization.launch", "map_yaml:=/data/map.yaml")
    assert {n.name: n for n in config.nodes}["canopy_map"].type == "canopy_map_server"
    assert config.params["/canopy_map/map_yaml"].value == "/data/map.yaml"
    assert config.params["/canopy_map/image"].value == ""   # set empty: no earlier launch's image is left
    params = config_of("localization.launch", "map_image:=/data/MAP.tif").params
    assert "/canopy_map/resolution" not in params       # a GeoTIFF's own scale, not a default
    assert "/virtual_scan/resolution" not in params     # the map's, for an orthophoto stream


def test_the_rviz_config_uses_relative_topics():
    with open(os.path.join(ROOT, "config", "localization.rviz")) as f:
        text = f.read()
    config = yaml.safe_load(text)
    topics = [v for k, v in _items(config) if k.endswith("Topic")]
    assert topics and all(not t.startswith("/") for t in topics), topics


def test_rviz_opens_centred_on_the_map():
    from canopy_mcl.ros.rviz_on_map import VIEW_PIXELS, centred_config
    with open(os.path.join(ROOT, "config", "localization.rviz")) as f:
        text = f.read()
    view = yaml.safe_load(centred_config(text, 0.0, 0.0, 170.8, 254.4))["Visualization Manager"]["Views"]["Current"]
    assert (view["X"], view["Y"]) == pytest.approx((85.4, 127.2))
    assert view["Scale"] == pytest.approx(VIEW_PIXELS / 254.4)


def _items(node):
    if isinstance(node, dict):
        for k, v in node.items():
            if isinstance(v, (dict, list)):
                yield from _items(v)
            else:
                yield k, v
    elif isinstance(node, list):
        for v in node:
            yield from _items(v)
