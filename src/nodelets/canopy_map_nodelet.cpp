// canopy_mcl/CanopyMapNodelet: the canopy map, as map_server would serve it (Debian has none).
//
// Parameters  ~map_yaml     a map_server YAML (ours or map_saver's); or else
//             ~image        a top-view image, with
//             ~resolution   its metres per pixel, and the extraction parameters (~mode,
//                           ~hsv_lower, ~hsv_upper, ~min_canopy_area, ~separate_touching)
//             ~frame_id     default "map"
// Publishes   map           nav_msgs/OccupancyGrid, latched
//             map_metadata  nav_msgs/MapMetaData, latched
// Services    static_map    nav_msgs/GetMap
// A bad file or parameter is logged; the nodelet keeps running without a map.
#include <nav_msgs/GetMap.h>
#include <nav_msgs/MapMetaData.h>
#include <nodelet/nodelet.h>
#include <opencv2/imgcodecs.hpp>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <string>

#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/canopy_map.h"
#include "ros_conversions.h"
#include "ros_params.h"

namespace canopy_mcl {

class CanopyMapNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    pnh.param<std::string>("frame_id", frame_id_, "map");
    std::string yaml, image;
    pnh.param<std::string>("map_yaml", yaml, "");
    pnh.param<std::string>("image", image, "");
    try {
      CanopyMap map;
      if (!yaml.empty()) {
        map = loadMapServerFiles(yaml);
        NODELET_INFO("canopy map: %d x %d cells at %.4f m from %s", map.width(), map.height(),
                     map.resolution, yaml.c_str());
      } else if (!image.empty()) {
        double resolution = 0;
        if (!pnh.getParam("resolution", resolution))
          throw std::invalid_argument("~resolution (metres per pixel) is required with ~image");
        const cv::Mat bgr = cv::imread(image, cv::IMREAD_COLOR);
        if (bgr.empty()) throw std::runtime_error("cannot read image " + image);
        const CanopyExtractorParams params = readExtractorParams(pnh);
        map = buildCanopyMap(extractCanopies(bgr, resolution, params).mask, resolution);
        NODELET_INFO("canopy map: %d canopies, %d x %d cells at %.4f m from %s (%s mode)",
                     map.canopies, map.width(), map.height(), map.resolution, image.c_str(),
                     toString(params.mode));
      } else {
        throw std::invalid_argument("set ~map_yaml, or ~image and ~resolution");
      }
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
  }

  bool onGetMap(nav_msgs::GetMap::Request&, nav_msgs::GetMap::Response& res) {
    res.map = grid_;
    return true;
  }

  std::string frame_id_;
  nav_msgs::OccupancyGrid grid_;
  ros::Publisher map_pub_, meta_pub_;
  ros::ServiceServer service_;
};

}  // namespace canopy_mcl

PLUGINLIB_EXPORT_CLASS(canopy_mcl::CanopyMapNodelet, nodelet::Nodelet)
