// Canopy extraction from a top-view image (paper Algorithm 1).
//
// BGR image -> HSV -> inRange(band) -> border following (cv::findContours, Suzuki-Abe) -> drop
// contours whose area is below a threshold -> fill the rest. The area threshold is given in
// square metres so one setting serves every altitude.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

namespace canopy_mcl {

// The paper's constants (reference section 1).
inline constexpr double kPaperMetresPerPixel = 0.026;  // its 80 m snapshots
inline constexpr double kPaperMinAreaPixels = 8000.0;  // at kPaperMetresPerPixel
inline constexpr double kPaperMinAreaM2 =
    kPaperMinAreaPixels * kPaperMetresPerPixel * kPaperMetresPerPixel;  // ~5.41 m^2

struct HsvBand {
  // OpenCV units: H 0-180, S and V 0-255. Default: the paper's green band.
  cv::Scalar lower{25, 13, 0};
  cv::Scalar upper{105, 255, 255};
};

struct CanopyExtractorParams {
  HsvBand band;
  double min_canopy_area_m2 = kPaperMinAreaM2;  // contours with area <= this are dropped
};

struct Canopy {
  std::vector<cv::Point> contour;  // image pixels
  double area_m2 = 0.0;
  cv::Point2d centroid_px;         // image pixels (x right, y down)
};

struct CanopyExtraction {
  cv::Mat mask;                    // CV_8UC1, 255 = canopy, holes filled
  std::vector<Canopy> canopies;
};

// Extracts canopies from a BGR (CV_8UC3) image whose scale is metres_per_pixel.
// Throws std::invalid_argument on an empty or non-BGR image or a non-positive scale.
CanopyExtraction extractCanopies(const cv::Mat& bgr, double metres_per_pixel,
                                 const CanopyExtractorParams& params = {});

}  // namespace canopy_mcl
