// Trajectory planning on the canopy image (reference section 1, Trajectories): a traversal cost
// per pixel from the canopy mask, and 8-connected A* between waypoints on it.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

namespace canopy_mcl {

struct TraversalCostParams {
  double clearance_m = 1.0;       // outside canopies, the cost rises from 1 as a path comes
                                  // closer than this to a canopy...
  double near_cost = 10.0;        // ...up to 1 + near_cost at the outline
  double canopy_cost = 50.0;      // per pixel under a canopy (the vehicle is hidden there)
  double max_depth_m = 0.6;       // deeper inside a canopy than this: impassable (the trunk)
};

// CV_32F cost per pixel, >= 1, +inf where impassable. mask: CV_8UC1, non-zero = canopy. valid
// (optional, CV_8UC1 like mask): outside the image's valid area is impassable, and kept clear of
// as a canopy is. Throws std::invalid_argument on an empty or non-8-bit mask or bad parameters.
cv::Mat traversalCost(const cv::Mat& mask, double metres_per_pixel, const TraversalCostParams& params = {},
                      const cv::Mat& valid = cv::Mat());

// The cheapest 8-connected path from start to goal (pixels, inclusive), the step cost being the
// mean of the two pixels' costs times the step length; octile-distance heuristic (admissible,
// since every cost is >= 1). Throws std::invalid_argument when an end is outside the image or
// impassable, and std::runtime_error when the goal cannot be reached.
std::vector<cv::Point> planPath(const cv::Mat& cost, cv::Point start, cv::Point goal);

}  // namespace canopy_mcl
