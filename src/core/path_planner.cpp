#include "canopy_mcl/path_planner.h"

#include "canopy_mcl/valid_area.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <queue>
#include <stdexcept>
#include <string>

namespace canopy_mcl {

cv::Mat traversalCost(const cv::Mat& mask, double metres_per_pixel, const TraversalCostParams& p,
                      const cv::Mat& valid) {
  checkMaskArguments("traversalCost", mask, valid, metres_per_pixel);
  if (!(p.clearance_m > 0) || !(p.near_cost >= 0) ||
      !(p.canopy_cost >= 1) || !(p.max_depth_m >= 0))
    throw std::invalid_argument("traversalCost: resolution and clearance must be > 0, costs >= 0 "
                                "(canopy_cost >= 1), max_depth_m >= 0");
  cv::Mat canopy = mask != 0, outside, inside;
  // No-data is kept clear of as a canopy is, and never entered.
  const cv::Mat no_data = valid.empty() ? cv::Mat::zeros(mask.size(), CV_8UC1) : cv::Mat(valid == 0);
  cv::distanceTransform(~(canopy | no_data), outside, cv::DIST_L2, cv::DIST_MASK_PRECISE);  // to the nearest canopy
  cv::distanceTransform(canopy, inside, cv::DIST_L2, cv::DIST_MASK_PRECISE);    // to the nearest gap
  const float clearance_px = static_cast<float>(p.clearance_m / metres_per_pixel);
  const float depth_px = static_cast<float>(p.max_depth_m / metres_per_pixel);
  cv::Mat cost(mask.size(), CV_32F);
  for (int y = 0; y < mask.rows; ++y) {
    const float* o = outside.ptr<float>(y);
    const float* i = inside.ptr<float>(y);
    const uint8_t* c = canopy.ptr<uint8_t>(y);
    const uint8_t* nd = no_data.ptr<uint8_t>(y);
    float* out = cost.ptr<float>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (nd[x]) {
        out[x] = std::numeric_limits<float>::infinity();
      } else if (c[x]) {
        out[x] = i[x] > depth_px ? std::numeric_limits<float>::infinity() : static_cast<float>(p.canopy_cost);
      } else {
        const float closeness = std::max(0.0f, 1.0f - o[x] / clearance_px);
        out[x] = 1.0f + static_cast<float>(p.near_cost) * closeness * closeness;
      }
    }
  }
  return cost;
}

std::vector<cv::Point> planPath(const cv::Mat& cost, cv::Point start, cv::Point goal) {
  if (cost.empty() || cost.type() != CV_32F)
    throw std::invalid_argument("planPath: the cost map must be a non-empty CV_32F image");
  const cv::Rect image(0, 0, cost.cols, cost.rows);
  for (const auto& [name, p] : {std::pair{"start", start}, std::pair{"goal", goal}}) {
    if (!image.contains(p))
      throw std::invalid_argument(std::string("planPath: the ") + name + " (" + std::to_string(p.x) + ", " +
                                  std::to_string(p.y) + ") is outside the image");
    if (!std::isfinite(cost.at<float>(p)))
      throw std::invalid_argument(std::string("planPath: the ") + name + " (" + std::to_string(p.x) + ", " +
                                  std::to_string(p.y) + ") is impassable (deep inside a canopy)");
  }
  const int w = cost.cols;
  const size_t n = static_cast<size_t>(cost.rows) * w;
  const float* c = cost.ptr<float>(0);
  std::vector<float> g(n, std::numeric_limits<float>::infinity());
  std::vector<int8_t> from(n, -1);  // index into the 8 moves of the step that reached the cell
  static const int dx[8] = {1, -1, 0, 0, 1, 1, -1, -1}, dy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  static const float len[8] = {1, 1, 1, 1, 1.41421356f, 1.41421356f, 1.41421356f, 1.41421356f};
  using Entry = std::pair<float, int32_t>;  // (f = g + h, cell)
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  // Octile distance: the shortest 8-connected path on open ground, so admissible (costs >= 1)
  // and exact there; nudged up by 1e-4 so that ties between equal-cost paths go to the one
  // nearer the goal (at most 0.01 % longer than optimal).
  auto h = [&](int x, int y) {
    const float ax = std::abs(static_cast<float>(x - goal.x)), ay = std::abs(static_cast<float>(y - goal.y));
    return 1.0001f * (std::max(ax, ay) + 0.41421356f * std::min(ax, ay));
  };
  const int32_t s = start.y * w + start.x, t = goal.y * w + goal.x;
  g[s] = 0;
  open.push({h(start.x, start.y), s});
  while (!open.empty()) {
    const auto [f, k] = open.top();
    open.pop();
    if (k == t) break;
    const int x = k % w, y = k / w;
    if (f > g[k] + h(x, y) + 1e-3f) continue;  // a stale entry
    for (int m = 0; m < 8; ++m) {
      const int nx = x + dx[m], ny = y + dy[m];
      if (nx < 0 || ny < 0 || nx >= w || ny >= cost.rows) continue;
      const int32_t j = ny * w + nx;
      if (!std::isfinite(c[j])) continue;
      const float cand = g[k] + 0.5f * (c[k] + c[j]) * len[m];
      if (cand < g[j]) {
        g[j] = cand;
        from[j] = static_cast<int8_t>(m);
        open.push({cand + h(nx, ny), j});
      }
    }
  }
  if (!std::isfinite(g[t]))
    throw std::runtime_error("planPath: no path from (" + std::to_string(start.x) + ", " + std::to_string(start.y) +
                             ") to (" + std::to_string(goal.x) + ", " + std::to_string(goal.y) +
                             "): the canopies close it off");
  std::vector<cv::Point> path;
  for (int32_t k = t; k != s; k -= dy[from[k]] * w + dx[from[k]]) path.emplace_back(k % w, k / w);
  path.push_back(start);
  std::reverse(path.begin(), path.end());
  return path;
}

}  // namespace canopy_mcl
