// canopy_mcl/VirtualScanNodelet: low-altitude image stream in, virtual canopy scan out.
//
// Subscribes  image          sensor_msgs/Image (bgr8, rgb8, bgra8, rgba8)
//             vehicle_pixel  geometry_msgs/PointStamped, optional: the vehicle's pixel (x right,
//                            y down), used for the image with the same stamp (or the latest one
//                            within ~vehicle_pixel_tolerance seconds)
// Publishes   scan           sensor_msgs/LaserScan, frame ~frame_id, the image's stamp; all NaN
//                            when the vehicle is not visible (under a canopy, not detected)
//             debug_image    bgr8: mask, vehicle and beams drawn (only when subscribed)
//             canopies       canopy_mcl/CanopyArray, metres in the scan's frame (only when
//                            subscribed)
// Canopies are extracted in the window the scan reaches (range_max and a 1 m margin around the
// vehicle): the mask in debug_image and the canopies are that window's.
// Parameters  see config/perception.yaml; ~resolution is required.
#include <geometry_msgs/PointStamped.h>
#include <image_transport/image_transport.h>
#include <nodelet/nodelet.h>
#include <opencv2/imgproc.hpp>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>

#include <canopy_mcl/CanopyArray.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/vehicle_detector.h"
#include "canopy_mcl/virtual_scanner.h"
#include "ros_conversions.h"
#include "ros_params.h"

namespace canopy_mcl {

class VirtualScanNodelet : public nodelet::Nodelet {
 private:
  enum class Origin { kDetect, kCentre };

  void onInit() override {
    ros::NodeHandle& nh = getNodeHandle();
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    if (!pnh.getParam("resolution", resolution_) || !std::isfinite(resolution_) ||
        !(resolution_ > 0.0)) {
      NODELET_ERROR("~resolution (metres per pixel of the image stream, > 0) is required; no "
                    "scans will be published");
      return;
    }
    extractor_ = readExtractorParams(pnh);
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

    scan_pub_ = nh.advertise<sensor_msgs::LaserScan>("scan", 5);
    canopies_pub_ = nh.advertise<canopy_mcl::CanopyArray>("canopies", 2);
    it_ = std::make_unique<image_transport::ImageTransport>(nh);
    debug_pub_ = it_->advertise("debug_image", 1);
    pixel_sub_ = nh.subscribe("vehicle_pixel", 10, &VirtualScanNodelet::onPixel, this);
    image_sub_ = it_->subscribe("image", 2, &VirtualScanNodelet::onImage, this);
    NODELET_INFO("virtual scan: %s extraction, %.4f m/px, %d beams %.2f-%.2f m, origin %s",
                 toString(extractor_.mode), resolution_, scanner_->params().beams,
                 scanner_->params().range_min, scanner_->params().range_max,
                 origin_ == Origin::kCentre ? "image centre" : "detected vehicle (or topic)");
  }

  void onPixel(const geometry_msgs::PointStampedConstPtr& msg) {
    std::lock_guard<std::mutex> lock(pixel_mutex_);
    last_pixel_ = msg;
  }

  std::optional<cv::Point2d> pixelFromTopic(const ros::Time& stamp) {
    std::lock_guard<std::mutex> lock(pixel_mutex_);
    if (!last_pixel_) return std::nullopt;
    if (std::abs((last_pixel_->header.stamp - stamp).toSec()) > pixel_tolerance_) return std::nullopt;
    return cv::Point2d(last_pixel_->point.x, last_pixel_->point.y);
  }

  void onImage(const sensor_msgs::ImageConstPtr& msg) {
    cv::Mat bgr;
    std::string error;
    if (!imageToBgr(*msg, bgr, error)) {
      NODELET_ERROR_THROTTLE(5.0, "%s; image dropped", error.c_str());
      return;
    }
    try {
      process(*msg, bgr);
    } catch (const std::exception& e) {
      NODELET_ERROR_THROTTLE(5.0, "virtual scan failed: %s; image dropped", e.what());
    }
  }

  void process(const sensor_msgs::Image& msg, const cv::Mat& bgr) {
    std::optional<cv::Point2d> origin = pixelFromTopic(msg.header.stamp);
    if (!origin) {
      if (origin_ == Origin::kCentre) {
        origin = cv::Point2d((bgr.cols - 1) / 2.0, (bgr.rows - 1) / 2.0);
      } else if (auto v = detectVehicle(bgr, vehicle_)) {
        origin = v->pixel;
      }
    }
    std_msgs::Header header = msg.header;
    header.frame_id = frame_id_;
    VirtualScan scan;
    const bool inside = origin && origin->x >= -0.5 && origin->y >= -0.5 &&
                        origin->x < bgr.cols - 0.5 && origin->y < bgr.rows - 0.5;
    // Canopies are extracted only where the scan reaches (extractCanopiesAround): on a 1920 x
    // 1080 frame that halves the extraction. The debug image shows that window.
    CanopyExtraction extraction;
    if (inside) {
      const double reach_px = (scanner_->params().range_max + kScanWindowMarginM) / resolution_;
      extraction = extractCanopiesAround(bgr, *origin, reach_px, resolution_, extractor_);
      scan = scanner_->scan(extraction.mask, *origin, resolution_);
    } else {
      // Not visible (hidden, not detected, or outside the frame): an all-invalid scan, so that
      // the localizer applies the motion update only.
      if (origin) NODELET_WARN_THROTTLE(5.0, "vehicle pixel (%.1f, %.1f) outside the image", origin->x, origin->y);
      scan = scanner_->invalidScan();
    }
    scan_pub_.publish(toLaserScan(scan, header));
    if (canopies_pub_.getNumSubscribers() > 0 && inside) publishCanopies(extraction, *origin, header);
    if (debug_pub_.getNumSubscribers() > 0) {
      if (!inside) extraction = extractCanopies(bgr, resolution_, extractor_);
      publishDebug(bgr, extraction, origin, scan, msg.header);
    }
  }

  void publishCanopies(const CanopyExtraction& e, cv::Point2d o, const std_msgs::Header& header) {
    canopy_mcl::CanopyArray out;
    out.header = header;
    auto metres = [&](double x, double y) {
      geometry_msgs::Point32 p;
      p.x = static_cast<float>((x - o.x) * resolution_);
      p.y = static_cast<float>((o.y - y) * resolution_);  // y up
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
                    const std::optional<cv::Point2d>& origin, const VirtualScan& scan,
                    const std_msgs::Header& header) {
    cv::Mat out = bgr.clone();
    cv::Mat green(bgr.size(), CV_8UC3, cv::Scalar(0, 160, 0));
    cv::Mat blended;
    cv::addWeighted(bgr, 0.6, green, 0.4, 0, blended);
    blended.copyTo(out, e.mask);
    if (origin) {
      const double max_px = scan.range_max / resolution_;
      for (size_t i = 0; i < scan.ranges.size(); ++i) {
        const float r = scan.ranges[i];
        if (std::isnan(r)) continue;
        const double a = scan.angle_min + i * scan.angle_increment;
        const double len = std::isfinite(r) ? r / resolution_ : max_px;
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

  double resolution_ = 0;
  CanopyExtractorParams extractor_;
  VehicleDetectorParams vehicle_;
  std::optional<VirtualScanner> scanner_;
  Origin origin_ = Origin::kDetect;
  std::string frame_id_;
  double pixel_tolerance_ = 0.05;
  std::mutex pixel_mutex_;
  geometry_msgs::PointStampedConstPtr last_pixel_;
  ros::Publisher scan_pub_, canopies_pub_;
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::Publisher debug_pub_;
  image_transport::Subscriber image_sub_;
  ros::Subscriber pixel_sub_;
};

}  // namespace canopy_mcl

PLUGINLIB_EXPORT_CLASS(canopy_mcl::VirtualScanNodelet, nodelet::Nodelet)
