// canopy_mcl/CanopyMapNodelet: a map_server map (ours from build_canopy_map, or map_saver's),
// served as map_server serves it (Debian has none). A top-view image is served by
// canopy_map_server instead, which reads it as build_canopy_map does.
//
// Parameters  ~map_yaml     the map_server YAML
//             ~frame_id     default "map"
// Publishes   map           nav_msgs/OccupancyGrid, latched
//             map_metadata  nav_msgs/MapMetaData, latched
// Services    static_map    nav_msgs/GetMap
// tf          ~utm_frame_id (utm) -> ~frame_id, static, for a map YAML with a georeference block
//             (build_canopy_map's of a GeoTIFF); then also ~georeference/{crs,easting,northing,yaw}
// A map that cannot be loaded fails the nodelet's load with the reason, as map_server exits.
#include <nav_msgs/GetMap.h>
#include <nav_msgs/MapMetaData.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <memory>
#include <string>

#include "canopy_mcl/canopy_map.h"
#include "ros_conversions.h"

namespace canopy_mcl {

class CanopyMapNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    pnh.param<std::string>("frame_id", frame_id_, "map");
    std::string yaml;
    pnh.param<std::string>("map_yaml", yaml, "");
    CanopyMap map;
    try {
      if (!pnh.hasParam("map_yaml") && pnh.hasParam("image"))
        throw std::invalid_argument("~image is served by canopy_map_server (rosrun canopy_mcl canopy_map_server "
                                    "_image:=IMAGE), which reads GeoTIFFs; this nodelet serves a ~map_yaml");
      if (yaml.empty()) throw std::invalid_argument("~map_yaml (a map_server YAML) is not set");
      map = loadMapServerFiles(yaml);
      NODELET_INFO("canopy map: %d x %d cells at %.4f m from %s", map.width(), map.height(), map.resolution,
                   yaml.c_str());
      grid_ = toOccupancyGrid(map, frame_id_, ros::Time::now());
    } catch (const std::exception& e) {
      // As map_server: no map, no node. The loader then exits with the error, which ends a
      // launch that marks it required (perception.launch), instead of a pipeline waiting for a
      // map that never comes.
      NODELET_FATAL("no canopy map: %s", e.what());
      throw std::runtime_error(std::string("no canopy map: ") + e.what());
    }
    map_pub_ = nh.advertise<nav_msgs::OccupancyGrid>("map", 1, true);
    meta_pub_ = nh.advertise<nav_msgs::MapMetaData>("map_metadata", 1, true);
    map_pub_.publish(grid_);
    meta_pub_.publish(grid_.info);
    service_ = nh.advertiseService("static_map", &CanopyMapNodelet::onGetMap, this);
    if (map.georeference.valid()) publishGeoreference(pnh, map.georeference);
  }

  // The map's place on the Earth: the static utm -> map transform, and the georeference as
  // parameters (~georeference/crs, easting, northing, yaw) for the nodes that convert poses.
  void publishGeoreference(ros::NodeHandle& pnh, const Georeference& g) {
    std::string utm_frame;
    pnh.param<std::string>("utm_frame_id", utm_frame, "utm");
    pnh.setParam("georeference/crs", g.crs);
    pnh.setParam("georeference/easting", g.easting);
    pnh.setParam("georeference/northing", g.northing);
    pnh.setParam("georeference/yaw", g.yaw);
    static_tf_ = std::make_unique<tf2_ros::StaticTransformBroadcaster>();
    static_tf_->sendTransform(toTransform(g, utm_frame, frame_id_, ros::Time::now()));
    NODELET_INFO("georeferenced: %s -> %s, the map's origin at easting %.2f, northing %.2f in %s, yaw %.4f rad",
                 utm_frame.c_str(), frame_id_.c_str(), g.easting, g.northing, g.crs.c_str(), g.yaw);
  }

  bool onGetMap(nav_msgs::GetMap::Request&, nav_msgs::GetMap::Response& res) {
    res.map = grid_;
    return true;
  }

  std::string frame_id_;
  nav_msgs::OccupancyGrid grid_;
  ros::Publisher map_pub_, meta_pub_;
  ros::ServiceServer service_;
  std::unique_ptr<tf2_ros::StaticTransformBroadcaster> static_tf_;  // only for a georeferenced map
};

}  // namespace canopy_mcl

PLUGINLIB_EXPORT_CLASS(canopy_mcl::CanopyMapNodelet, nodelet::Nodelet)
