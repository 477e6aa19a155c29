#include "canopy_mcl/likelihood_field.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>
#include <string>

namespace canopy_mcl {

// validate(LikelihoodFieldParams): localizer_params.cpp, from the parameter table.

ScanBeams selectBeams(const std::vector<float>& ranges, float angle_min, float angle_increment,
                      float range_max, int max_beams) {
  ScanBeams out;
  out.total = static_cast<int>(ranges.size());
  out.range_max = range_max;
  if (ranges.empty()) return out;
  const int n = out.total;
  const double step = max_beams > 1 && n > 1 ? static_cast<double>(n - 1) / (max_beams - 1) : 1.0;
  const double stride = std::max(1.0, step);
  for (double k = 0; k < n; k += stride) {
    const int i = static_cast<int>(k);
    const float r = ranges[i];
    if (!std::isfinite(r) || r >= range_max || r <= 0) continue;
    const double a = angle_min + i * angle_increment;
    out.cos.push_back(static_cast<float>(std::cos(a)));
    out.sin.push_back(static_cast<float>(std::sin(a)));
    out.range.push_back(r);
    out.end_x.push_back(static_cast<float>(r * std::cos(a)));
    out.end_y.push_back(static_cast<float>(r * std::sin(a)));
  }
  return out;
}

LikelihoodField::LikelihoodField(const CanopyMap& map, const LikelihoodFieldParams& params)
    : params_(params) {
  validate(params_);
  if (map.image.empty() || !(map.resolution > 0))
    throw std::invalid_argument("LikelihoodField: empty map or non-positive resolution");
  width_ = map.width();
  height_ = map.height();
  resolution_ = map.resolution;
  origin_x_ = map.origin_x;
  origin_y_ = map.origin_y;
  cv::Mat not_outline = map.image != kMapOutline, dist_px;
  if (cv::countNonZero(not_outline) == static_cast<int>(not_outline.total()))
    throw std::invalid_argument("LikelihoodField: the map has no occupied cell (no canopy outline)");
  cv::distanceTransform(not_outline, dist_px, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  const double k = 1.0 / (2 * params_.sigma_hit * params_.sigma_hit);
  step_ = params_.max_dist / 255.0;
  for (int q = 0; q < 256; ++q) {
    const double m = q * step_;
    hit_of_q_[q] = static_cast<float>(params_.z_hit * std::exp(-m * m * k));
  }
  dist_q_.resize(static_cast<size_t>(width_) * height_);
  const double per_step = resolution_ / step_;
  for (int row = 0; row < height_; ++row) {
    const float* d = dist_px.ptr<float>(height_ - 1 - row);  // y up
    uint8_t* out = &dist_q_[static_cast<size_t>(row) * width_];
    for (int col = 0; col < width_; ++col)
      out[col] = static_cast<uint8_t>(std::min(255.0, std::round(d[col] * per_step)));
  }
}

double LikelihoodField::distance(double x, double y) const {
  const int col = static_cast<int>(std::floor((x - origin_x_) / resolution_));
  const int row = static_cast<int>(std::floor((y - origin_y_) / resolution_));
  if (col < 0 || row < 0 || col >= width_ || row >= height_) return params_.max_dist;
  return dist_q_[static_cast<size_t>(row) * width_ + col] * step_;
}

template <class F>
void LikelihoodField::forEachEndStep(const mrpt::math::TPose2D& pose, const ScanBeams& beams, F f) const {
  // In cell units, relative to the map's origin: cell = floor(origin-relative end point / res).
  const float inv_res = static_cast<float>(1.0 / resolution_);
  float c, s;  // float is enough here (the beam ends are floats) and twice as fast as double
  ::sincosf(static_cast<float>(pose.phi), &s, &c);
  c *= inv_res, s *= inv_res;
  const float px = static_cast<float>((pose.x - origin_x_) / resolution_);
  const float py = static_cast<float>((pose.y - origin_y_) / resolution_);
  const float w = static_cast<float>(width_), h = static_cast<float>(height_);
  const float* ex = beams.end_x.data();
  const float* ey = beams.end_y.data();
  for (int i = 0, n = beams.size(); i < n; ++i) {
    const float fc = px + c * ex[i] - s * ey[i];
    const float fr = py + s * ex[i] + c * ey[i];
    uint8_t q = kOutside;
    if (fc >= 0 && fr >= 0 && fc < w && fr < h)
      q = dist_q_[static_cast<size_t>(static_cast<int>(fr)) * width_ + static_cast<int>(fc)];
    f(i, q);
  }
}

double LikelihoodField::weight(const mrpt::math::TPose2D& pose, const ScanBeams& beams) const {
  const float rand = static_cast<float>(params_.z_rand / beams.range_max);
  float sum = 0;
  forEachEndStep(pose, beams, [&](int, uint8_t q) {
    const float pz = hit_of_q_[q] + rand;
    sum += pz * pz * pz;
  });
  return 1.0 + sum;
}

void LikelihoodField::addAgreement(const mrpt::math::TPose2D& pose, const ScanBeams& beams, double within,
                                   double w, double* agree) const {
  const double steps = within / step_;  // the field's steps below `within` (beyond the map: 255)
  const int limit = steps >= 255 ? 255 : static_cast<int>(std::ceil(steps));
  forEachEndStep(pose, beams, [&](int i, uint8_t q) {
    if (q < limit) agree[i] += w;
  });
}

ScanBeams subsetOf(const ScanBeams& beams, const std::vector<int>& keep) {
  ScanBeams out;
  out.total = beams.total, out.range_max = beams.range_max;
  for (int k : keep) {
    out.cos.push_back(beams.cos[k]), out.sin.push_back(beams.sin[k]), out.range.push_back(beams.range[k]);
    out.end_x.push_back(beams.end_x[k]), out.end_y.push_back(beams.end_y[k]);
  }
  return out;
}

}  // namespace canopy_mcl
