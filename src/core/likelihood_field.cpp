#include "canopy_mcl/likelihood_field.h"

#include "beam_sum.h"

#include <opencv2/imgproc.hpp>
#include <sys/mman.h>

#include <algorithm>

#include <cmath>
#include <stdexcept>
#include <string>

namespace canopy_mcl {

// validate(LikelihoodFieldParams): localizer_params.cpp, from the parameter table.

ScanBeams selectBeams(const std::vector<float>& ranges, float angle_min, float angle_increment,
                      float range_max, int max_beams, float range_min) {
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
    if (!std::isfinite(r) || r >= range_max || r <= 0 || r < range_min) continue;
    const double a = angle_min + i * angle_increment;
    out.cos.push_back(static_cast<float>(std::cos(a)));
    out.sin.push_back(static_cast<float>(std::sin(a)));
    out.range.push_back(r);
    out.end_x.push_back(static_cast<float>(r * std::cos(a)));
    out.end_y.push_back(static_cast<float>(r * std::sin(a)));
  }
  return out;
}

ScanBeams inRobotFrame(ScanBeams beams, const mrpt::math::TPose2D& m) {
  if (m.x == 0 && m.y == 0 && m.phi == 0) return beams;
  const double c = std::cos(m.phi), s = std::sin(m.phi);
  for (int i = 0; i < beams.size(); ++i) {
    const double ex = beams.end_x[i], ey = beams.end_y[i], bc = beams.cos[i], bs = beams.sin[i];
    beams.end_x[i] = static_cast<float>(m.x + c * ex - s * ey);
    beams.end_y[i] = static_cast<float>(m.y + s * ex + c * ey);
    beams.cos[i] = static_cast<float>(c * bc - s * bs);
    beams.sin[i] = static_cast<float>(s * bc + c * bs);
  }
  return beams;
}

LikelihoodField::LikelihoodField(const CanopyMap& map, const LikelihoodFieldParams& params)
    : params_(params) {
  validate(params_);
  if (map.image.empty() || !(map.resolution > 0))
    throw std::invalid_argument("LikelihoodField: empty map or non-positive resolution");
  width_ = map.width();
  height_ = map.height();
  resolution_ = map.resolution;
  inv_resolution_ = 1.0 / resolution_;
  origin_x_ = map.origin_x;
  origin_y_ = map.origin_y;
  cv::Mat not_outline = map.image != kMapOutline, dist_px;
  if (cv::countNonZero(not_outline) == static_cast<int>(not_outline.total()))
    throw std::invalid_argument("LikelihoodField: the map has no occupied cell (no canopy outline)");
  // The distance is to the canopy's edge, the line between its first pixel and the ground's last,
  // half a pixel from either's centre: outside, to the nearest outline; inside a canopy (its
  // outline, its interior, and the unknown beyond the valid area), the depth from the free
  // cells. A scan ray stops on that edge. amcl's distance to the nearest occupied cell is 0
  // across the whole 3 px outline: a beam could move 2 px into it for free but not 2 px out of
  // it, and with more beams on the nearer canopies the posterior leaned towards them (the CearLab
  // protocol's steady 0.06 m offset across the aisle).
  cv::distanceTransform(not_outline, dist_px, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::Mat not_free = map.image != kMapFree, depth;
  cv::distanceTransform(not_free, depth, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  depth.copyTo(dist_px, not_free);
  dist_px = cv::max(dist_px - 0.5f, 0.0f);
  step_ = params_.max_dist / 255.0;
  hitOfSteps(params_.sigma_hit, hit_of_q_);
  stride_ = width_ + 2 * kPad;
  padded_rows_ = height_ + 2 * kPad;
  const size_t bytes = static_cast<size_t>(stride_) * padded_rows_;
  constexpr size_t kHugePage = size_t{2} << 20;
  const size_t allocated = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  dist_q_.reset(static_cast<uint8_t*>(std::aligned_alloc(kHugePage, allocated)));
  if (!dist_q_) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  ::madvise(dist_q_.get(), allocated, MADV_HUGEPAGE);  // a hint: without it, 4 KiB pages
#endif
  std::fill(dist_q_.get(), dist_q_.get() + bytes, kOutside);
  const double per_step = resolution_ / step_;
  for (int row = 0; row < height_; ++row) {
    const float* d = dist_px.ptr<float>(height_ - 1 - row);  // y up
    uint8_t* out = &dist_q_[static_cast<size_t>(row + kPad) * stride_ + kPad];
    for (int col = 0; col < width_; ++col)
      out[col] = static_cast<uint8_t>(std::min(255.0, std::round(d[col] * per_step)));
  }
  markFarBlocks();
}

void LikelihoodField::markFarBlocks() {
  constexpr int kB = beam_sum::kFarBlock;
  far_stride_ = (stride_ + kB - 1) / kB;
  const int block_rows = (padded_rows_ + kB - 1) / kB;
  const size_t blocks = static_cast<size_t>(far_stride_) * block_rows;
  far_.assign(blocks / 32 + 2, 0u);  // and a word beyond the last: the gather reads whole words
  size_t far_blocks = 0;
  std::vector<uint8_t> near(far_stride_);
  for (int br = 0; br < block_rows; ++br) {
    std::fill(near.begin(), near.end(), 0);
    for (int row = br * kB; row < std::min(padded_rows_, (br + 1) * kB); ++row) {
      const uint8_t* q = &dist_q_[static_cast<size_t>(row) * stride_];
      for (int col = 0; col < stride_; ++col) near[col / kB] |= q[col] != kOutside;
    }
    for (int bc = 0; bc < far_stride_; ++bc)
      if (!near[bc]) {
        const size_t bit = static_cast<size_t>(br) * far_stride_ + bc;
        far_[bit / 32] |= 1u << (bit % 32);
        ++far_blocks;
      }
  }
  // The bits cost every beam a gather; they pay where most of the field is far from any
  // canopy, so that a spread filter's beams mostly land there: a trunks map (0.86-0.88 of its
  // blocks, the default campaign's), not a canopies map (0.66), where they made the update
  // slower (docs/performance.md).
  if (far_blocks < kFarShareToUse * blocks) far_ = {};  // and its memory back
}

double LikelihoodField::distance(double x, double y) const {
  const int col = static_cast<int>(std::floor((x - origin_x_) / resolution_));
  const int row = static_cast<int>(std::floor((y - origin_y_) / resolution_));
  if (col < 0 || row < 0 || col >= width_ || row >= height_) return params_.max_dist;
  return dist_q_[static_cast<size_t>(row + kPad) * stride_ + col + kPad] * step_;
}

void LikelihoodField::hitOfSteps(double sigma, float (&hit)[256]) const {
  const double k = 1.0 / (2 * sigma * sigma);
  for (int q = 0; q < 256; ++q) {
    const double m = q * step_;
    hit[q] = static_cast<float>(params_.z_hit * std::exp(-m * m * k));
  }
}

PreparedBeams LikelihoodField::prepare(const ScanBeams& beams, double sigma) const {
  if (!(sigma > 0) || !std::isfinite(sigma))
    throw std::invalid_argument("likelihood field: sigma must be positive and finite, got " + std::to_string(sigma));
  float hit[256];
  hitOfSteps(sigma, hit);
  return prepare(beams, hit);
}

PreparedBeams LikelihoodField::prepare(const ScanBeams& beams) const { return prepare(beams, hit_of_q_); }

PreparedBeams LikelihoodField::prepare(const ScanBeams& beams, const float (&hit_of_q)[256]) const {
  PreparedBeams out;
  const float inv_res = static_cast<float>(1.0 / resolution_);
  out.beams = beams.size();
  out.col.assign((out.beams + 7) / 8 * 8, 0.0f);
  out.row.assign(out.col.size(), 0.0f);
  for (int i = 0; i < out.beams; ++i) {
    out.col[i] = beams.end_x[i] * inv_res, out.row[i] = beams.end_y[i] * inv_res;
    out.reach = std::max(out.reach, std::hypot(out.col[i], out.row[i]));
  }
  const float rand = static_cast<float>(params_.z_rand / beams.range_max);
  for (int q = 0; q < 256; ++q) {
    const float pz = hit_of_q[q] + rand;
    out.term_of_q[q] = pz * pz * pz;
  }
  return out;
}

inline bool LikelihoodField::place(const mrpt::math::TPose2D& pose, const PreparedBeams& beams,
                                   beam_sum::Sensor& at) const {
  ::sincosf(static_cast<float>(pose.phi), &at.s, &at.c);  // float: the beam ends are floats
  at.pc = static_cast<float>((pose.x - origin_x_) * inv_resolution_ + kPad);  // cells of the padded field
  at.pr = static_cast<float>((pose.y - origin_y_) * inv_resolution_ + kPad);
  const float reach = beams.reach + 2;  // a cell of margin for the rounding of the end points
  return at.pc >= reach && at.pr >= reach && at.pc + reach < stride_ && at.pr + reach < padded_rows_;
}

double LikelihoodField::weight(const mrpt::math::TPose2D& pose, const PreparedBeams& beams) const {
  beam_sum::Sensor at;
  const bool inside = place(pose, beams, at);
  const beam_sum::Field field{dist_q_.get(), stride_, padded_rows_, kOutside,
                               usesFarBlocks() && beam_sum::usesFarBlocks() ? far_.data() : nullptr, far_stride_};
  const beam_sum::Beams b{beams.col.data(), beams.row.data(), beams.size()};
  return 1.0 + (inside ? beam_sum::sumInside(field, b, at, beams.term_of_q)
                       : beam_sum::sumChecked(field, b, at, beams.term_of_q));
}

void LikelihoodField::addAgreement(const mrpt::math::TPose2D& pose, const PreparedBeams& beams, double within,
                                   double w, double* agree) const {
  const double steps = within / step_;  // the field's steps below `within` (beyond the map: 255)
  const int limit = steps >= 255 ? 255 : static_cast<int>(std::ceil(steps));
  beam_sum::Sensor at;
  const bool inside = place(pose, beams, at);
  const beam_sum::Field field{dist_q_.get(), stride_, padded_rows_, kOutside};
  const beam_sum::Beams b{beams.col.data(), beams.row.data(), beams.size()};
  alignas(32) int cell[beam_sum::kChunk];
  for (int first = 0; first < b.n; first += beam_sum::kChunk) {
    const int count = std::min(beam_sum::kChunk, b.n - first);
    if (inside) beam_sum::cellsInside(field, b, at, first, count, cell);
    else beam_sum::cellsChecked(field, b, at, first, count, cell);
    for (int j = 0; j < count; ++j) {
      const int q = cell[j] < 0 ? kOutside : dist_q_[cell[j]];
      agree[first + j] += w * static_cast<double>(q < limit);  // no branch: it would be a coin toss
    }
  }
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
