// Canopy extraction from a top-view image (paper Algorithm 1, and an adaptive mode for real
// imagery).
//
// paper: BGR -> HSV -> inRange(green band) -> border following (cv::findContours, Suzuki-Abe)
//        -> drop contours whose area is at or below a threshold -> fill the rest.
// auto (default): vegetation inside the image's valid area (the paper's band where it separates
//        canopies from the ground, else Otsu's threshold on a vegetation index), then one crown
//        per tree: a seeded watershed at the crown size read off the image splits touching
//        crowns (crown_segmentation.h). Each canopy of the result is one tree.
// Areas and lengths are given in metres so one setting serves every altitude.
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

// Auto mode's soil-hue rule (below): decided by the image (auto), or set. A map's decision
// carried to the tracking images keeps both extractions alike: the soil's colour is the
// orchard's, while a flight's light moves an image's saturation across the threshold.
enum class SoilHueRule { kAuto, kOn, kOff };

// "auto", "on" or "off"; throws std::invalid_argument naming the bad value otherwise.
SoilHueRule parseSoilHueRule(const std::string& name);
const char* toString(SoilHueRule rule);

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
  // auto mode (crown_segmentation.h): lengths in metres, sizes in crown radii (the typical
  // radius is read off the image, not set):
  double working_resolution_m = 0.13;  // every image is segmented at about this scale (crowns
                                       // are metres wide): finer ones averaged down by whole
                                       // blocks, coarser ones brought up; trees at their pixels
  double chroma_guide_px = 3;          // where a working pixel spans at most two image pixels,
  double chroma_guide_eps = 400;       // the colour is refitted to the luminance over this radius
                                       // (a guided filter of this eps, (0-255)^2): JPEG keeps the
                                       // luminance's edges but blurs and blocks the colour, which
                                       // the index is made of; 0: off
  double vegetation_red_weight = 1.5;  // vegetation index: green - this * red
  double blur_m = 0.23;                // the index's blur (sigma) before Otsu's threshold
  double soil_hue_max = 20;            // not vegetation whatever the index: a red-orange-brown hue
                                       // (OpenCV H below this, or above the band's) with...
  double hue_min_saturation = 40;      // ... saturation at least this (0-255) (shadows on soil)...
  double hue_min_value = 40;           // ... on pixels at least this bright (0-255): a dark
                                       // pixel's hue is noise; and only in a colourful image:
  double hue_colourful_saturation = 60;  // median saturation of the valid area at least this
  SoilHueRule soil_hue = SoilHueRule::kAuto;  // ... when auto; on or off: whatever the image
  double opening_m = 0.6;              // opening diameter: speckle and thin bridges go
  double radius_percentile = 0.9;      // crown radius: this percentile of the distance-transform
                                       // maxima of the foreground
  double seed_blur = 0.5;              // relief: difference of Gaussians of sigma this many radii
  double shape_weight = 1.0;           // ... minus the distance to the background, this much per
                                       // radius, against the index in units of its spread
  double seed_separation = 0.8;        // seeds: the relief's minima, one within this many radii
  double seed_depth_fraction = 0.0;    // ... at least this fraction of the median seed's depth
  double crown_reach = 1.0;            // a tree's crown ends this many radii from its seed (the
                                       // radius is a large crown's: farther is shadow or grass)
  double position_reach = 1.3;         // where a tree stands: the centroid of its crown grown
                                       // this far, lobes and all (the trunk reference's trunks)
  double noise_area_m2 = 0.5;          // crowns under this are noise...
  double min_area_fraction = 0.03;     // ... and under this fraction of the median crown
  double canopy_area_fraction = 0.15;  // the canopy area (maps, scans) holds the crowns of at
                                       // least this fraction of the median: a smaller one is a
                                       // tree, but each flight's light draws it differently
  double shade_fraction = 0.15;        // a tree shows its own shade: its darkest tenth below
                                       // this fraction of the way from the trees' median
                                       // luminance to the ground's (grass is evenly lit); 0: off
  double border_fraction = 0.5;        // at the valid area's edge, under this fraction of the
                                       // median crown: the next parcel's trees, not counted
                                       // but canopy (a crown whose centre is inside shows half)
  // paper mode: split touching crowns (seeds at the distance transform's maxima, one per crown
  // of about the median canopy's size). Off by default: the paper maps merged crowns as one
  // contour. Auto mode always splits them.
  bool separate_touching = false;
};

struct DetectedCanopy {
  std::vector<cv::Point> contour;  // image pixels
  double area_m2 = 0.0;
  cv::Point2d centroid_px;         // image pixels (x right, y down): of `contour`
  cv::Point2d position_px;         // image pixels: where the tree stands (auto mode: the centroid
                                   // of its whole crown, CrownSegmentation::positions; paper
                                   // mode: centroid_px)
};

struct CanopyExtraction {
  cv::Mat mask;                    // CV_8UC1, 255 = canopy area, holes filled (maps, scans)
  std::vector<DetectedCanopy> canopies;  // auto mode: one per tree, its crown; paper mode: one
                                         // per outer contour of the mask
  cv::Mat trees;                   // CV_8UC1, 255 = the canopies' crowns filled, one 8-connected
                                   // component each (for counting trees)
  cv::Mat valid;                   // CV_8UC1, 255 = the image's valid area (found at the working
                                   // resolution, and the given mask)
  double valid_area_m2 = 0.0;      // the image's valid area
  double min_area_used_m2 = 0.0;   // the area threshold applied
  // What auto mode found (for logs and diagnosis); paper mode leaves the defaults.
  double vegetation_threshold = 0;  // Otsu's threshold on green - k * red
  double crown_radius_m = 0.0;      // the typical crown radius
  bool soil_hue_used = false;       // whether the soil-hue rule was applied
};

// Extracts canopies from a BGR (CV_8UC3) image whose scale is metres_per_pixel. `valid`
// (optional, CV_8UC1, non-zero = valid) marks the area the image really covers, e.g. from an
// alpha band or a GeoTIFF nodata value; no-data fill (white or black borders) is found in any
// case (valid_area.h). Nothing outside the valid area is canopy, and thresholds are computed
// inside it. An image without canopies gives an empty result. Throws std::invalid_argument,
// with a message naming the problem, on an empty or non-BGR image, a non-positive or NaN scale,
// a mask of another size, or NaN parameters.
CanopyExtraction extractCanopies(const cv::Mat& bgr, double metres_per_pixel,
                                 const CanopyExtractorParams& params = {},
                                 const cv::Mat& valid = cv::Mat());

// A scan's margin beyond its range: crowns cut by the window's edge lie this far past the
// scan's reach, whatever the window's edge does to their outline there.
inline constexpr double kScanWindowMarginM = 1.0;

// The square window of a frame that a scan from `origin_px` reaching `reach_px` sees, widened to
// whole blocks of a `grid` x `grid` grid from the frame's corner and clipped to the frame (empty
// when the origin is outside it).
cv::Rect scanWindow(cv::Size frame, cv::Point2d origin_px, double reach_px, int grid = 1);

// The live path's extraction (VirtualScanNodelet): extractCanopies on scanWindow only, the
// result in the frame's pixels (masks zero outside the window; valid_area_m2 of the window).
// The auto mode's thresholds and crown size are then the window's, read off the ground the
// scan covers. A 6.5 m scan at 0.0157 m/px covers a 955 px square: half of a 1920 x 1080 frame.
CanopyExtraction extractCanopiesAround(const cv::Mat& bgr, cv::Point2d origin_px, double reach_px,
                                       double metres_per_pixel, const CanopyExtractorParams& params = {});

}  // namespace canopy_mcl
