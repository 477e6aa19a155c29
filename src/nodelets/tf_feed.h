// tf into a tf2 buffer, read from /tf and /tf_static by the nodelet itself (ROS layer only).
//
// tf2_ros's TransformListener clears its buffer, with a warning, whenever the clock jumps back,
// which is often after the new time's first transforms have arrived: a bag played with --loop
// would lose them (the scan or image waiting for them is dropped). Here the buffer is cleared when
// a frame's transforms (among those `tells_time` picks) go back by more than a second (TfTimeline),
// before the first new one is stored, and the static transforms are stored again (their latched
// messages are not sent twice).
//
// The feed spins its own callback queue on its own thread: a nodelet's callbacks run one at a
// time, so a scan or image waiting for tf on the nodelet's queue would wait for transforms queued
// behind itself.
#pragma once

#include <geometry_msgs/TransformStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/buffer.h>

#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace canopy_mcl {

// When a bag loops: a frame's transform more than a second older than that frame's last one.
// Each frame is compared with itself, so that an estimate published late (map -> odom after a
// slow update) is not taken for time going back. After a jump every frame starts afresh.
class TfTimeline {
 public:
  // True when `stamp` for `child_frame` says time went back (the caller clears its buffer).
  bool wentBack(const std::string& child_frame, const ros::Time& stamp) {
    const auto last = last_.find(child_frame);
    const bool back = last != last_.end() && stamp + ros::Duration(1.0) < last->second;
    if (back) last_.clear();
    last_[child_frame] = stamp;
    return back;
  }

 private:
  std::map<std::string, ros::Time> last_;
};

class TfFeed {
 public:
  using TellsTime = std::function<bool(const geometry_msgs::TransformStamped&)>;

  TfFeed(const ros::NodeHandle& nh, tf2_ros::Buffer& buffer, TellsTime tells_time)
      : buffer_(buffer), tells_time_(std::move(tells_time)), nh_(nh), spinner_(1, &queue_) {
    nh_.setCallbackQueue(&queue_);
    tf_sub_ = nh_.subscribe<tf2_msgs::TFMessage>(
        "/tf", 100, [this](const ros::MessageEvent<const tf2_msgs::TFMessage>& e) { onTf(e, false); });
    static_sub_ = nh_.subscribe<tf2_msgs::TFMessage>(
        "/tf_static", 100, [this](const ros::MessageEvent<const tf2_msgs::TFMessage>& e) { onTf(e, true); });
    spinner_.start();
  }

  ~TfFeed() {
    spinner_.stop();
    tf_sub_.shutdown();
    static_sub_.shutdown();
  }

 private:
  void onTf(const ros::MessageEvent<const tf2_msgs::TFMessage>& event, bool is_static) {
    const std::string authority = event.getPublisherName();
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& t : event.getMessage()->transforms) {
      const bool timed = !is_static && tells_time_(t);
      if (timed && timeline_.wentBack(t.child_frame_id, t.header.stamp)) {
        ROS_DEBUG("tf to %s went back in time (to %.3f): buffer cleared", t.child_frame_id.c_str(),
                  t.header.stamp.toSec());
        buffer_.clear();
        for (const auto& [s, by] : statics_) store(s, by, true);
      }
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
  TfTimeline timeline_;
  std::vector<std::pair<geometry_msgs::TransformStamped, std::string>> statics_;
  ros::CallbackQueue queue_;
  ros::NodeHandle nh_;
  ros::AsyncSpinner spinner_;
  ros::Subscriber tf_sub_, static_sub_;
};

}  // namespace canopy_mcl
