// Vehicle detection: the UGV's coloured marker in a top-view image -> the vehicle's pixel.
//
// As the original (reference section 1): HSV band (default the paper's purple marker, H 210-230
// deg, S and V 60-100 %), mask dilated 9 x 9, centroid of the largest contour.
//
// The marker's shape also gives the vehicle's orientation where it can: an elongated marker (a
// rectangle, the paper's) its long axis, up to a half turn; a marker narrower at its front than at
// its back (a triangle or an arrow pointing forward) also which way along it, from the skew of its
// pixels along the axis (their long thin tail points forward).
#pragma once

#include <opencv2/core.hpp>

#include <cmath>
#include <optional>

namespace canopy_mcl {

struct VehicleDetectorParams {
  cv::Scalar hsv_lower{105, 153, 153};  // OpenCV units (H 0-180)
  cv::Scalar hsv_upper{115, 255, 255};
  int dilation_px = 9;
  double min_area_px = 20.0;            // smaller blobs are noise: "not visible"
  // Orientation: the marker's pixels must number this many, its axes' standard deviations differ
  // by this ratio (a square shows no axis), and their skew along the long one exceed this (a
  // rectangle's is 0, a forward-pointing triangle's 0.57).
  double min_orientation_area_px = 40.0;
  double min_elongation = 1.25;
  double min_skew = 0.25;
};

struct VehicleDetection {
  cv::Point2d pixel;    // centroid, x right, y down (pixel centres at integer coordinates)
  double area_px = 0;   // of the dilated blob
  cv::Rect box;         // the dilated blob's bounding box
  // rad, counter-clockwise from the image's x axis with y up (a robot's heading in the image):
  // the marker's long axis, in [0, pi), NaN when it shows none; its front, NaN when the shape does
  // not tell front from back (then the front is axis or axis + pi).
  double axis = NAN;
  double heading = NAN;
};

// The vehicle's pixel, or std::nullopt when no marker is visible (under a canopy, out of view).
// Images of 256 px and more are searched coarse to fine (vehicle_detector.cpp): where two
// markers are about the same size, the coarse search may pick the other one.
// Throws std::invalid_argument on an empty or non-BGR image or non-finite bounds.
std::optional<VehicleDetection> detectVehicle(const cv::Mat& bgr,
                                              const VehicleDetectorParams& params = {});

}  // namespace canopy_mcl
