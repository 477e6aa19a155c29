// The pieces of KLD-adaptive resampling (Fox 2003, as amcl's pf_update_resample), separate from
// the filter so that each can be tested and timed on its own.
#pragma once

#include <cstddef>
#include <cstdint>
#include <random>
#include <utility>
#include <vector>

namespace canopy_mcl {

// floor() as an integer, inline: std::floor is a libm call on baseline x86-64 (no SSE4.1), and
// binning runs it three times per particle and update.
inline std::int64_t floorToInt(double v) {
  const auto t = static_cast<std::int64_t>(v);
  return t - (static_cast<double>(t) > v);
}

// Multinomial draws in O(1) each (Walker/Vose alias method) instead of a binary search over the
// cumulative weights: resampling draws up to max_particles times per update.
class AliasSampler {
 public:
  // Weights need not be normalized; all must be finite and >= 0 with a positive sum.
  void build(const std::vector<double>& weights);
  template <class Rng>  // a 64-bit generator: one draw each
  std::size_t draw(Rng& rng) const {
    const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng) * prob_.size();
    const std::size_t i = std::min(static_cast<std::size_t>(u), prob_.size() - 1);
    return u - i < prob_[i] ? i : alias_[i];
  }
  std::size_t size() const { return prob_.size(); }

 private:
  std::vector<double> prob_;
  std::vector<std::uint32_t> alias_;
  std::vector<std::uint32_t> small_, large_;  // scratch, kept to avoid allocations
};

// The occupied KLD histogram bins (x, y, heading), each numbered in order of first occupation:
// an open-addressing hash table, cleared in O(1) between uses (resampling and clustering run it
// over up to max_particles poses per update).
class KldBins {
 public:
  struct Bin {
    std::int64_t x, y, phi;
  };
  static Bin binOf(double x, double y, double phi, double bin_xy, double bin_phi);

  KldBins() { reset(32); }

  // Starts a new histogram able to hold `capacity` bins without growing.
  void reset(std::size_t capacity);
  // The bin's number (0, 1, ...) and whether it was new.
  std::pair<int, bool> insert(const Bin& b);
  bool insert(double x, double y, double phi, double bin_xy, double bin_phi) {
    return insert(binOf(x, y, phi, bin_xy, bin_phi)).second;
  }
  std::size_t size() const { return count_; }

 private:
  static std::uint64_t key(const Bin& b);
  std::size_t slot(std::uint64_t key) const { return (key * 0x9E3779B97F4A7C15ull) >> shift_; }
  void grow();
  std::vector<std::uint64_t> keys_;
  std::vector<std::int32_t> ids_;
  std::vector<std::uint32_t> stamp_;  // a slot is used when its stamp is the current one
  std::uint32_t current_ = 0;
  std::size_t count_ = 0;
  int shift_ = 64;
};

// amcl's pf_resample_limit: the particle count bounding the KL divergence by `err` with
// probability given by the normal quantile `z`, for k occupied bins; at most `max_particles`.
std::size_t kldParticleBound(std::size_t k, double err, double z, std::size_t max_particles);

// Whether kldParticleBound never falls as bins are added (from k = 2 on): for 0 <= z < 13 sqrt(2) / 3
// (6.13), where its derivative in k is positive for every k >= 2; amcl's pf_z is 0.99. Resampling
// then stops binning once the bound has reached max_particles: no later bin can lower it.
bool kldBoundGrowsWithBins(double z);

}  // namespace canopy_mcl
