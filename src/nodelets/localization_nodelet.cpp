// canopy_mcl/LocalizationNodelet (localization_nodelet.h): its callbacks, services and timers.
#include "localization_nodelet.h"

#include <pluginlib/class_list_macros.hpp>

namespace canopy_mcl {

void LocalizationNodelet::onInit() {
  ros::NodeHandle& nh = getNodeHandle();
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  readParams(pnh);
  tf_buffer_ = std::make_unique<tf2_ros::Buffer>(ros::Duration(30.0));
  frames_ = std::make_unique<RobotFrames>(*tf_buffer_, odom_frame_, base_frame_, use_odom_topic_);
  // map -> odom is ours, stamped ahead: it says nothing of the odometry's time (tf_feed.h)
  tf_feed_ = std::make_unique<TfFeed>(nh, *tf_buffer_, [this](const geometry_msgs::TransformStamped& t) {
    return t.child_frame_id != odom_frame_;
  });
  pose_pub_ = nh.advertise<geometry_msgs::PoseWithCovarianceStamped>("amcl_pose", 10, true);
  cloud_pub_ = nh.advertise<geometry_msgs::PoseArray>("particlecloud", 2, true);
  stats_pub_ = pnh.advertise<canopy_mcl::FilterStats>("filter_stats", 10);
  if (use_map_topic_) {
    map_sub_ = nh.subscribe("map", 1, &LocalizationNodelet::onMap, this);
  } else {  // as amcl: the map once from the static_map service (asked until it answers)
    map_timer_ = nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) { requestMap(); });
    requestMap();
  }
  if (save_pose_rate_ > 0)
    save_timer_ = nh.createWallTimer(ros::WallDuration(1.0 / save_pose_rate_),
                                     [this](const ros::WallTimerEvent&) { savePose(); });
  // amcl queues 100 scans; a stream played faster than real time may need more (~scan_queue_size).
  // Every scan arrives in onScanArrival first (time jumps and lost scans are seen in arrival
  // order, before anything holds the scan), then waits in the tf filter for its odometry.
  scan_sub_ = nh.subscribe("scan", scan_queue_size_, &LocalizationNodelet::onScanArrival, this);
  if (!use_odom_topic_) {
    // As amcl: a scan waits until the odometry at its time has arrived (tf and scans travel on
    // separate connections; a stream played fast often brings the scan first).
    scan_filter_ = std::make_unique<tf2_ros::MessageFilter<sensor_msgs::LaserScan>>(
        *tf_buffer_, odom_frame_, scan_queue_size_, nh);
    scan_filter_->registerCallback(&LocalizationNodelet::onScan, this);
    scan_filter_->registerFailureCallback(
        [this](const sensor_msgs::LaserScanConstPtr& msg, tf2_ros::filter_failure_reasons::FilterFailureReason reason) {
          ++dropped_scans_;
          if (reason == tf2_ros::filter_failure_reasons::EmptyFrameID)
            NODELET_WARN_THROTTLE(5.0, "scan at %.3f dropped: its header.frame_id is empty",
                                  msg->header.stamp.toSec());
          else
            NODELET_WARN_THROTTLE(5.0, "scan at %.3f dropped: no odometry %s -> %s for its time "
                                "(the transform never came, or came too late; clock %.3f)",
                                msg->header.stamp.toSec(), odom_frame_.c_str(), msg->header.frame_id.c_str(),
                                ros::Time::now().toSec());
        });
  }
  pose_sub_ = nh.subscribe("initialpose", 2, &LocalizationNodelet::onInitialPose, this);
  if (use_odom_topic_) odom_sub_ = nh.subscribe("odom", 50, &RobotFrames::onOdom, frames_.get());
  global_srv_ = nh.advertiseService("global_localization", &LocalizationNodelet::onGlobal, this);
  nomotion_srv_ = nh.advertiseService("request_nomotion_update", &LocalizationNodelet::onNoMotion, this);
  set_map_srv_ = nh.advertiseService("set_map", &LocalizationNodelet::onSetMap, this);
  restart_srv_ = pnh.advertiseService("restart", &LocalizationNodelet::onRestart, this);
  reconfigure_ = std::make_unique<ReconfigureServer>(pnh, params_, [this](const LocalizerParams& next,
                                                                          std::string& error) {
    return applyParams(next, error);
  });
  diagnostics_ = std::make_unique<diagnostic_updater::Updater>(nh, pnh, getName());
  diagnostics_->setHardwareID("none");
  diagnostics_->add("localization", this, &LocalizationNodelet::diagnose);
  diagnostics_timer_ = nh.createWallTimer(ros::WallDuration(1.0), [this](const ros::WallTimerEvent&) {
    diagnostics_->update();
  });
}

// /diagnostics (diagnostic_updater, once a second): OK while converged, WARN while searching
// or without scans for 5 s, ERROR without a map; the scan rate, update time and the counts.
// Timers read what onScan left in the snapshot (snapshot_mutex_), never the filter's mutex: a
// timer waiting out a long update would hold one of the manager's threads, and tf behind it.
void LocalizationNodelet::diagnose(diagnostic_updater::DiagnosticStatusWrapper& s) {
  std::lock_guard<std::mutex> lock(snapshot_mutex_);
  const ros::WallTime now = ros::WallTime::now();
  const double window = (now - diagnostics_since_).toSec();
  const double rate = window > 0 ? scans_since_ / window : 0.0;
  const double update_ms = updates_since_ ? 1e3 * update_seconds_since_ / updates_since_ : 0.0;
  const PoseEstimate& e = snapshot_estimate_;
  if (!have_map_)
    s.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "no map");
  else if (scans_since_ == 0 && (now - last_scan_wall_).toSec() > 5.0)
    s.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no scans for 5 s");
  else if (!e.converged)
    s.summary(diagnostic_msgs::DiagnosticStatus::WARN, "searching: not converged");
  else
    s.summary(diagnostic_msgs::DiagnosticStatus::OK, "converged");
  s.add("converged", e.converged);
  s.add("cluster weight", e.cluster_weight);
  s.add("particles", e.particles);
  s.add("scan rate (Hz)", rate);
  s.add("mean update time (ms)", update_ms);
  s.add("dropped scans", static_cast<uint32_t>(dropped_scans_));
  s.add("lost scans", static_cast<uint32_t>(lost_scans_));
  scans_since_ = updates_since_ = 0;
  update_seconds_since_ = 0;
  diagnostics_since_ = now;
}

void LocalizationNodelet::readParams(ros::NodeHandle& pnh) {
  warnUnknownParams(pnh, "canopy_mcl/LocalizationNodelet");
  params_ = readLocalizerParams(pnh);  // odom_model_type included: amcl's four models
  global_frame_ = readNodeParam<std::string>(pnh, "global_frame_id");
  odom_frame_ = readNodeParam<std::string>(pnh, "odom_frame_id");
  base_frame_ = readNodeParam<std::string>(pnh, "base_frame_id");
  transform_tolerance_ = ros::Duration(readNodeParam<double>(pnh, "transform_tolerance"));
  use_odom_topic_ = readNodeParam<bool>(pnh, "use_odom_topic");
  tf_broadcast_ = readNodeParam<bool>(pnh, "tf_broadcast");
  use_map_topic_ = readNodeParam<bool>(pnh, "use_map_topic");
  first_map_only_ = readNodeParam<bool>(pnh, "first_map_only");
  save_pose_rate_ = readNodeParam<double>(pnh, "save_pose_rate");
  gui_publish_rate_ = readNodeParam<double>(pnh, "gui_publish_rate");
  expected_beams_ = readNodeParam<int>(pnh, "expected_beams");  // 0: any count
  odom_max_speed_ = readNodeParam<double>(pnh, "odom_max_speed");
  scan_queue_size_ = readNodeParam<int>(pnh, "scan_queue_size");
  if (scan_queue_size_ < 1) {
    NODELET_ERROR("~scan_queue_size must be >= 1, got %d; using 100", scan_queue_size_);
    scan_queue_size_ = 100;
  }
  if (pnh.hasParam("initial_pose_x")) {
    double x = readNodeParam<double>(pnh, "initial_pose_x"), y = readNodeParam<double>(pnh, "initial_pose_y");
    double a = readNodeParam<double>(pnh, "initial_pose_a");
    if (std::isnan(y)) y = 0;
    if (std::isnan(a)) a = 0;
    const Eigen::Vector3d var(readNodeParam<double>(pnh, "initial_cov_xx"), readNodeParam<double>(pnh, "initial_cov_yy"),
                              readNodeParam<double>(pnh, "initial_cov_aa"));
    initial_pose_ = std::make_tuple(mrpt::math::TPose2D(x, y, a), var);
    NODELET_INFO("start pose from ~initial_pose_x/y/a (%.2f, %.2f, %.2f)%s", x, y, a,
                 save_pose_rate_ > 0 ? ": the last run's saved pose if it set them (save_pose_rate), checked by the first scans; "
                                       "delete them or call global_localization for a global start" : "");
  }
}

void LocalizationNodelet::requestMap() {
  if (have_map_) return;
  nav_msgs::GetMap srv;
  if (!ros::service::exists("static_map", false) || !ros::service::call("static_map", srv)) {
    NODELET_INFO_ONCE("waiting for the map from the static_map service (use_map_topic: false, as amcl)");
    return;
  }
  map_timer_.stop();
  onMap(boost::make_shared<nav_msgs::OccupancyGrid>(srv.response.map));
}

// amcl's save_pose_rate: the last estimate as ~initial_pose_* and ~initial_cov_*, so that a
// restart resumes there.
void LocalizationNodelet::savePose() {
  PoseEstimate e;
  {
    std::lock_guard<std::mutex> lock(snapshot_mutex_);
    if (!snapshot_published_) return;
    e = snapshot_estimate_;
  }
  ros::NodeHandle& pnh = getPrivateNodeHandle();
  pnh.setParam("initial_pose_x", e.mean.x);
  pnh.setParam("initial_pose_y", e.mean.y);
  pnh.setParam("initial_pose_a", e.mean.phi);
  pnh.setParam("initial_cov_xx", e.covariance(0, 0));
  pnh.setParam("initial_cov_yy", e.covariance(1, 1));
  pnh.setParam("initial_cov_aa", e.covariance(2, 2));
}

void LocalizationNodelet::onMap(const nav_msgs::OccupancyGridConstPtr& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (first_map_only_ && have_map_) {
    NODELET_INFO_ONCE("a new map ignored: first_map_only");
    return;
  }
  if (!loadMap(*msg)) return;
  const bool from_pose = startFilter();
  NODELET_INFO("localizing on a %u x %u map at %.4f m (%d particles, %s)", msg->info.width,
               msg->info.height, msg->info.resolution, localizer_->estimate().particles,
               from_pose ? "initial pose" : "global localization");
  publishCloud(ros::Time::now());
}

// A new filter on this map; false (logged) when the map is refused, the filter it would have
// replaced kept.
bool LocalizationNodelet::loadMap(const nav_msgs::OccupancyGrid& map) {
  if (map.info.width == 0 || map.info.height == 0 ||
      map.data.size() != static_cast<size_t>(map.info.width) * map.info.height || !(map.info.resolution > 0)) {
    NODELET_ERROR("map rejected: empty, or data size does not match width x height");
    return false;
  }
  if (std::abs(tf2::getYaw(map.info.origin.orientation)) > 1e-6)
    NODELET_WARN("map origin has a yaw: ignored, as map_server ignores it");
  try {
    // Built aside first: a rejected map must not cost the filter it replaces.
    auto next = std::make_unique<Localizer>(toCanopyMap(map), params_);
    localizer_ = std::move(next);
  } catch (const std::exception& e) {
    NODELET_ERROR("cannot localize on this map: %s; %s", e.what(),
                  localizer_ ? "keeping the previous map and filter" : "waiting for another map");
    return false;
  }
  have_map_ = true;
  last_map_ = boost::make_shared<nav_msgs::OccupancyGrid>(map);  // for a reconfigure
  last_stamp_ = ros::Time(0);
  last_odom_seen_.reset();
  return true;
}

// dynamic_reconfigure: the filter restarts with the new parameters on the same map, from its
// last estimate when that was converged (as amcl keeps its pose), else with a global search.
bool LocalizationNodelet::applyParams(const LocalizerParams& next, std::string& error) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!last_map_) {
    params_ = next;
    NODELET_INFO("reconfigured (no map yet)");
    return true;
  }
  try {
    auto fresh = std::make_unique<Localizer>(toCanopyMap(*last_map_), next);
    const bool keep = last_estimate_.converged;
    if (keep) fresh->setPose(last_estimate_.mean, last_estimate_.covariance);
    localizer_ = std::move(fresh);
    params_ = next;
    force_update_ = false;
    NODELET_INFO("reconfigured: the filter restarted %s",
                 keep ? "from its last estimate" : "with global localization (it had not converged)");
    return true;
  } catch (const std::exception& e) {
    error = e.what();
    return false;
  }
}

// amcl's set_map: a new map and a pose on it, whatever use_map_topic and first_map_only say.
bool LocalizationNodelet::onSetMap(nav_msgs::SetMap::Request& req, nav_msgs::SetMap::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  res.success = false;
  if (!req.initial_pose.header.frame_id.empty() && req.initial_pose.header.frame_id != global_frame_) {
    NODELET_WARN("set_map: initial pose in frame '%s', expected '%s'; refused",
                 req.initial_pose.header.frame_id.c_str(), global_frame_.c_str());
    return true;
  }
  if (!loadMap(req.map)) return true;
  const mrpt::math::TPose2D pose = toPose2D(req.initial_pose.pose.pose);
  try {
    if (localizer_->setPose(pose, toCovariance3(req.initial_pose.pose.covariance))) {
      NODELET_WARN("set_map: the initial pose's covariance spreads wider than the map; global localization instead");
      localizer_->globalLocalization();
    }
    res.success = true;
    NODELET_INFO("set_map: a %u x %u map at %.4f m, pose (%.2f, %.2f, %.2f)", req.map.info.width,
                 req.map.info.height, req.map.info.resolution, pose.x, pose.y, pose.phi);
  } catch (const std::invalid_argument& e) {
    NODELET_WARN("set_map: the map is taken, its initial pose is not (%s): global localization", e.what());
  }
  publishCloud(ros::Time::now());
  return true;
}

// The filter's start on a new map and after time went backwards: ~initial_pose_x/y/a when set,
// else global localization (the localizer as built, or globalLocalization()). Returns whether
// it started from the pose.
bool LocalizationNodelet::startFilter(bool restart) {
  if (initial_pose_) {
    const auto& [pose, var] = *initial_pose_;
    try {
      localizer_->setPose(pose, var.asDiagonal(), StartPose::kRemembered);  // its first scans check it
      return true;
    } catch (const std::invalid_argument& e) {
      NODELET_ERROR("~initial_pose_x/y/a: %s; starting with global localization", e.what());
    }
  }
  if (restart) localizer_->globalLocalization();
  return false;
}

void LocalizationNodelet::onScanArrival(const ros::MessageEvent<sensor_msgs::LaserScan const>& event) {
  const sensor_msgs::LaserScanConstPtr msg = event.getMessage();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const ros::Time now = ros::Time::now();
    // Its odometry cannot come yet: it would wait, unseen, in the tf filter. Not a time jump.
    const bool ahead = !now.isZero() && msg->header.stamp > now + ros::Duration(1.0);
    // Back by more than a second: a bag looped or the clock was reset. Less: a scan out of
    // order (two publishers), not a new run: onScan drops it (the filter cannot move back).
    if (!ahead && !last_arrival_.isZero() && msg->header.stamp + ros::Duration(1.0) < last_arrival_)
      restartTime(msg->header.stamp);
    countLostScans(event.getPublisherName(), msg->header.seq);
    if (ahead) {
      ++dropped_scans_;
      NODELET_WARN_THROTTLE(5.0, "scan at %.3f dropped: stamped %.1f s ahead of the clock (%.3f, %s); "
                            "the publisher's clock differs from this node's (use_sim_time?)",
                            msg->header.stamp.toSec(), (msg->header.stamp - now).toSec(), now.toSec(),
                            ros::Time::isSimTime() ? "sim time" : "wall time");
      return;
    }
    last_arrival_ = msg->header.stamp;
  }
  if (scan_filter_)
    scan_filter_->add(msg);
  else
    onScan(msg);
}

// Time went back: a bag looped or the clock was reset. Whatever holds old stamps is reset, and
// the filter starts afresh as on a new map: the robot is back where the recording began, which
// the particles of its end know nothing of (to them it is a kidnapping).
void LocalizationNodelet::restartTime(const ros::Time& stamp) {
  bool from_pose = false;
  if (scan_filter_) scan_filter_->clear();  // scans waiting for the old time's odometry
  if (localizer_) {
    localizer_->resetOdometry();
    from_pose = startFilter(true);
    force_update_ = false;  // the next scan is the new filter's odometry reference
  }
  last_stamp_ = ros::Time(0);
  last_odom_seen_.reset();
  scan_loss_.restart();  // a replay numbers its messages afresh: not lost scans
  NODELET_WARN("time went backwards (%.3f -> %.3f): filter restarted (%s)", last_arrival_.toSec(),
               stamp.toSec(), from_pose ? "~initial_pose_x/y/a" : "global localization");
}

void LocalizationNodelet::onScan(const sensor_msgs::LaserScanConstPtr& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!localizer_) {
    NODELET_WARN_THROTTLE(5.0, "no usable map yet; scan ignored");
    return;
  }
  {
    std::lock_guard<std::mutex> snapshot(snapshot_mutex_);
    ++scans_since_;
    last_scan_wall_ = ros::WallTime::now();
  }
  if (msg->header.stamp < last_stamp_) {  // out of order: older than the scan updated on
    ++dropped_scans_;
    return;
  }
  last_stamp_ = msg->header.stamp;
  // Each scan is checked on its own (the core takes any beam count): one odd scan must not
  // lock out the stream that follows.
  if (expected_beams_ > 0 && static_cast<int>(msg->ranges.size()) != expected_beams_) {
    NODELET_ERROR_THROTTLE(5.0, "scan with %zu beams, expected %d; scan ignored",
                           msg->ranges.size(), expected_beams_);
    return;
  }
  std::string why;
  bool first_time = false;
  const auto odom = frames_->odometryAt(msg->header.stamp, why);
  const auto mounting = odom ? frames_->mountingOf(msg->header.frame_id, why, first_time) : std::nullopt;
  if (!mounting) {
    NODELET_WARN_THROTTLE(5.0, "%s; scan ignored", why.c_str());
    ++dropped_scans_;
    return;
  }
  if (first_time)
    NODELET_INFO("scans in %s: mounted at (%.3f, %.3f) m, %.3f rad in %s", msg->header.frame_id.c_str(),
                 mounting->x, mounting->y, mounting->phi, base_frame_.c_str());
  Scan scan = toScan(*msg);
  scan.mounting = *mounting;
  searchAgainIfOdometryJumped(msg->header.stamp, *odom);
  UpdateReport r;
  try {
    r = localizer_->update(*odom, scan, force_update_);
  } catch (const std::invalid_argument& e) {
    // once per problem: a stream of the same bad scan is said every 5 s, another problem at once
    const ros::WallTime now = ros::WallTime::now();
    if (e.what() != last_refusal_ || now > last_refusal_time_ + ros::WallDuration(5.0)) {
      NODELET_ERROR("%s", e.what());
      last_refusal_ = e.what();
      last_refusal_time_ = now;
    }
    return;
  }
  force_update_ = false;
  if (r.start_pose_refused)
    NODELET_WARN("~initial_pose_x/y/a: the first scans fit a place elsewhere better than this pose (a saved pose "
                 "of a robot moved since, or parameters of an earlier launch?); global localization");
  if (r.publish) {  // amcl's rule: after resampling (and the first update after a start)
    try {
      last_estimate_ = localizer_->estimate();  // clustering: once per publication
    } catch (const std::exception& e) {  // the filter holds what it had; the next update tries again
      NODELET_ERROR_THROTTLE(5.0, "no estimate from this update (%s); the last one is kept", e.what());
      return;
    }
    logConfidence(last_estimate_);
    publishPose(msg->header.stamp, last_estimate_, *odom);
    publishCloud(msg->header.stamp, true);
  } else if (tf_broadcast_ && have_map_to_odom_) {
    sendMapToOdom(msg->header.stamp);
  }
  {
    std::lock_guard<std::mutex> snapshot(snapshot_mutex_);
    if (r.updated) ++updates_since_, update_seconds_since_ += r.seconds;
    snapshot_estimate_ = last_estimate_;
    snapshot_published_ = have_map_to_odom_;
  }
  if (r.updated) publishStats(msg->header.stamp, last_estimate_, r);  // every update: the held estimate's flag
}

// Odometry that moved farther since the last scan than the robot can drive: a global search.
void LocalizationNodelet::searchAgainIfOdometryJumped(const ros::Time& stamp, const mrpt::math::TPose2D& odom) {
  if (last_odom_seen_) {
    const auto& [then, before] = *last_odom_seen_;
    const double seconds = (stamp - then).toSec();
    if (odometryJumped(before, odom, seconds, odom_max_speed_)) {
      NODELET_WARN("odometry jumped %.1f m in %.2f s (faster than ~odom_max_speed %.1f m/s): global localization",
                   std::hypot(odom.x - before.x, odom.y - before.y), seconds, odom_max_speed_);
      localizer_->globalLocalization();
    }
  }
  last_odom_seen_ = std::make_pair(stamp, odom);
}

// A line when the estimate becomes trusted (converged) or stops being trusted.
void LocalizationNodelet::logConfidence(const PoseEstimate& e) {
  if (e.converged == converged_) return;
  converged_ = e.converged;
  if (e.converged)
    NODELET_INFO("converged at (%.2f, %.2f, %.2f): one cluster holds %.0f %% of the weight, position std %.2f m",
                 e.mean.x, e.mean.y, e.mean.phi, 100 * e.cluster_weight,
                 std::sqrt(std::max(0.0, e.covariance(0, 0) + e.covariance(1, 1))));
  else  // a state, not a fault: a restart or a hidden stretch also clears the flag
    NODELET_INFO("no longer converged: %d cluster%s, the heaviest %.0f %% of the weight", e.clusters,
                 e.clusters == 1 ? "" : "s", 100 * e.cluster_weight);
}

void LocalizationNodelet::publishPose(const ros::Time& stamp, const PoseEstimate& e, const mrpt::math::TPose2D& odom) {
  geometry_msgs::PoseWithCovarianceStamped out;
  out.header.stamp = stamp;
  out.header.frame_id = global_frame_;
  out.pose.pose = toPoseMsg(e.mean);
  out.pose.covariance = toCovariance6(e.covariance);
  pose_pub_.publish(out);
  // map -> odom = (map -> base) * (odom -> base)^-1
  map_to_odom_ = toTransform(e.mean) * toTransform(odom).inverse();
  have_map_to_odom_ = true;
  if (tf_broadcast_) sendMapToOdom(stamp);
}

void LocalizationNodelet::sendMapToOdom(const ros::Time& stamp) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp + transform_tolerance_;  // as amcl: valid a little into the future
  t.header.frame_id = global_frame_;
  t.child_frame_id = odom_frame_;
  t.transform = tf2::toMsg(map_to_odom_);
  tf_broadcaster_.sendTransform(t);
}

void LocalizationNodelet::publishCloud(const ros::Time& stamp, bool throttled) {
  if (cloud_pub_.getNumSubscribers() == 0 && !cloud_pub_.isLatched()) return;
  if (throttled && gui_publish_rate_ > 0) {  // amcl's gui_publish_rate, on the wall clock as amcl's
    const ros::WallTime now = ros::WallTime::now();
    if (now < last_cloud_ + ros::WallDuration(1.0 / gui_publish_rate_)) return;
    last_cloud_ = now;
  }
  geometry_msgs::PoseArray cloud;
  cloud.header.stamp = stamp;
  cloud.header.frame_id = global_frame_;
  for (const auto& p : localizer_->particles()) cloud.poses.push_back(toPoseMsg(p));
  cloud_pub_.publish(cloud);
}

void LocalizationNodelet::countLostScans(const std::string& publisher, uint32_t seq) {
  const uint32_t lost = scan_loss_.lostBefore(publisher, seq);
  if (lost == 0) return;
  lost_scans_ += lost;
  NODELET_WARN_THROTTLE(5.0, "%u scans lost so far (gaps in header.seq of %s's scans): the stream outruns "
                        "the filter; raise ~scan_queue_size or slow the stream", lost_scans_.load(),
                        publisher.c_str());
}

void LocalizationNodelet::publishStats(const ros::Time& stamp, const PoseEstimate& e, const UpdateReport& r) {
  std_msgs::Header header;
  header.stamp = stamp;
  header.frame_id = global_frame_;
  stats_pub_.publish(toFilterStats(r, e, localizer_->skippedScans(), {lost_scans_, dropped_scans_}, header));
}

void LocalizationNodelet::onInitialPose(const geometry_msgs::PoseWithCovarianceStampedConstPtr& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!localizer_) {
    NODELET_WARN("initialpose ignored: no map yet");
    return;
  }
  if (!msg->header.frame_id.empty() && msg->header.frame_id != global_frame_) {
    NODELET_WARN("initialpose in frame '%s', expected '%s'; ignored",
                 msg->header.frame_id.c_str(), global_frame_.c_str());
    return;
  }
  const mrpt::math::TPose2D pose = toPose2D(msg->pose.pose);
  try {
    if (localizer_->setPose(pose, toCovariance3(msg->pose.covariance))) {
      // a pose anywhere on the map is no pose: the scan-seeded search finds it faster
      NODELET_WARN("initialpose: its covariance spreads wider than the map; global localization instead");
      localizer_->globalLocalization();
    } else {
      NODELET_INFO("initial pose set to (%.2f, %.2f, %.2f)", pose.x, pose.y, pose.phi);
    }
    publishCloud(msg->header.stamp);
  } catch (const std::invalid_argument& e) {
    NODELET_WARN("initialpose ignored: %s", e.what());
  }
}

bool LocalizationNodelet::onGlobal(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!localizer_) return false;
  localizer_->globalLocalization();
  last_odom_seen_.reset();  // already searching: a jump now would only search again
  NODELET_INFO("global localization: particles spread over the free space");
  publishCloud(ros::Time::now());
  return true;
}

bool LocalizationNodelet::onRestart(canopy_mcl::Restart::Request& req, canopy_mcl::Restart::Response&) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!localizer_) return false;
  localizer_->restart(req.seed);
  force_update_ = false;  // the next scan is the new filter's odometry reference
  last_odom_seen_.reset();  // a new run: its odometry may start anywhere
  NODELET_INFO("restarted with seed %llu: particles spread over the free space",
               static_cast<unsigned long long>(req.seed));
  publishCloud(ros::Time::now());
  return true;
}

bool LocalizationNodelet::onNoMotion(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
  std::lock_guard<std::mutex> lock(mutex_);
  force_update_ = true;
  return true;
}

}  // namespace canopy_mcl

PLUGINLIB_EXPORT_CLASS(canopy_mcl::LocalizationNodelet, nodelet::Nodelet)

