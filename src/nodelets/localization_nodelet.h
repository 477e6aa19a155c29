// canopy_mcl/LocalizationNodelet: Monte Carlo localization on the canopy map, with ROS amcl's
// interface where the meaning is the same (topics, services, parameter names, tf).
//
// Subscribes  scan (sensor_msgs/LaserScan, in any frame tf connects to base_frame_id: its mounting
//             is looked up once per frame, as amcl does), initialpose (PoseWithCovarianceStamped), map
//             (nav_msgs/OccupancyGrid, latched); odometry from tf odom_frame_id -> base_frame_id
//             or, with ~use_odom_topic, nav_msgs/Odometry on odom
// Publishes   amcl_pose (PoseWithCovarianceStamped, on filter updates), particlecloud
//             (PoseArray), tf global_frame_id -> odom_frame_id, ~filter_stats (FilterStats)
//             /diagnostics (diagnostic_msgs/DiagnosticArray, once a second)
// dynamic_reconfigure  every localizer parameter (reconfigure_server.h)
// Services    global_localization, request_nomotion_update (std_srvs/Empty), set_map
//             (nav_msgs/SetMap, amcl's), ~restart
//             (canopy_mcl/Restart: a fresh filter with a given seed, for seeded experiments)
// Parameters  see config/localization.yaml (amcl's names and the paper's values).
#pragma once

#include <canopy_mcl/FilterStats.h>
#include <diagnostic_updater/diagnostic_updater.h>
#include <canopy_mcl/Restart.h>
#include <geometry_msgs/PoseArray.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <nav_msgs/GetMap.h>
#include <nav_msgs/SetMap.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/LaserScan.h>
#include <std_srvs/Empty.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2/LinearMath/Transform.h>
#include <tf2/utils.h>
#include <tf2_geometry_msgs/tf2_geometry_msgs.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/message_filter.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_msgs/TFMessage.h>

#include <atomic>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "canopy_mcl/localizer.h"
#include "ros_conversions.h"
#include "reconfigure_server.h"
#include "robot_frames.h"
#include "ros_params.h"
#include "scan_loss.h"
#include "tf_feed.h"

namespace canopy_mcl {

class LocalizationNodelet : public nodelet::Nodelet {
 private:
  void onInit() override;
  // /diagnostics (diagnostic_updater, once a second): OK while converged, WARN while searching
  // or without scans for 5 s, ERROR without a map; the scan rate, update time and the counts.
  // Timers read what onScan left in the snapshot (snapshot_mutex_), never the filter's mutex: a
  // timer waiting out a long update would hold one of the manager's threads, and tf behind it.
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& s);
  void readParams(ros::NodeHandle& pnh);
  void requestMap();
  // amcl's save_pose_rate: the last estimate as ~initial_pose_* and ~initial_cov_*, so that a
  // restart resumes there.
  void savePose();
  void onMap(const nav_msgs::OccupancyGridConstPtr& msg);
  // A new filter on this map; false (logged) when the map is refused, the filter it would have
  // replaced kept.
  bool loadMap(const nav_msgs::OccupancyGrid& map);
  // dynamic_reconfigure: the filter restarts with the new parameters on the same map, from its
  // last estimate when that was converged (as amcl keeps its pose), else with a global search.
  bool applyParams(const LocalizerParams& next, std::string& error);
  // amcl's set_map: a new map and a pose on it, whatever use_map_topic and first_map_only say.
  bool onSetMap(nav_msgs::SetMap::Request& req, nav_msgs::SetMap::Response& res);
  // The filter's start on a new map and after time went backwards: ~initial_pose_x/y/a when set,
  // else global localization (the localizer as built, or globalLocalization()). Returns whether
  // it started from the pose.
  bool startFilter(bool restart = false);
  void onScanArrival(const ros::MessageEvent<sensor_msgs::LaserScan const>& event);
  // Time went back: a bag looped or the clock was reset. Whatever holds old stamps is reset, and
  // the filter starts afresh as on a new map: the robot is back where the recording began, which
  // the particles of its end know nothing of (to them it is a kidnapping).
  void restartTime(const ros::Time& stamp);
  void onScan(const sensor_msgs::LaserScanConstPtr& msg);
  // Odometry that moved farther since the last scan than the robot can drive: a global search.
  void searchAgainIfOdometryJumped(const ros::Time& stamp, const mrpt::math::TPose2D& odom);
  // A line when the estimate becomes trusted (converged) or stops being trusted.
  void logConfidence(const PoseEstimate& e);
  void publishPose(const ros::Time& stamp, const PoseEstimate& e, const mrpt::math::TPose2D& odom);
  void sendMapToOdom(const ros::Time& stamp);
  void publishCloud(const ros::Time& stamp, bool throttled = false);
  void countLostScans(const std::string& publisher, uint32_t seq);
  void publishStats(const ros::Time& stamp, const PoseEstimate& e, const UpdateReport& r);
  void onInitialPose(const geometry_msgs::PoseWithCovarianceStampedConstPtr& msg);
  bool onGlobal(std_srvs::Empty::Request&, std_srvs::Empty::Response&);
  bool onRestart(canopy_mcl::Restart::Request& req, canopy_mcl::Restart::Response&);
  bool onNoMotion(std_srvs::Empty::Request&, std_srvs::Empty::Response&);

  LocalizerParams params_;
  std::unique_ptr<Localizer> localizer_;
  std::optional<std::tuple<mrpt::math::TPose2D, Eigen::Vector3d>> initial_pose_;
  std::string global_frame_, odom_frame_, base_frame_;
  ros::Duration transform_tolerance_;
  bool use_odom_topic_ = false, tf_broadcast_ = true, force_update_ = false;
  bool use_map_topic_ = false, first_map_only_ = false, converged_ = false;
  std::atomic<bool> have_map_{false};
  double save_pose_rate_ = 0.5, gui_publish_rate_ = -1;
  ros::WallTime last_cloud_;
  ros::WallTimer map_timer_, save_timer_, diagnostics_timer_;
  std::unique_ptr<diagnostic_updater::Updater> diagnostics_;
  std::unique_ptr<ReconfigureServer> reconfigure_;
  nav_msgs::OccupancyGridConstPtr last_map_;
  ros::WallTime diagnostics_since_ = ros::WallTime::now(), last_scan_wall_ = ros::WallTime::now();
  // What the timers read (diagnostics, save_pose_rate), under snapshot_mutex_.
  std::mutex snapshot_mutex_;
  uint32_t scans_since_ = 0, updates_since_ = 0;  // since the last diagnostics
  double update_seconds_since_ = 0;
  PoseEstimate snapshot_estimate_;
  bool snapshot_published_ = false;
  bool have_map_to_odom_ = false;
  PoseEstimate last_estimate_;  // the last published one: FilterStats between publications
  int scan_queue_size_ = 100;
  int expected_beams_ = 0;
  double odom_max_speed_ = 10.0;
  std::optional<std::pair<ros::Time, mrpt::math::TPose2D>> last_odom_seen_;  // the last scan's odometry
  std::string last_refusal_;  // the core's last reason to ignore a scan, and when it was said
  ros::WallTime last_refusal_time_;
  ros::Time last_stamp_, last_arrival_;  // of the last scan updated on, and of the last arrived
  ScanLossCounter scan_loss_;
  std::atomic<uint32_t> lost_scans_{0};
  std::atomic<uint32_t> dropped_scans_{0};  // also counted by the tf filter's failure callback
  tf2::Transform map_to_odom_;
  std::mutex mutex_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<TfFeed> tf_feed_;
  std::unique_ptr<RobotFrames> frames_;  // reads tf_buffer_
  // Declared after the buffer: the filter goes first.
  std::unique_ptr<tf2_ros::MessageFilter<sensor_msgs::LaserScan>> scan_filter_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  ros::Publisher pose_pub_, cloud_pub_, stats_pub_;
  ros::Subscriber map_sub_, scan_sub_, pose_sub_, odom_sub_;
  ros::ServiceServer global_srv_, nomotion_srv_, restart_srv_, set_map_srv_;
};

}  // namespace canopy_mcl
