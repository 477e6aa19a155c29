// Auto-mode canopy extraction: vegetation foreground, the typical crown size read off it, one
// seed per crown, and a seeded watershed that splits touching crowns into trees.
//
// Every setting is in metres or relative to the crown size found in the image, so one default
// serves every image: the crown radius is not a parameter but the 90th percentile of the
// foreground's distance-transform maxima (the half-width of crowns and of merged rows alike).
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "canopy_mcl/canopy_extractor.h"

namespace canopy_mcl {

// A point in pixels of an image resampled by (kx, ky), in pixels of the original: pixel
// centres onto pixel centres (cv::resize's convention; a pixel's centre is at its index).
inline cv::Point2d centreAligned(const cv::Point2d& p, double kx, double ky) {
  return {(p.x + 0.5) * kx - 0.5, (p.y + 0.5) * ky - 0.5};
}

struct CrownSegmentation {
  cv::Mat labels;            // CV_32SC1 at `scale`: 0 = no tree, 1..crowns the
                             // trees' crowns, no two 8-adjacent
  cv::Mat canopy;            // CV_8UC1 at `scale`, 255 = canopy area: the
                             // vegetation regions that hold a tree, whole (what maps show)
  cv::Mat valid;             // CV_8UC1 at `scale`, 255 = valid area
  std::vector<cv::Point2d> positions;  // [1..crowns], at `scale`: where each tree stands, the
                                       // centroid of its crown grown to position_reach radii
                                       // ((-1, -1) if it has no pixels there; [0] unused)
  int crowns = 0;
  double scale = 1.0;        // pixels of labels, canopy and valid per image pixel: 1 / an
                             // integer (a finer image), or 1 (a coarser one: segmented above
                             // its resolution and brought back to it)
  double threshold = 0;      // Otsu's threshold on the vegetation index (green - k * red)
  double median_saturation = 0;  // of the valid area (0-255): decides whether hue is used
  bool soil_hue_used = false;    // whether the soil-hue rule was applied
  double crown_radius_m = 0; // the typical crown radius found
  double min_area_m2 = 0;    // crowns smaller than this were dropped
};

// bgr: CV_8UC3; known_valid: empty (all valid) or CV_8UC1 of the same size, non-zero = valid: the
// valid area, no-data fill already left out (extractCanopies finds it with validArea at the
// image's own pixels). Parameters and mask already checked by extractCanopies.
CrownSegmentation segmentCrowns(const cv::Mat& bgr, const cv::Mat& known_valid, double metres_per_pixel,
                                const CanopyExtractorParams& params);

// The working resolution's downsampling factor for an image of this scale: the integer nearest
// working_resolution_m / metres_per_pixel, at least 1 (integer factors keep INTER_AREA fast).
int workingFactor(double metres_per_pixel, double working_resolution_m);

// The image (and the known valid mask, if any) at 1 / factor: whole blocks of factor x factor
// pixels (the last factor - 1 rows and columns at most are left out), the image by
// `interpolation` (INTER_AREA, or INTER_NEAREST where only the area counts), the mask by
// nearest. factor 1 returns them as they are.
void downsampleBlocks(const cv::Mat& bgr, const cv::Mat& known, int factor, int interpolation,
                      cv::Mat& small_bgr, cv::Mat& small_known);

// A Gaussian blur, by three box filters (cost independent of sigma) where sigma is large.
void smooth(const cv::Mat& src, cv::Mat& dst, double sigma);

}  // namespace canopy_mcl
