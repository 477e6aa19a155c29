// Conversions between the core's types and ROS messages (ROS layer only).
#pragma once

#include <cv_bridge/cv_bridge.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <sensor_msgs/image_encodings.h>

#include <string>

#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/virtual_scanner.h"

namespace canopy_mcl {

// bgr8, rgb8, bgra8 or rgba8 -> BGR. Returns false and sets `error` for anything else.
inline bool imageToBgr(const sensor_msgs::Image& msg, cv::Mat& out, std::string& error) {
  namespace enc = sensor_msgs::image_encodings;
  if (msg.encoding != enc::BGR8 && msg.encoding != enc::RGB8 && msg.encoding != enc::BGRA8 &&
      msg.encoding != enc::RGBA8) {
    error = "unsupported image encoding '" + msg.encoding +
            "' (expected bgr8, rgb8, bgra8 or rgba8)";
    return false;
  }
  try {
    out = cv_bridge::toCvCopy(msg, enc::BGR8)->image;
  } catch (const cv_bridge::Exception& e) {
    error = std::string("image conversion failed: ") + e.what();
    return false;
  }
  if (out.empty()) {
    error = "empty image";
    return false;
  }
  return true;
}

inline nav_msgs::OccupancyGrid toOccupancyGrid(const CanopyMap& map, const std::string& frame_id,
                                               const ros::Time& stamp) {
  nav_msgs::OccupancyGrid grid;
  grid.header.frame_id = frame_id;
  grid.header.stamp = stamp;
  grid.info.map_load_time = stamp;
  grid.info.resolution = static_cast<float>(map.resolution);
  grid.info.width = map.width();
  grid.info.height = map.height();
  grid.info.origin.position.x = map.origin_x;
  grid.info.origin.position.y = map.origin_y;
  grid.info.origin.orientation.z = std::sin(map.origin_yaw / 2);
  grid.info.origin.orientation.w = std::cos(map.origin_yaw / 2);
  grid.data = toOccupancyData(map);
  return grid;
}

inline sensor_msgs::LaserScan toLaserScan(const VirtualScan& s, const std_msgs::Header& header) {
  sensor_msgs::LaserScan msg;
  msg.header = header;
  msg.angle_min = s.angle_min;
  msg.angle_max = s.angle_max;
  msg.angle_increment = s.angle_increment;
  msg.range_min = s.range_min;
  msg.range_max = s.range_max;
  msg.ranges = s.ranges;
  return msg;
}

}  // namespace canopy_mcl
