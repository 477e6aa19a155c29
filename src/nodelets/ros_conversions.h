// Every conversion between the core's types and ROS messages, in one place (ROS layer only;
// each has a unit test in test/gtest/test_ros_conversions.cpp).
#pragma once

#include <cstdio>
#include <string>

#include <Eigen/Core>
#include <boost/array.hpp>
#include <cv_bridge/cv_bridge.h>
#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Transform.h>
#include <geometry_msgs/TransformStamped.h>
#include <mrpt/math/TPose2D.h>
#include <nav_msgs/OccupancyGrid.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <sensor_msgs/image_encodings.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2/LinearMath/Transform.h>
#include <tf2/utils.h>

#include <cmath>
#include <string>

#include "canopy_mcl/FilterStats.h"
#include "canopy_mcl/camera_ground.h"
#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/localizer.h"
#include "canopy_mcl/virtual_scanner.h"

namespace canopy_mcl {

// CameraInfo (plumb_bob, or no distortion) -> PinholeCamera. Returns false and sets `error` for
// another distortion model, a bad K or D, or a size of 0; binning and ROI are not supported
// (refused when set).
inline bool toPinholeCamera(const sensor_msgs::CameraInfo& msg, PinholeCamera& out, std::string& error) {
  if (!msg.distortion_model.empty() && msg.distortion_model != "plumb_bob") {
    error = "camera_info's distortion model '" + msg.distortion_model + "' is not supported (plumb_bob only)";
    return false;
  }
  if (msg.binning_x > 1 || msg.binning_y > 1 || msg.roi.width > 0 || msg.roi.height > 0) {
    error = "camera_info with binning or a region of interest is not supported";
    return false;
  }
  PinholeCamera c;
  c.width = static_cast<int>(msg.width);
  c.height = static_cast<int>(msg.height);
  for (int i = 0; i < 9; ++i) c.K.val[i] = msg.K[i];
  c.D.assign(msg.D.begin(), msg.D.end());
  if (c.D.size() > 5) c.D.resize(5);
  try {
    c.check();
  } catch (const std::invalid_argument& e) {
    error = std::string("camera_info: ") + e.what();
    return false;
  }
  out = c;
  return true;
}

// A camera's pose from tf (its optical frame in a gravity-aligned ENU frame on the ground).
inline CameraPose toCameraPose(const geometry_msgs::Transform& t) {
  const tf2::Matrix3x3 r(tf2::Quaternion(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w));
  CameraPose p;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) p.rotation(i, j) = r[i][j];
  p.position = cv::Vec3d(t.translation.x, t.translation.y, t.translation.z);
  return p;
}

// bgr8, rgb8, bgra8 or rgba8 -> BGR. Returns false and sets `error` for anything else.
inline bool imageToBgr(const sensor_msgs::Image& msg, cv::Mat& out, std::string& error) {
  namespace enc = sensor_msgs::image_encodings;
  if (msg.encoding != enc::BGR8 && msg.encoding != enc::RGB8 && msg.encoding != enc::BGRA8 &&
      msg.encoding != enc::RGBA8) {
    error = "unsupported image encoding '" + msg.encoding +
            "' (expected bgr8, rgb8, bgra8 or rgba8)";
    return false;
  }
  // cv_bridge multiplies height and step in 32 bits: a message whose sizes disagree is refused
  // here, in 64 bits, before it can read past the data
  const uint64_t channels = enc::numChannels(msg.encoding), row = uint64_t(msg.width) * channels;
  if (msg.width == 0 || msg.height == 0 || msg.step < row || uint64_t(msg.height) * msg.step != msg.data.size()) {
    error = "image sizes disagree: " + std::to_string(msg.width) + " x " + std::to_string(msg.height) + " px, step " +
            std::to_string(msg.step) + " (at least " + std::to_string(row) + "), " + std::to_string(msg.data.size()) +
            " bytes of data (height x step: " + std::to_string(uint64_t(msg.height) * msg.step) + ")";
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

// A float as the shortest decimal of 7 significant digits.
inline std::string fmt7(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.7g", static_cast<double>(v));
  return buf;
}

// map_server's trinary reading of an OccupancyGrid: >= 65 occupied (the canopy outlines),
// <= 19 free, unknown and in between: canopy interior. The origin's yaw is kept (the caller
// warns: map_server ignores it).
inline CanopyMap toCanopyMap(const nav_msgs::OccupancyGrid& grid) {
  CanopyMap map;
  // The message's resolution is a float (0.026 arrives as 0.0260000005): back to the decimal it
  // was written as (float's 7 significant digits), so that a map received over ROS is the file's
  // to the last bit, and a seeded run draws the same particles live as offline.
  map.resolution = std::stod(fmt7(grid.info.resolution));
  map.origin_x = grid.info.origin.position.x;
  map.origin_y = grid.info.origin.position.y;
  map.origin_yaw = tf2::getYaw(grid.info.origin.orientation);
  const int w = grid.info.width, h = grid.info.height;
  map.image = cv::Mat(h, w, CV_8UC1);
  for (int row = 0; row < h; ++row) {
    uint8_t* out = map.image.ptr<uint8_t>(h - 1 - row);  // the grid's row 0 is the bottom
    for (int col = 0; col < w; ++col) {
      const int8_t v = grid.data[row * w + col];
      out[col] = v < 0 ? kMapInterior : v >= 65 ? kMapOutline : v <= 19 ? kMapFree : kMapInterior;
    }
  }
  return map;
}

// The fields the filter uses; the beam count is checked by the caller.
inline Scan toScan(const sensor_msgs::LaserScan& msg) {
  return Scan{msg.ranges, msg.angle_min, msg.angle_increment, msg.range_max, msg.range_min};
}

inline mrpt::math::TPose2D toPose2D(const geometry_msgs::Pose& p) {
  return {p.position.x, p.position.y, tf2::getYaw(p.orientation)};
}

inline mrpt::math::TPose2D toPose2D(const geometry_msgs::Transform& t) {
  return {t.translation.x, t.translation.y, tf2::getYaw(t.rotation)};
}

inline geometry_msgs::Pose toPoseMsg(const mrpt::math::TPose2D& p) {
  geometry_msgs::Pose out;
  out.position.x = p.x;
  out.position.y = p.y;
  out.orientation.z = std::sin(p.phi / 2);
  out.orientation.w = std::cos(p.phi / 2);
  return out;
}

inline tf2::Transform toTransform(const mrpt::math::TPose2D& p) {
  tf2::Quaternion q;
  q.setRPY(0, 0, p.phi);
  return tf2::Transform(q, tf2::Vector3(p.x, p.y, 0));
}

// The map's place on the Earth as tf: `utm_frame` -> the map's frame (REP 105), the map frame's
// origin at (easting, northing) and turned by yaw.
inline geometry_msgs::TransformStamped toTransform(const Georeference& g, const std::string& utm_frame,
                                                   const std::string& map_frame, const ros::Time& stamp) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = utm_frame;
  t.child_frame_id = map_frame;
  t.transform.translation.x = g.easting;
  t.transform.translation.y = g.northing;
  t.transform.rotation.z = std::sin(g.yaw / 2);
  t.transform.rotation.w = std::cos(g.yaw / 2);
  return t;
}

// The (x, y, yaw) block of a 6 x 6 row-major pose covariance (x y z roll pitch yaw).
constexpr int kCovarianceIndex[3] = {0, 1, 5};

inline boost::array<double, 36> toCovariance6(const Eigen::Matrix3d& c) {
  boost::array<double, 36> out{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out[kCovarianceIndex[i] * 6 + kCovarianceIndex[j]] = c(i, j);
  return out;
}

inline Eigen::Matrix3d toCovariance3(const boost::array<double, 36>& c) {
  Eigen::Matrix3d out;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out(i, j) = c[kCovarianceIndex[i] * 6 + kCovarianceIndex[j]];
  return out;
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

// The scans a node counted beside the filter: those that never arrived, and those without odometry.
struct ScanLosses {
  uint32_t lost = 0;
  uint32_t dropped = 0;
};

// An update's report and the held estimate as canopy_mcl/FilterStats.
inline canopy_mcl::FilterStats toFilterStats(const UpdateReport& r, const PoseEstimate& e, int skipped_scans,
                                             const ScanLosses& losses, const std_msgs::Header& header) {
  canopy_mcl::FilterStats s;
  s.header = header;
  s.particles = e.particles;
  s.effective_sample_size = e.effective_sample_size;
  s.cluster_weight = e.cluster_weight;
  s.clusters = e.clusters;
  s.converged = e.converged;
  s.valid_beams = r.valid_beams;
  s.skipped_beams = r.skipped_beams;
  s.scan_skipped = r.scan_skipped;
  s.resampled = r.resampled;
  s.seeded = r.seeded;
  s.random_particles = r.random_particles;
  s.update_time = r.seconds;
  s.skipped_scans = skipped_scans;
  s.lost_scans = losses.lost;
  s.dropped_scans = losses.dropped;
  return s;
}

}  // namespace canopy_mcl
