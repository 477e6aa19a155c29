#include "canopy_mcl/canopy_extractor.h"

#include <opencv2/imgproc.hpp>

#include <stdexcept>
#include <string>

namespace canopy_mcl {

CanopyExtraction extractCanopies(const cv::Mat& bgr, double metres_per_pixel,
                                 const CanopyExtractorParams& params) {
  if (bgr.empty()) throw std::invalid_argument("extractCanopies: empty image");
  if (bgr.type() != CV_8UC3)
    throw std::invalid_argument("extractCanopies: expected an 8-bit BGR image (CV_8UC3), got type " +
                                std::to_string(bgr.type()));
  if (!(metres_per_pixel > 0.0))
    throw std::invalid_argument("extractCanopies: metres per pixel must be positive, got " +
                                std::to_string(metres_per_pixel));

  cv::Mat hsv, green;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, params.band.lower, params.band.upper, green);

  // The original filled every contour above the threshold (RETR_LIST), holes included; a hole
  // lies inside its outer contour, so filling the outer contours alone gives the same mask and
  // one contour per canopy.
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(green, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);

  const double px_area = metres_per_pixel * metres_per_pixel;
  const double min_area_px = params.min_canopy_area_m2 / px_area;
  CanopyExtraction out;
  out.mask = cv::Mat::zeros(bgr.size(), CV_8UC1);
  std::vector<std::vector<cv::Point>> kept;
  for (auto& c : contours) {
    const double area_px = cv::contourArea(c);
    if (area_px <= min_area_px) continue;
    const cv::Moments m = cv::moments(c);
    Canopy canopy;
    canopy.area_m2 = area_px * px_area;
    canopy.centroid_px = {m.m10 / m.m00, m.m01 / m.m00};
    canopy.contour = c;
    out.canopies.push_back(std::move(canopy));
    kept.push_back(std::move(c));
  }
  cv::drawContours(out.mask, kept, -1, cv::Scalar(255), cv::FILLED);
  return out;
}

}  // namespace canopy_mcl
