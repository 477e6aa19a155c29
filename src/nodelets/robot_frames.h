// The robot's frames as the LocalizationNodelet reads them (ROS layer only): its odometry at a
// scan's time, from tf odom -> base or from the last nav_msgs/Odometry (~use_odom_topic), and
// where each scan's sensor is mounted on it (tf base -> the scan's frame).
#pragma once

#include <mrpt/math/TPose2D.h>
#include <nav_msgs/Odometry.h>
#include <ros/time.h>
#include <tf2_ros/buffer.h>

#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include "ros_conversions.h"

namespace canopy_mcl {

class RobotFrames {
 public:
  RobotFrames(const tf2_ros::Buffer& tf, std::string odom_frame, std::string base_frame, bool use_odom_topic)
      : tf_(tf), odom_frame_(std::move(odom_frame)), base_frame_(std::move(base_frame)),
        use_odom_topic_(use_odom_topic) {}

  // ~use_odom_topic's subscriber (any thread).
  void onOdom(const nav_msgs::OdometryConstPtr& msg) {
    std::lock_guard<std::mutex> lock(odom_mutex_);
    last_odom_msg_ = msg;
  }

  // The odometry at stamp; nothing, with why, when it is not there. No wait: the nodelet's tf
  // filter lets a scan through once its odometry has come.
  std::optional<mrpt::math::TPose2D> odometryAt(const ros::Time& stamp, std::string& why) const {
    if (use_odom_topic_) {
      std::lock_guard<std::mutex> lock(odom_mutex_);
      if (!last_odom_msg_) {
        why = "no nav_msgs/Odometry received on odom yet";
        return std::nullopt;
      }
      return toPose2D(last_odom_msg_->pose.pose);
    }
    try {
      return toPose2D(tf_.lookupTransform(odom_frame_, base_frame_, stamp).transform);
    } catch (const tf2::TransformException& e) {
      why = "no odometry " + odom_frame_ + " -> " + base_frame_ + " at the scan's time (" + e.what() + ")";
      return std::nullopt;
    }
  }

  // The sensor of scans in `frame`, in the robot's frame: looked up once per frame, as amcl does
  // (a lidar's mounting does not move); first_time says this call looked it up. Nothing, with
  // why, while tf has no such transform.
  std::optional<mrpt::math::TPose2D> mountingOf(const std::string& frame, std::string& why, bool& first_time) {
    first_time = false;
    if (frame == base_frame_) return mrpt::math::TPose2D(0, 0, 0);
    const auto known = mountings_.find(frame);
    if (known != mountings_.end()) return known->second;
    try {
      const mrpt::math::TPose2D m = toPose2D(tf_.lookupTransform(base_frame_, frame, ros::Time(0)).transform);
      first_time = true;
      return mountings_[frame] = m;
    } catch (const tf2::TransformException& e) {
      why = "no transform " + base_frame_ + " -> " + frame + " (the scan's sensor mounting: " + e.what() + ")";
      return std::nullopt;
    }
  }

  const std::string& baseFrame() const { return base_frame_; }

 private:
  const tf2_ros::Buffer& tf_;
  const std::string odom_frame_, base_frame_;
  const bool use_odom_topic_;
  std::map<std::string, mrpt::math::TPose2D> mountings_;
  mutable std::mutex odom_mutex_;
  nav_msgs::OdometryConstPtr last_odom_msg_;
};

}  // namespace canopy_mcl
