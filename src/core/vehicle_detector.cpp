#include "canopy_mcl/vehicle_detector.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace canopy_mcl {

namespace {

// The marker's axis and front from its own pixels (`marker`, non-zero, undilated), into `d`.
void orient(const cv::Mat& marker, const VehicleDetectorParams& p, VehicleDetection& d) {
  const cv::Moments m = cv::moments(marker, true);
  if (m.m00 < p.min_orientation_area_px) return;
  const double n = m.m00, xx = m.mu20 / n, yy = m.mu02 / n, xy = m.mu11 / n;
  const double half = 0.5 * (xx + yy), diff = std::hypot(0.5 * (xx - yy), xy);
  const double major = half + diff, minor = std::max(half - diff, 1e-12);
  if (std::sqrt(major / minor) < p.min_elongation) return;
  // the long axis in the image's axes (y down), then its skew along it
  const double a = 0.5 * std::atan2(2 * xy, xx - yy), ux = std::cos(a), uy = std::sin(a);
  const double third = (ux * ux * ux * m.mu30 + 3 * ux * ux * uy * m.mu21 + 3 * ux * uy * uy * m.mu12 +
                        uy * uy * uy * m.mu03) / n;
  const double skew = third / std::pow(major, 1.5);
  const double up = std::atan2(-uy, ux);  // y up
  d.axis = up < 0 ? up + M_PI : (up >= M_PI ? up - M_PI : up);
  if (std::abs(skew) >= p.min_skew) d.heading = skew > 0 ? up : (up > 0 ? up - M_PI : up + M_PI);
}

// The detection itself, on the whole of `bgr`.
std::optional<VehicleDetection> detectIn(const cv::Mat& bgr, const VehicleDetectorParams& p) {
  cv::Mat hsv, marker, mask;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, p.hsv_lower, p.hsv_upper, marker);
  if (p.dilation_px > 1)  // into its own buffer: the marker's own pixels give its orientation
    cv::dilate(marker, mask, cv::getStructuringElement(cv::MORPH_RECT, {p.dilation_px, p.dilation_px}));
  else
    mask = marker.clone();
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
  VehicleDetection d{{m.m10 / m.m00, m.m01 / m.m00}, best_area, cv::boundingRect(*best)};
  // the marker's own pixels inside the blob (another marker's beside it left out)
  cv::Mat blob = cv::Mat::zeros(d.box.size(), CV_8UC1);
  cv::drawContours(blob, std::vector<std::vector<cv::Point>>{*best}, 0, 255, cv::FILLED, cv::LINE_8,
                   cv::noArray(), 0, -d.box.tl());
  orient(marker(d.box) & blob, p, d);
  return d;
}

constexpr int kCoarse = 4;            // the coarse search's reduction
constexpr int kCoarseMinSide = 256;   // smaller images are searched at full resolution

}  // namespace

std::optional<VehicleDetection> detectVehicle(const cv::Mat& bgr, const VehicleDetectorParams& p) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("detectVehicle: expected a non-empty 8-bit BGR image (CV_8UC3)");
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(p.hsv_lower[i]) || !std::isfinite(p.hsv_upper[i]))
      throw std::invalid_argument("detectVehicle: HSV bounds must be finite numbers");
  if (std::min(bgr.cols, bgr.rows) < kCoarseMinSide) return detectIn(bgr, p);
  // Coarse to fine: the marker is found on a copy kCoarse times smaller (on a 1920 x 1080 frame
  // the full-resolution HSV conversion and dilation cost as much as the canopy extraction), then
  // measured at full resolution in a window around it, so that the pixel is the full search's.
  // A marker too small to survive the reduction is looked for at full resolution.
  cv::Mat small;
  // nearest: every kCoarse-th pixel, its own colour (a blend of marker and ground is neither)
  cv::resize(bgr, small, cv::Size(), 1.0 / kCoarse, 1.0 / kCoarse, cv::INTER_NEAREST);
  VehicleDetectorParams coarse = p;
  coarse.dilation_px = std::max(1, p.dilation_px / kCoarse);
  coarse.min_area_px = p.min_area_px / (kCoarse * kCoarse);
  const auto found = detectIn(small, coarse);
  if (!found) return detectIn(bgr, p);
  const int pad = p.dilation_px + 2 * kCoarse;
  const cv::Rect box = found->box;
  const cv::Rect window = cv::Rect(box.x * kCoarse - pad, box.y * kCoarse - pad, box.width * kCoarse + 2 * pad,
                                   box.height * kCoarse + 2 * pad) & cv::Rect(0, 0, bgr.cols, bgr.rows);
  auto fine = detectIn(bgr(window), p);
  if (!fine) return detectIn(bgr, p);
  fine->pixel += cv::Point2d(window.tl());
  fine->box += window.tl();
  return fine;
}

}  // namespace canopy_mcl
