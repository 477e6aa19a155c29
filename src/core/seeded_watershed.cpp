#include "canopy_mcl/seeded_watershed.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace canopy_mcl {

cv::Mat seededWatershed(const cv::Mat& relief, const cv::Mat& seeds, const cv::Mat& allowed,
                        double max_distance) {
  if (relief.type() != CV_32FC1 || seeds.type() != CV_32SC1 || allowed.type() != CV_8UC1)
    throw std::invalid_argument("seededWatershed: expected a CV_32F relief, CV_32S seeds and a CV_8U allowed mask");
  if (relief.size() != seeds.size() || relief.size() != allowed.size())
    throw std::invalid_argument("seededWatershed: relief, seeds and allowed mask differ in size");
  const int w = relief.cols, h = relief.rows;
  cv::Mat labels = cv::Mat::zeros(relief.size(), CV_32SC1);
  if (w == 0 || h == 0) return labels;

  // Levels: the relief quantised between its extremes over the allowed pixels; -1 = not allowed.
  double lo_d, hi_d;
  cv::minMaxLoc(relief, &lo_d, &hi_d, nullptr, nullptr, allowed);
  if (!std::isfinite(lo_d) || !std::isfinite(hi_d) || cv::countNonZero(allowed) == 0) return labels;
  constexpr int kLevels = 1024;
  const double scale = hi_d > lo_d ? (kLevels - 1) / (hi_d - lo_d) : 0.0;
  cv::Mat level;
  relief.convertTo(level, CV_32S, scale, -lo_d * scale);  // rounds, saturates
  level = cv::max(cv::min(level, kLevels - 1), 0);
  level.setTo(-1, allowed == 0);

  // Hierarchical queue: a FIFO per level, as linked lists through one array (no allocation
  // while flooding). A pixel is queued once, when a neighbour (or its seed) first labels it.
  const int n = w * h;
  std::vector<int> next(n, -1), head(kLevels, -1), tail(kLevels, -1);
  auto push = [&](int l, int i) {
    if (tail[l] < 0) head[l] = i; else next[tail[l]] = i;
    tail[l] = i;
  };
  int32_t* lab = labels.ptr<int32_t>();
  const int32_t* lev = level.ptr<int32_t>();
  const int32_t* seed = seeds.ptr<int32_t>();
  int max_label = 0;
  for (int i = 0; i < n; ++i)
    if (seed[i] > 0 && lev[i] >= 0) {
      lab[i] = seed[i];
      push(lev[i], i);
      max_label = std::max(max_label, seed[i]);
    }
  // Seed centroids, for max_distance.
  std::vector<double> cx(max_label + 1, 0.0), cy(max_label + 1, 0.0), count(max_label + 1, 0.0);
  if (max_distance > 0) {
    for (int i = 0; i < n; ++i)
      if (lab[i]) cx[lab[i]] += i % w, cy[lab[i]] += i / w, count[lab[i]] += 1;
    for (int l = 1; l <= max_label; ++l)
      if (count[l] > 0) cx[l] /= count[l], cy[l] /= count[l];
  }
  const double reach2 = max_distance > 0 ? max_distance * max_distance : std::numeric_limits<double>::infinity();
  const int offsets[8] = {-1, 1, -w, w, -w - 1, -w + 1, w - 1, w + 1};
  for (int current = 0; current < kLevels; ++current) {
    // The level's queue can grow while it is drained (a neighbour at or below this level).
    while (head[current] >= 0) {
      const int i = head[current];
      head[current] = next[i];
      if (head[current] < 0) tail[current] = -1;
      const int x = i % w, y = i / w;
      const bool inner = x > 0 && y > 0 && x + 1 < w && y + 1 < h;
      for (int k = 0; k < 8; ++k) {
        int j;
        if (inner) {
          j = i + offsets[k];
        } else {
          const int dx[8] = {-1, 1, 0, 0, -1, 1, -1, 1}, dy[8] = {0, 0, -1, 1, -1, -1, 1, 1};
          const int nx = x + dx[k], ny = y + dy[k];
          if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
          j = ny * w + nx;
        }
        if (lab[j] || lev[j] < 0) continue;
        if (max_distance > 0) {
          const double ddx = j % w - cx[lab[i]], ddy = j / w - cy[lab[i]];
          if (ddx * ddx + ddy * ddy > reach2) continue;
        }
        lab[j] = lab[i];
        push(std::max(current, static_cast<int>(lev[j])), j);
      }
    }
  }
  return labels;
}

void cutBetweenLabels(cv::Mat& labels) {
  if (labels.type() != CV_32SC1) throw std::invalid_argument("cutBetweenLabels: expected CV_32S labels");
  const int w = labels.cols, h = labels.rows;
  // Decide on the original labels, then clear: clearing while scanning would hide later pairs.
  std::vector<int> cut;
  for (int y = 0; y < h; ++y) {
    const int32_t* row = labels.ptr<int32_t>(y);
    const int32_t* below = y + 1 < h ? labels.ptr<int32_t>(y + 1) : nullptr;
    for (int x = 0; x < w; ++x) {
      const int32_t l = row[x];
      if (!l) continue;
      auto differs = [l](int32_t m) { return m && m != l; };
      bool c = x + 1 < w && differs(row[x + 1]);
      if (!c && below)
        c = differs(below[x]) || (x > 0 && differs(below[x - 1])) || (x + 1 < w && differs(below[x + 1]));
      if (c) cut.push_back(y * w + x);
    }
  }
  int32_t* p = labels.ptr<int32_t>();
  for (int i : cut) p[i] = 0;
}

}  // namespace canopy_mcl
