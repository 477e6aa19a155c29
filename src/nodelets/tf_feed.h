// tf into a tf2 buffer, read from /tf and /tf_static by the nodelet itself (ROS layer only).
//
// tf2_ros's TransformListener clears its buffer, with a warning, whenever the clock jumps back,
// which is often after the new time's first transforms have arrived: a bag played with --loop
// would lose them (the scan or image waiting for them is dropped). Here the buffer is cleared when
// the stamps of the transforms `tells_time` picks go back by more than a second, before the first
// new one is stored, and the static transforms are stored again (their latched messages are not
// sent twice).
#pragma once

#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/buffer.h>

#include <functional>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace canopy_mcl {

class TfFeed {
 public:
  using TellsTime = std::function<bool(const geometry_msgs::TransformStamped&)>;

  TfFeed(ros::NodeHandle& nh, tf2_ros::Buffer& buffer, TellsTime tells_time)
      : buffer_(buffer), tells_time_(std::move(tells_time)) {
    tf_sub_ = nh.subscribe<tf2_msgs::TFMessage>(
        "/tf", 100, [this](const ros::MessageEvent<const tf2_msgs::TFMessage>& e) { onTf(e, false); });
    static_sub_ = nh.subscribe<tf2_msgs::TFMessage>(
        "/tf_static", 100, [this](const ros::MessageEvent<const tf2_msgs::TFMessage>& e) { onTf(e, true); });
  }

 private:
  void onTf(const ros::MessageEvent<const tf2_msgs::TFMessage>& event, bool is_static) {
    const std::string authority = event.getPublisherName();
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& t : event.getMessage()->transforms) {
      const bool timed = !is_static && tells_time_(t);
      if (timed && !last_stamp_.isZero() && t.header.stamp + ros::Duration(1.0) < last_stamp_) {
        buffer_.clear();
        for (const auto& [s, by] : statics_) store(s, by, true);
        ROS_DEBUG("tf went back in time (%.3f -> %.3f): buffer cleared", last_stamp_.toSec(), t.header.stamp.toSec());
      }
      if (timed) last_stamp_ = t.header.stamp;
      if (is_static) statics_.emplace_back(t, authority);
      store(t, authority, is_static);
    }
  }

  void store(const geometry_msgs::TransformStamped& t, const std::string& authority, bool is_static) {
    try {
      buffer_.setTransform(t, authority, is_static);
    } catch (const tf2::TransformException& e) {
      ROS_WARN_THROTTLE(5.0, "tf from %s ignored: %s", authority.c_str(), e.what());
    }
  }

  tf2_ros::Buffer& buffer_;
  TellsTime tells_time_;
  std::mutex mutex_;
  ros::Time last_stamp_;
  std::vector<std::pair<geometry_msgs::TransformStamped, std::string>> statics_;
  ros::Subscriber tf_sub_, static_sub_;
};

}  // namespace canopy_mcl
