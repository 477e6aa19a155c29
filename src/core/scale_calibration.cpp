#include "canopy_mcl/scale_calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace canopy_mcl {

namespace {
double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}
}  // namespace

ScaleEstimate estimateScale(const std::vector<cv::Point2d>& c, double row_m, double tree_m) {
  if (c.size() < 6)
    throw std::invalid_argument("estimateScale: need at least 6 canopy centroids, got " +
                                std::to_string(c.size()));
  if (!(row_m > 0) || !(tree_m > 0) || !std::isfinite(row_m) || !std::isfinite(tree_m))
    throw std::invalid_argument("estimateScale: row and tree spacing must be positive");

  // Trees are closer along a row than across rows: nearest-neighbour vectors give the row
  // direction (doubled-angle average, so opposite vectors agree) and the tree spacing.
  const size_t n = c.size();
  std::vector<double> nn_dist(n);
  double sx = 0, sy = 0;
  for (size_t i = 0; i < n; ++i) {
    double best = std::numeric_limits<double>::infinity();
    cv::Point2d best_v;
    for (size_t j = 0; j < n; ++j) {
      if (i == j) continue;
      const cv::Point2d d = c[j] - c[i];
      const double dist = std::hypot(d.x, d.y);
      if (dist > 0 && dist < best) best = dist, best_v = d;
    }
    nn_dist[i] = best;
    const double a = std::atan2(best_v.y, best_v.x);
    sx += std::cos(2 * a), sy += std::sin(2 * a);
  }
  ScaleEstimate e;
  e.row_direction = std::fmod(std::atan2(sy, sx) / 2 + M_PI, M_PI);
  const cv::Point2d along(std::cos(e.row_direction), std::sin(e.row_direction));
  const cv::Point2d across(-along.y, along.x);
  e.tree_spacing_px = median(nn_dist);

  // Row spacing: for each tree, the nearest tree whose offset is mostly across the rows.
  std::vector<double> across_dist;
  for (size_t i = 0; i < n; ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < n; ++j) {
      const cv::Point2d d = c[j] - c[i];
      const double u = d.dot(along), v = d.dot(across);
      if (std::abs(v) > 0.5 * e.tree_spacing_px && std::abs(u) < 0.5 * e.tree_spacing_px)
        best = std::min(best, std::abs(v));
    }
    if (std::isfinite(best)) across_dist.push_back(best);
  }
  if (across_dist.size() < 3)
    throw std::invalid_argument("estimateScale: found no neighbouring rows in the centroids");
  e.row_spacing_px = median(across_dist);
  e.metres_per_pixel = 0.5 * (row_m / e.row_spacing_px + tree_m / e.tree_spacing_px);
  return e;
}

}  // namespace canopy_mcl
