// Vehicle detection: the UGV's coloured marker in a top-view image -> the vehicle's pixel.
//
// As the original (reference section 1): HSV band (default the paper's purple marker, H 210-230
// deg, S and V 60-100 %), mask dilated 9 x 9, centroid of the largest contour.
#pragma once

#include <opencv2/core.hpp>

#include <optional>

namespace canopy_mcl {

struct VehicleDetectorParams {
  cv::Scalar hsv_lower{105, 153, 153};  // OpenCV units (H 0-180)
  cv::Scalar hsv_upper{115, 255, 255};
  int dilation_px = 9;
  double min_area_px = 20.0;            // smaller blobs are noise: "not visible"
};

struct VehicleDetection {
  cv::Point2d pixel;    // centroid, x right, y down (pixel centres at integer coordinates)
  double area_px = 0;   // of the dilated blob
  cv::Rect box;         // the dilated blob's bounding box
};

// The vehicle's pixel, or std::nullopt when no marker is visible (under a canopy, out of view).
// Images of 256 px and more are searched coarse to fine (vehicle_detector.cpp): where two
// markers are about the same size, the coarse search may pick the other one.
// Throws std::invalid_argument on an empty or non-BGR image or non-finite bounds.
std::optional<VehicleDetection> detectVehicle(const cv::Mat& bgr,
                                              const VehicleDetectorParams& params = {});

}  // namespace canopy_mcl
