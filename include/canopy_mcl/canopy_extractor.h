// Canopy extraction from a top-view image (paper Algorithm 1, and an adaptive variant).
//
// paper: BGR -> HSV -> inRange(green band) -> border following (cv::findContours, Suzuki-Abe)
//        -> drop contours whose area is at or below a threshold -> fill the rest.
// auto (default): the same green band, opened a little; if it separates into canopies, keep
//        them. If instead it joins nearly everything into one region (the ground is green too:
//        grass cover, or a beige soil inside the band), canopies are the dark part of the image:
//        Otsu's threshold on blurred luminance over the valid pixels (no-data white or black
//        excluded). Then the area threshold adapts to the image: a fraction of the median
//        candidate area.
// Areas are given in square metres so one setting serves every altitude.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace canopy_mcl {

// The paper's constants (reference section 1).
inline constexpr double kPaperMetresPerPixel = 0.026;  // its 80 m snapshots
inline constexpr double kPaperMinAreaPixels = 8000.0;  // at kPaperMetresPerPixel
inline constexpr double kPaperMinAreaM2 =
    kPaperMinAreaPixels * kPaperMetresPerPixel * kPaperMetresPerPixel;  // ~5.41 m^2

enum class ExtractionMode { kPaper, kAuto };

// "paper" or "auto"; throws std::invalid_argument naming the bad value otherwise.
ExtractionMode parseExtractionMode(const std::string& name);
const char* toString(ExtractionMode mode);

struct HsvBand {
  // OpenCV units: H 0-180, S and V 0-255. Default: the paper's green band.
  cv::Scalar lower{25, 13, 0};
  cv::Scalar upper{105, 255, 255};
};

struct CanopyExtractorParams {
  ExtractionMode mode = ExtractionMode::kAuto;
  HsvBand band;
  // paper mode: contours with area <= this are dropped (the paper's 8000 px at 0.026 m/px).
  double min_canopy_area_m2 = kPaperMinAreaM2;
  // auto mode:
  double opening_m = 0.2;              // opening diameter, removes speckle and thin bridges
  double blur_m = 0.23;                // luminance blur (sigma) before Otsu
  double joined_fraction = 0.5;        // band "joins everything" when its largest region holds
                                       // more than this fraction of the band's pixels
  double joined_image_fraction = 0.2;  // ... and more than this fraction of the image
  double noise_area_m2 = 0.5;          // candidates below this are noise (not in the median)
  double min_area_fraction = 0.1;      // canopies must exceed this fraction of the median area
  // Both modes: split touching crowns (watershed on the distance to the background, one seed
  // per crown of about the median canopy's size). Off by default: the paper maps merged crowns
  // as one contour; on for counting trees in dense groves.
  bool separate_touching = false;
};

struct DetectedCanopy {
  std::vector<cv::Point> contour;  // image pixels
  double area_m2 = 0.0;
  cv::Point2d centroid_px;         // image pixels (x right, y down)
};

struct CanopyExtraction {
  cv::Mat mask;                    // CV_8UC1, 255 = canopy, holes filled
  std::vector<DetectedCanopy> canopies;
  // What auto mode decided (for logs and diagnosis); paper mode leaves the defaults.
  bool used_luminance = false;     // the band joined everything; luminance split used instead
  double luminance_threshold = -1; // Otsu's threshold when used
  double min_area_used_m2 = 0.0;   // the area threshold applied
};

// Extracts canopies from a BGR (CV_8UC3) image whose scale is metres_per_pixel. An image without
// canopies gives an empty result. Throws std::invalid_argument, with a message naming the
// problem, on an empty or non-BGR image, a non-positive or NaN scale, or NaN parameters.
CanopyExtraction extractCanopies(const cv::Mat& bgr, double metres_per_pixel,
                                 const CanopyExtractorParams& params = {});

}  // namespace canopy_mcl
