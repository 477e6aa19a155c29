#include "canopy_mcl/vehicle_detector.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace canopy_mcl {

std::optional<VehicleDetection> detectVehicle(const cv::Mat& bgr, const VehicleDetectorParams& p) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("detectVehicle: expected a non-empty 8-bit BGR image (CV_8UC3)");
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(p.hsv_lower[i]) || !std::isfinite(p.hsv_upper[i]))
      throw std::invalid_argument("detectVehicle: HSV bounds must be finite numbers");
  cv::Mat hsv, mask;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, p.hsv_lower, p.hsv_upper, mask);
  if (p.dilation_px > 1)
    cv::dilate(mask, mask, cv::getStructuringElement(cv::MORPH_RECT, {p.dilation_px, p.dilation_px}));
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  double best_area = 0;
  const std::vector<cv::Point>* best = nullptr;
  for (const auto& c : contours) {
    const double a = cv::contourArea(c);
    if (a > best_area) best_area = a, best = &c;
  }
  if (!best || best_area < p.min_area_px) return std::nullopt;
  const cv::Moments m = cv::moments(*best);
  return VehicleDetection{{m.m10 / m.m00, m.m01 / m.m00}, best_area};
}

}  // namespace canopy_mcl
