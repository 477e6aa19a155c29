// canopy_mcl/VirtualScanNodelet: low-altitude image stream in, virtual canopy scan out.
//
// Subscribes  image          sensor_msgs/Image (bgr8, rgb8, bgra8, rgba8); with ~camera, through
//                            image_transport's camera subscriber with camera_info beside it
//                            (sensor_msgs/CameraInfo, plumb_bob)
//             map_metadata   nav_msgs/MapMetaData, only without ~resolution
//             vehicle_pixel  geometry_msgs/PointStamped, optional: the vehicle's pixel (x right,
//                            y down), used for the image with the same stamp (or the latest one
//                            within ~vehicle_pixel_tolerance seconds)
// Publishes   scan           sensor_msgs/LaserScan in the robot's frame ~frame_id (turned by the
//                            robot's heading in the image, ~heading_source: scan_heading.h), the
//                            image's stamp; all NaN when the vehicle is not visible (under a
//                            canopy, not detected) or its heading is unknown
//             debug_image    bgr8: mask, vehicle and beams drawn (only when subscribed)
//             canopies       canopy_mcl/CanopyArray, metres in the scan's frame (only when
//                            subscribed)
// Canopies are extracted in the window the scan reaches (range_max and a 1 m margin around the
// vehicle): the mask in debug_image and the canopies are that window's.
// Parameters  see config/perception.yaml. ~resolution: the stream's metres per pixel; unset, the
//             map's (map_metadata: an orthophoto stream at the map's scale), with a warning.
// tf          ~heading_source tf or auto: ~robot_compass_frame -> ~frame_id and
//             ~camera_compass_frame -> the image's frame, both compass frames ENU (REP 103)
//             ~camera: ~camera_compass_frame -> the image's frame is the camera's pose, the compass
//             frame on the ground (its z the camera's height above it): each frame is resampled
//             onto the plane ~canopy_height around the vehicle, north-up at the stream's scale
//             (~resolution, else the map's), and scanned there, beams towards the nadir on planes
//             raised by ~canopy_relief (camera_scan.h)
#include <geometry_msgs/PointStamped.h>
#include <image_transport/image_transport.h>
#include <nav_msgs/MapMetaData.h>
#include <nodelet/nodelet.h>
#include <opencv2/imgproc.hpp>
#include <pluginlib/class_list_macros.hpp>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <tf2/LinearMath/Matrix3x3.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2_geometry_msgs/tf2_geometry_msgs.h>
#include <tf2_ros/buffer.h>

#include <canopy_mcl/CanopyArray.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "canopy_mcl/camera_ground.h"
#include "canopy_mcl/camera_scan.h"
#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/colour_calibration.h"
#include "canopy_mcl/scan_heading.h"
#include "canopy_mcl/vehicle_detector.h"
#include "canopy_mcl/virtual_scanner.h"
#include "ros_conversions.h"
#include "ros_params.h"
#include "tf_feed.h"

namespace canopy_mcl {

class VirtualScanNodelet : public nodelet::Nodelet {
 private:
  enum class Origin { kDetect, kCentre };

  void onInit() override {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    if (!readStreamScale(nh, pnh)) return;
    extractor_ = readExtractorParams(pnh);
    readColourCalibration(pnh);
    readCameraPlanes(pnh);
    readScanParams(pnh);
    readVehicleOrigin(pnh);
    const HeadingSource source = readHeadingSource(pnh);
    readCompasses(nh, pnh, source);
    advertiseOutputs(nh);
    subscribeInputs(nh);
    logSetup(source);
  }

  // The stream's metres per pixel: ~resolution, else the map's (map_metadata, subscribed here).
  // False when ~resolution is set but no scale: nothing is set up.
  bool readStreamScale(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
    if (pnh.hasParam("resolution")) {
      double resolution = 0;
      if (!pnh.getParam("resolution", resolution) || !std::isfinite(resolution) || !(resolution > 0.0)) {
        NODELET_ERROR("~resolution must be the image stream's metres per pixel (> 0); no scans will be published");
        return false;
      }
      resolution_ = resolution;
    } else {  // an orthophoto stream at the map's own scale (record_flight's)
      map_metadata_sub_ = nh.subscribe("map_metadata", 1, &VirtualScanNodelet::onMapMetadata, this);
    }
    return true;
  }

  // ~colour_calibration: a later flight's colours put in the map image's (extract_canopies
  // --reference --calibration-out). A file that cannot be used is named and left out: the scans
  // then read the frames in their own colours.
  void readColourCalibration(ros::NodeHandle& pnh) {
    std::string path;
    pnh.param("colour_calibration", path, std::string());
    if (path.empty()) return;
    try {
      calibration_ = loadColourCalibration(path);
      NODELET_INFO("frames put in the map image's colours by %s", path.c_str());
    } catch (const std::exception& e) {
      NODELET_ERROR("~colour_calibration: %s; the frames are read in their own colours", e.what());
    }
  }

  // The frame as the extraction reads it: through ~colour_calibration's curves when given.
  void calibrate(cv::Mat& bgr) const {
    if (calibration_) bgr = applyColourCalibration(bgr, *calibration_);
  }

  // ~camera, and the planes a camera's frames are resampled onto (the defaults on bad values).
  void readCameraPlanes(ros::NodeHandle& pnh) {
    pnh.param("camera", camera_mode_, false);
    pnh.param("canopy_height", planes_.height, planes_.height);
    pnh.param("canopy_relief", planes_.relief, planes_.relief);
    if (!(planes_.relief >= 0) || !(planes_.height >= 0) || !std::isfinite(planes_.height + planes_.relief)) {
      NODELET_ERROR("~canopy_height and ~canopy_relief must be metres >= 0; using %.1f and %.1f",
                    kDefaultCanopyHeight, kDefaultCanopyRelief);
      planes_ = ReliefPlanes{};
    }
  }

  // The scanner's beams and ranges (the defaults when the scanner refuses them).
  void readScanParams(ros::NodeHandle& pnh) {
    VirtualScanParams sp;
    pnh.param("beams", sp.beams, sp.beams);
    pnh.param("range_min", sp.range_min, sp.range_min);
    pnh.param("range_max", sp.range_max, sp.range_max);
    try {
      scanner_.emplace(sp);
    } catch (const std::invalid_argument& e) {
      NODELET_ERROR("bad scan parameters (%s); using the defaults", e.what());
      scanner_.emplace(VirtualScanParams{});
    }
  }

  // Where the scan starts: the vehicle's marker colours, ~origin, the scan's frame and how far in
  // time a vehicle_pixel may be from its image.
  void readVehicleOrigin(ros::NodeHandle& pnh) {
    vehicle_.hsv_lower = readHsv(pnh, "vehicle_hsv_lower", vehicle_.hsv_lower);
    vehicle_.hsv_upper = readHsv(pnh, "vehicle_hsv_upper", vehicle_.hsv_upper);
    std::string origin;
    pnh.param<std::string>("origin", origin, "detect");
    if (origin == "centre" || origin == "center") {
      origin_ = Origin::kCentre;
    } else if (origin != "detect") {
      NODELET_ERROR("~origin must be 'detect' or 'centre', got '%s'; using 'detect'", origin.c_str());
    }
    pnh.param<std::string>("frame_id", frame_id_, "base_link");
    pnh.param("vehicle_pixel_tolerance", pixel_tolerance_, 0.05);
  }

  // ~heading_source and ~heading_hold: how the robot's heading in the image is found.
  HeadingSource readHeadingSource(ros::NodeHandle& pnh) {
    HeadingSource source = HeadingSource::kAuto;
    readChoice(pnh, "heading_source", parseHeadingSource, source);
    double hold = 1.0;
    pnh.param("heading_hold", hold, hold);
    try {
      heading_.emplace(source, hold);
    } catch (const std::invalid_argument& e) {
      NODELET_ERROR("~heading_hold: %s; using 1 s", e.what());
      heading_.emplace(source, 1.0);
    }
    return source;
  }

  // The compass frames and ~tf_wait; tf listened to only when a camera's pose or the compasses
  // may be needed.
  void readCompasses(ros::NodeHandle& nh, ros::NodeHandle& pnh, HeadingSource source) {
    pnh.param<std::string>("robot_compass_frame", robot_compass_, "enu");
    pnh.param<std::string>("camera_compass_frame", camera_compass_, "");
    if (camera_compass_.empty()) camera_compass_ = robot_compass_;
    pnh.param("tf_wait", tf_wait_, tf_wait_);
    if (!(tf_wait_ >= 0) || !std::isfinite(tf_wait_)) {
      NODELET_ERROR("~tf_wait must be a number of seconds >= 0; using 0.2");
      tf_wait_ = 0.2;
    }
    if (camera_mode_ || source == HeadingSource::kAuto || source == HeadingSource::kTf) {
      tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
      tf_feed_ = std::make_unique<TfFeed>(nh, *tf_buffer_, [](const geometry_msgs::TransformStamped&) { return true; });
    }
  }

  // scan, canopies and debug_image.
  void advertiseOutputs(ros::NodeHandle& nh) {
    scan_pub_ = nh.advertise<sensor_msgs::LaserScan>("scan", 5);
    canopies_pub_ = nh.advertise<canopy_mcl::CanopyArray>("canopies", 2);
    it_ = std::make_unique<image_transport::ImageTransport>(nh);
    debug_pub_ = it_->advertise("debug_image", 1);
  }

  // vehicle_pixel, then the images: a camera's (with camera_info) or an orthophoto stream's.
  void subscribeInputs(ros::NodeHandle& nh) {
    // On its own thread: an image waiting for its pixel must not wait for a message queued
    // behind itself on the nodelet's queue (which runs one callback at a time).
    ros::SubscribeOptions pixel_options = ros::SubscribeOptions::create<geometry_msgs::PointStamped>(
        "vehicle_pixel", 10, [this](const geometry_msgs::PointStampedConstPtr& m) { onPixel(m); }, ros::VoidPtr(), &pixel_queue_);
    pixel_sub_ = nh.subscribe(pixel_options);
    pixel_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &pixel_queue_);
    pixel_spinner_->start();
    if (camera_mode_)
      camera_sub_ = it_->subscribeCamera("image", 2, &VirtualScanNodelet::onCamera, this);
    else
      image_sub_ = it_->subscribe("image", 2, &VirtualScanNodelet::onImage, this);
  }

  // One line of what the nodelet was set up to do, for the launch's log.
  void logSetup(HeadingSource source) {
    char scale[32] = "the map's m/px";
    if (resolution_ > 0) std::snprintf(scale, sizeof scale, "%.4g m/px", resolution_.load());
    NODELET_INFO("virtual scan: %s extraction, %s, %d beams %.2f-%.2f m, origin %s, in %s (heading: %s)%s",
                 toString(extractor_.mode), scale, scanner_->params().beams,
                 scanner_->params().range_min, scanner_->params().range_max,
                 origin_ == Origin::kCentre ? "image centre" : "detected vehicle (or topic)", frame_id_.c_str(),
                 toString(source), camera_mode_ ? ", a camera's frames projected onto the crowns' plane" : "");
  }

  void onMapMetadata(const nav_msgs::MapMetaDataConstPtr& msg) {
    const double r = msg->resolution;
    if (!(r > 0) || !std::isfinite(r) || r == resolution_) return;
    resolution_ = r;
    NODELET_WARN("~resolution not set: the stream is taken at the map's scale, %.4g m/px (map_metadata); set "
                 "stream_resolution:= for a stream at another scale", r);
  }

  void onPixel(const geometry_msgs::PointStampedConstPtr& msg) {
    std::lock_guard<std::mutex> lock(pixel_mutex_);
    pixels_.push_back(msg);
    if (pixels_.size() > kPixelsKept) pixels_.pop_front();
  }

  // The vehicle_pixel for an image's stamp. Once the topic has spoken, a pixel that has not
  // arrived yet (it travels on its own connection) is waited for up to ~tf_wait (wall clock).
  std::optional<cv::Point2d> pixelFromTopic(const ros::Time& stamp) {
    const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(tf_wait_);
    while (true) {
      {
        std::lock_guard<std::mutex> lock(pixel_mutex_);
        if (pixels_.empty()) return std::nullopt;
        // the nearest in time of the pixels kept (an image may wait while later pixels arrive)
        geometry_msgs::PointStampedConstPtr best;
        for (const auto& p : pixels_)
          if (!best || std::abs((p->header.stamp - stamp).toSec()) < std::abs((best->header.stamp - stamp).toSec()))
            best = p;
        if (std::abs((best->header.stamp - stamp).toSec()) <= pixel_tolerance_)
          return cv::Point2d(best->point.x, best->point.y);
        if (pixels_.back()->header.stamp > stamp) return std::nullopt;  // the topic is past this image
      }
      if (ros::WallTime::now() >= until || !ros::ok()) return std::nullopt;
      ros::WallDuration(0.002).sleep();
    }
  }

  // The stream's scale (m/px) now; false, logged, while neither ~resolution nor map_metadata set it.
  bool scaleKnown(double& resolution, const char* of) {
    resolution = resolution_;
    if (resolution > 0) return true;
    NODELET_WARN_THROTTLE(5.0, "no scale for %s yet (~resolution not set, no map_metadata received); image dropped",
                          of);
    return false;
  }

  void onImage(const sensor_msgs::ImageConstPtr& msg) {
    cv::Mat bgr;
    std::string error;
    if (!imageToBgr(*msg, bgr, error)) {
      NODELET_ERROR_THROTTLE(5.0, "%s; image dropped", error.c_str());
      return;
    }
    double resolution;
    if (!scaleKnown(resolution, "the stream")) return;
    try {
      calibrate(bgr);
      process(*msg, bgr, resolution);
    } catch (const std::exception& e) {
      NODELET_ERROR_THROTTLE(5.0, "virtual scan failed: %s; image dropped", e.what());
    }
  }

  // A frame's transform from a compass frame at an image's stamp: tf and images travel on separate
  // connections, so it may come a little after the image. Waited for on the wall clock (a paused
  // simulated clock must not hang this); frames tf has never seen are not waited for.
  std::optional<geometry_msgs::TransformStamped> lookup(const std::string& compass, const std::string& frame,
                                                        const ros::Time& stamp) {
    if (!tf_buffer_ || frame.empty()) return std::nullopt;
    const bool known = tf_buffer_->_frameExists(compass) && tf_buffer_->_frameExists(frame);
    const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(known ? tf_wait_ : 0.0);
    while (!tf_buffer_->canTransform(compass, frame, stamp) && ros::WallTime::now() < until && ros::ok())
      ros::WallDuration(0.002).sleep();
    try {
      return tf_buffer_->lookupTransform(compass, frame, stamp);
    } catch (const tf2::TransformException& e) {
      last_tf_error_ = e.what();
      return std::nullopt;
    }
  }

  // The yaw of a transform's x axis in its parent frame.
  static double yawOf(const geometry_msgs::Transform& t) {
    tf2::Quaternion q;
    tf2::fromMsg(t.rotation, q);
    const tf2::Matrix3x3 r(q);
    return std::atan2(r[1][0], r[0][0]);
  }

  // The robot's heading in its compass frame (ENU): its frame's yaw there.
  std::optional<double> robotCompassYaw(const ros::Time& stamp) {
    const auto robot = lookup(robot_compass_, frame_id_, stamp);
    if (!robot) return std::nullopt;
    return yawOf(robot->transform);
  }

  void onCamera(const sensor_msgs::ImageConstPtr& msg, const sensor_msgs::CameraInfoConstPtr& info) {
    cv::Mat bgr;
    std::string error;
    PinholeCamera camera;
    if (!imageToBgr(*msg, bgr, error) || !toPinholeCamera(*info, camera, error)) {
      NODELET_ERROR_THROTTLE(5.0, "%s; image dropped", error.c_str());
      return;
    }
    if (bgr.cols != camera.width || bgr.rows != camera.height) {
      NODELET_ERROR_THROTTLE(5.0, "the image is %d x %d, its camera_info %d x %d; image dropped", bgr.cols, bgr.rows,
                             camera.width, camera.height);
      return;
    }
    double resolution;
    if (!scaleKnown(resolution, "the ground patch")) return;
    std_msgs::Header header = msg->header;
    header.frame_id = frame_id_;
    const auto pose = lookup(camera_compass_, msg->header.frame_id, msg->header.stamp);
    if (!pose) {
      NODELET_WARN_THROTTLE(5.0, "no tf %s -> %s (the camera's pose above the ground: %s); the scan is published "
                            "without ranges", camera_compass_.c_str(), msg->header.frame_id.c_str(),
                            last_tf_error_.c_str());
      scan_pub_.publish(toLaserScan(scanner_->invalidScan(), header));
      return;
    }
    try {
      calibrate(bgr);
      processCamera(*msg, bgr, camera, toCameraPose(pose->transform), resolution);
    } catch (const std::exception& e) {
      NODELET_ERROR_THROTTLE(5.0, "virtual scan failed: %s; image dropped", e.what());
    }
  }

  // A camera's frame: the vehicle's pixel (the topic, else detected, else the centre) gives its
  // ground point; the frame resampled onto the crowns' plane around it (north-up, the camera
  // compass's axes) is scanned as an orthophoto frame, the robot's heading its compass yaw (or its
  // marker's in the resampled patch).
  void processCamera(const sensor_msgs::Image& msg, const cv::Mat& bgr, const PinholeCamera& camera,
                     const CameraPose& pose, double res) {
    std::optional<cv::Point2d> pixel = pixelFromTopic(msg.header.stamp);
    if (!pixel && origin_ == Origin::kDetect) {
      const auto detected = detectVehicle(bgr, vehicle_);
      if (detected) pixel = detected->pixel;
    }
    if (!pixel && origin_ == Origin::kCentre) pixel = cv::Point2d((bgr.cols - 1) / 2.0, (bgr.rows - 1) / 2.0);
    const double reach = scanner_->params().range_max + kScanWindowMarginM;
    std::optional<CameraView> view_on_plane;
    if (pixel) view_on_plane = cameraView(bgr, camera, pose, *pixel, reach, res, planes_);
    HeadingInputs in;
    if (view_on_plane && (heading_->source() == HeadingSource::kMarker || heading_->source() == HeadingSource::kAuto)) {
      const auto marker = detectVehicle(view_on_plane->plane.patch.image, vehicle_);
      if (marker) in.marker_heading = marker->heading, in.marker_axis = marker->axis;
    }
    if ((heading_->source() == HeadingSource::kAuto && !std::isfinite(in.marker_heading)) ||
        heading_->source() == HeadingSource::kTf)
      in.tf = robotCompassYaw(msg.header.stamp);  // the patches' axes are the compass's
    const auto heading = heading_->resolve(msg.header.stamp.toSec(), in);
    std_msgs::Header header = msg.header;
    header.frame_id = frame_id_;
    if (!view_on_plane || !heading) {
      if (!pixel) NODELET_WARN_THROTTLE(5.0, "no vehicle pixel for the frame (~origin %s)", origin_ == Origin::kDetect ? "detect" : "centre");
      else if (!view_on_plane) NODELET_WARN_THROTTLE(5.0, "the vehicle's pixel (%.1f, %.1f) does not look at the ground", pixel->x, pixel->y);
      else NODELET_WARN_THROTTLE(5.0, "the robot's heading is unknown (~heading_source %s: %s); its scan is published "
                                 "without ranges", toString(heading_->source()), why(in).c_str());
      scan_pub_.publish(toLaserScan(scanner_->invalidScan(), header));
      return;
    }
    const GroundViewScan scanned = scanCameraView(*view_on_plane, heading->heading, extractor_, *scanner_);
    const VehicleGroundView& view = view_on_plane->plane;
    scan_pub_.publish(toLaserScan(scanned.scan, header));
    if (canopies_pub_.getNumSubscribers() > 0)
      publishCanopies(scanned.extraction, view.vehicle_px, heading->heading, header, res);
    if (debug_pub_.getNumSubscribers() > 0)
      publishDebug(view.patch.image, scanned.extraction, view.vehicle_px, scanned.scan, heading->heading, msg.header, res);
  }

  // The robot's heading in the image from the compasses: its frame's yaw in the robot's compass
  // frame less the image's x axis (the camera's optical x: the image's columns) in the camera's.
  std::optional<double> compassHeading(const std_msgs::Header& image) {
    const auto robot_yaw = robotCompassYaw(image.stamp);
    if (!robot_yaw) return std::nullopt;
    const auto camera = lookup(camera_compass_, image.frame_id, image.stamp);
    if (!camera) return std::nullopt;
    return *robot_yaw - yawOf(camera->transform);
  }

  void process(const sensor_msgs::Image& msg, const cv::Mat& bgr, double res) {
    std::optional<cv::Point2d> origin = pixelFromTopic(msg.header.stamp);
    std::optional<VehicleDetection> detected;
    if (!origin && origin_ == Origin::kDetect) {
      detected = detectVehicle(bgr, vehicle_);
      if (detected) origin = detected->pixel;
    } else if (heading_->source() == HeadingSource::kMarker) {
      detected = detectVehicle(bgr, vehicle_);  // for its orientation
    }
    if (!origin && origin_ == Origin::kCentre) origin = cv::Point2d((bgr.cols - 1) / 2.0, (bgr.rows - 1) / 2.0);
    HeadingInputs in;
    if (detected) in.marker_heading = detected->heading, in.marker_axis = detected->axis;
    // the compasses, unless the marker already gives the heading (auto tries it first)
    if ((heading_->source() == HeadingSource::kAuto && !std::isfinite(in.marker_heading)) ||
        heading_->source() == HeadingSource::kTf)
      in.tf = compassHeading(msg.header);
    const auto heading = heading_->resolve(msg.header.stamp.toSec(), in);
    if (origin && !heading)
      NODELET_WARN_THROTTLE(5.0, "the robot's heading in the image is unknown (~heading_source %s: %s); its "
                            "scan is published without ranges", toString(heading_->source()), why(in).c_str());
    std_msgs::Header header = msg.header;
    header.frame_id = frame_id_;
    VirtualScan scan;
    const bool inside = origin && heading && origin->x >= -0.5 && origin->y >= -0.5 &&
                        origin->x < bgr.cols - 0.5 && origin->y < bgr.rows - 0.5;
    // Canopies are extracted only where the scan reaches (extractCanopiesAround): on a 1920 x
    // 1080 frame that halves the extraction. The debug image shows that window.
    CanopyExtraction extraction;
    if (inside) {
      const double reach_px = (scanner_->params().range_max + kScanWindowMarginM) / res;
      extraction = extractCanopiesAround(bgr, *origin, reach_px, res, extractor_);
      scan = scanner_->scan(extraction.mask, *origin, res, cv::Mat(), heading->heading);
    } else {
      // Not visible (hidden, not detected, or outside the frame), or its heading unknown: an
      // all-invalid scan, so that the localizer applies the motion update only.
      if (origin && heading)
        NODELET_WARN_THROTTLE(5.0, "vehicle pixel (%.1f, %.1f) outside the image", origin->x, origin->y);
      scan = scanner_->invalidScan();
    }
    scan_pub_.publish(toLaserScan(scan, header));
    const double yaw = heading ? heading->heading : 0.0;
    if (canopies_pub_.getNumSubscribers() > 0 && inside) publishCanopies(extraction, *origin, yaw, header, res);
    if (debug_pub_.getNumSubscribers() > 0) {
      if (!inside) extraction = extractCanopies(bgr, res, extractor_);
      publishDebug(bgr, extraction, origin, scan, yaw, msg.header, res);
    }
  }

  // Why no source gave a heading, for the warning.
  std::string why(const HeadingInputs& in) const {
    std::string out;
    const HeadingSource s = heading_->source();
    if (s == HeadingSource::kAuto || s == HeadingSource::kMarker)
      out += std::isfinite(in.marker_axis) ? "the marker shows its axis but not its front"
                                           : "no marker that shows the vehicle's orientation";
    if (s == HeadingSource::kAuto || s == HeadingSource::kTf)
      out += (out.empty() ? "" : "; ") + std::string("no tf ") + robot_compass_ + " -> " + frame_id_ + " and " +
             camera_compass_ + " -> the image's frame (" +
             (last_tf_error_.empty() ? "the image has no frame_id" : last_tf_error_) + ")";
    return out;
  }

  void publishCanopies(const CanopyExtraction& e, cv::Point2d o, double heading, const std_msgs::Header& header,
                       double res) {
    canopy_mcl::CanopyArray out;
    out.header = header;
    const double c = std::cos(heading), s = std::sin(heading);
    auto metres = [&](double x, double y) {  // in the robot's frame
      const double right = (x - o.x) * res, up = (o.y - y) * res;  // image axes, y up
      geometry_msgs::Point32 p;
      p.x = static_cast<float>(c * right + s * up);
      p.y = static_cast<float>(-s * right + c * up);
      return p;
    };
    for (const DetectedCanopy& c : e.canopies) {
      canopy_mcl::Canopy m;
      const auto centre = metres(c.centroid_px.x, c.centroid_px.y);
      m.centroid.x = centre.x;
      m.centroid.y = centre.y;
      m.area = c.area_m2;
      for (const cv::Point& p : c.contour) m.contour.points.push_back(metres(p.x, p.y));
      out.canopies.push_back(std::move(m));
    }
    canopies_pub_.publish(out);
  }

  void publishDebug(const cv::Mat& bgr, const CanopyExtraction& e,
                    const std::optional<cv::Point2d>& origin, const VirtualScan& scan, double heading,
                    const std_msgs::Header& header, double res) {
    cv::Mat out = bgr.clone();
    cv::Mat green(bgr.size(), CV_8UC3, cv::Scalar(0, 160, 0));
    cv::Mat blended;
    cv::addWeighted(bgr, 0.6, green, 0.4, 0, blended);
    blended.copyTo(out, e.mask);
    if (origin) {
      const double max_px = scan.range_max / res;
      for (size_t i = 0; i < scan.ranges.size(); ++i) {
        const float r = scan.ranges[i];
        if (std::isnan(r)) continue;
        const double a = heading + scan.angle_min + i * scan.angle_increment;  // in the image
        const double len = std::isfinite(r) ? r / res : max_px;
        const cv::Point end(static_cast<int>(std::lround(origin->x + len * std::cos(a))),
                            static_cast<int>(std::lround(origin->y - len * std::sin(a))));
        cv::line(out, cv::Point(std::lround(origin->x), std::lround(origin->y)), end,
                 std::isfinite(r) ? cv::Scalar(0, 0, 255) : cv::Scalar(160, 160, 160), 1,
                 cv::LINE_AA);
      }
      cv::circle(out, cv::Point(std::lround(origin->x), std::lround(origin->y)), 6,
                 cv::Scalar(217, 101, 43), cv::FILLED, cv::LINE_AA);
    }
    debug_pub_.publish(cv_bridge::CvImage(header, sensor_msgs::image_encodings::BGR8, out).toImageMsg());
  }

  std::atomic<double> resolution_{0};  // m/px: ~resolution, or map_metadata's
  CanopyExtractorParams extractor_;
  std::optional<ColourCalibration> calibration_;  // ~colour_calibration
  VehicleDetectorParams vehicle_;
  std::optional<VirtualScanner> scanner_;
  Origin origin_ = Origin::kDetect;
  std::string frame_id_;
  double pixel_tolerance_ = 0.05;
  std::optional<ScanHeading> heading_;
  std::string robot_compass_, camera_compass_, last_tf_error_;
  double tf_wait_ = 0.2;  // s of wall time an image waits for the compasses at its stamp
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<TfFeed> tf_feed_;  // after the buffer: it goes first
  std::mutex pixel_mutex_;
  static constexpr size_t kPixelsKept = 32;  // vehicle_pixel messages kept for the images behind them
  std::deque<geometry_msgs::PointStampedConstPtr> pixels_;
  ros::Publisher scan_pub_, canopies_pub_;
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::Publisher debug_pub_;
  image_transport::Subscriber image_sub_;
  image_transport::CameraSubscriber camera_sub_;
  bool camera_mode_ = false;   // ~camera: a camera's frames (camera_info, its pose in tf)
  ReliefPlanes planes_;        // ~canopy_height, ~canopy_relief: the planes a camera's frames are resampled onto
  ros::CallbackQueue pixel_queue_;
  std::unique_ptr<ros::AsyncSpinner> pixel_spinner_;  // before the subscriber: it is stopped after it
  ros::Subscriber pixel_sub_, map_metadata_sub_;
};

}  // namespace canopy_mcl

PLUGINLIB_EXPORT_CLASS(canopy_mcl::VirtualScanNodelet, nodelet::Nodelet)
