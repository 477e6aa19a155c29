// canopy_mcl/CanopyMaskNodelet: top-view image in, canopy mask out (paper Algorithm 1).
//
// Subscribes  image        (sensor_msgs/Image, bgr8/rgb8/bgra8/rgba8)
// Publishes   canopy_mask  (sensor_msgs/Image, mono8, 255 = canopy, same header as the image)
// Parameters  ~resolution       metres per pixel of the incoming images (required, > 0)
//             ~mode             "auto" (default, adapts to the image) or "paper" (fixed band)
//             ~hsv_lower        [H, S, V] OpenCV units, default the paper's [25, 13, 0]
//             ~hsv_upper        [H, S, V], default [105, 255, 255]
//             ~min_canopy_area  m^2, paper mode; default the paper's 8000 px at 0.026 m/px
// Useful on its own to tune the extraction on a live stream or a bag.
#include <cv_bridge/cv_bridge.h>
#include <image_transport/image_transport.h>
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>
#include <ros/ros.h>
#include <sensor_msgs/image_encodings.h>

#include <memory>
#include <string>

#include "canopy_mcl/canopy_extractor.h"
#include "ros_conversions.h"
#include "ros_params.h"

namespace canopy_mcl {

class CanopyMaskNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    ros::NodeHandle& pnh = getPrivateNodeHandle();
    if (!pnh.getParam("resolution", resolution_) || !(resolution_ > 0.0)) {
      NODELET_ERROR("~resolution (metres per pixel, > 0) is required; got %f. Masks will not "
                    "be published until it is set and the nodelet reloaded.", resolution_);
      return;
    }
    params_ = readExtractorParams(pnh);

    it_ = std::make_unique<image_transport::ImageTransport>(getNodeHandle());
    pub_ = it_->advertise("canopy_mask", 1);
    sub_ = it_->subscribe("image", 1, &CanopyMaskNodelet::onImage, this);
    NODELET_INFO("canopy mask: %s mode, %.4f m/px", toString(params_.mode), resolution_);
  }

  void onImage(const sensor_msgs::ImageConstPtr& msg) {
    if (pub_.getNumSubscribers() == 0) return;
    cv::Mat bgr;
    std::string error;
    if (!imageToBgr(*msg, bgr, error)) {
      NODELET_ERROR_THROTTLE(5.0, "%s; image dropped", error.c_str());
      return;
    }
    try {
      const CanopyExtraction result = extractCanopies(bgr, resolution_, params_);
      pub_.publish(cv_bridge::CvImage(msg->header, sensor_msgs::image_encodings::MONO8, result.mask)
                       .toImageMsg());
    } catch (const std::exception& e) {
      NODELET_ERROR_THROTTLE(5.0, "canopy extraction failed: %s", e.what());
    }
  }

  double resolution_ = 0.0;
  CanopyExtractorParams params_;
  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::Publisher pub_;
  image_transport::Subscriber sub_;
};

}  // namespace canopy_mcl

PLUGINLIB_EXPORT_CLASS(canopy_mcl::CanopyMaskNodelet, nodelet::Nodelet)
