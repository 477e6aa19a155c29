// Where the robot may stand: the map's free cells as a bitmap, and poses drawn uniformly over them with a bounded
// heading (global localization's particles, the global start's candidates, recovery's random particles).
#pragma once

#include <mrpt/math/TPose2D.h>
#include <pcg_random.hpp>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "canopy_mcl/canopy_map.h"

namespace canopy_mcl {

class FreeSpace {
 public:
  // Headings in [heading_min, heading_max]. Throws std::invalid_argument for a map without a free cell.
  FreeSpace(const CanopyMap& map, double heading_min, double heading_max);

  size_t freeCells() const { return free_cells_; }
  double resolution() const { return resolution_; }
  // The map's extent (m): [minX, maxX) x [minY, maxY).
  double minX() const { return origin_x_; }
  double minY() const { return origin_y_; }
  double maxX() const { return origin_x_ + width_ * resolution_; }
  double maxY() const { return origin_y_ + height_ * resolution_; }

  bool isFree(double x, double y) const;  // a map point on a free cell
  bool freeCell(uint64_t k) const { return bits_[k / 64] >> (k % 64) & 1; }  // row-major index, y up

  // A pose uniform over the free cells, heading within the range, from `rng` (a pcg64, or Draws over one: the same
  // draws).
  template <class Rng>
  mrpt::math::TPose2D randomPose(Rng& rng) const;

  class Draws;

 private:
  uint64_t cells() const { return static_cast<uint64_t>(width_) * height_; }

  std::vector<uint64_t> bits_;  // one bit per cell, row-major (y up): 1 = free
  size_t free_cells_ = 0;
  int width_ = 0, height_ = 0;
  double resolution_ = 0, origin_x_ = 0, origin_y_ = 0;
  double heading_min_ = 0, heading_max_ = 0;
};

// An engine's draws, with the free-cell bitmap's word that each draw kAhead draws later would test prefetched: a
// lost filter's random poses each test a cell anywhere on the map, a cache miss that would otherwise be most of
// randomPose's time. A copy of the engine runs kAhead draws ahead of it; every draw, whatever uses it (a random
// pose, a resampling draw, a coin toss), steps both, so the draws themselves are the engine's, unchanged.
class FreeSpace::Draws {
 public:
  using result_type = pcg64::result_type;
  static constexpr result_type min() { return pcg64::min(); }
  static constexpr result_type max() { return pcg64::max(); }

  Draws(const FreeSpace& space, pcg64& rng) : rng_(rng), ahead_(rng), bits_(space.bits_.data()), cells_(space.cells()) {
    for (int i = 0; i < kAhead; ++i) prefetch(ahead_());
  }
  result_type operator()() {
    prefetch(ahead_());
    return rng_();
  }

 private:
  static constexpr int kAhead = 16;  // about 5 random poses (3-4 draws each)
  void prefetch(uint64_t draw) const {
    __builtin_prefetch(bits_ + static_cast<uint64_t>((static_cast<unsigned __int128>(draw) * cells_) >> 64) / 64);
  }
  pcg64& rng_;
  pcg64 ahead_;
  const uint64_t* bits_;
  uint64_t cells_;
};

template <class Rng>
mrpt::math::TPose2D FreeSpace::randomPose(Rng& rng) const {
  // A cell uniform over the map by a multiply-shift of one 64-bit draw (uniform to 1e-12), kept
  // when the free-cell bitmap says free (uniform over the free cells; 1 / free fraction draws on
  // average). The bitmap is 1/32 of a list of free cells, so it stays in cache where a list
  // would cost a memory miss per pose, and a lost filter draws a full set of poses per
  // resampling. The position in the cell and the heading: 21-bit fields of a second draw.
  const uint64_t cells = this->cells();
  uint64_t k;
  do k = static_cast<uint64_t>((static_cast<unsigned __int128>(rng()) * cells) >> 64);
  while (!freeCell(k));
  const uint64_t b = rng();
  constexpr double kUnit = 1.0 / (1 << 21);
  const double fx = ((b & 0x1FFFFF) + 0.5) * kUnit, fy = (((b >> 21) & 0x1FFFFF) + 0.5) * kUnit;
  const double fh = (((b >> 42) & 0x1FFFFF) + 0.5) * kUnit;
  const uint64_t w = width_;
  const double res = resolution_;
  return mrpt::math::TPose2D(origin_x_ + (k % w + fx) * res, origin_y_ + (k / w + fy) * res,
                             heading_min_ + fh * (heading_max_ - heading_min_));
}

}  // namespace canopy_mcl
