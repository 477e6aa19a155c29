// Scale calibration: metres per pixel of an orchard image from its canopy centroids and the
// orchard's measured row and tree spacing (the paper: the mean of the two ratios).
#pragma once

#include <opencv2/core.hpp>

#include <vector>

namespace canopy_mcl {

struct ScaleEstimate {
  double metres_per_pixel = 0;
  double tree_spacing_px = 0;   // median distance to the next tree in the same row
  double row_spacing_px = 0;    // median distance between neighbouring rows
  double row_direction = 0;     // rad, image frame (x right, y down), in [0, pi)
};

// centroids: canopy centroids in pixels (one per tree; merged canopies bias the estimate).
// Throws std::invalid_argument with fewer than 6 centroids, non-positive spacings, or when no
// row structure is found.
ScaleEstimate estimateScale(const std::vector<cv::Point2d>& centroids, double row_spacing_m,
                            double tree_spacing_m);

}  // namespace canopy_mcl
