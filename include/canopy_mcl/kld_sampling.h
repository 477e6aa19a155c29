// The pieces of KLD-adaptive resampling (Fox 2003, as amcl's pf_update_resample), separate from
// the filter so that each can be tested and timed on its own.
#pragma once

#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

namespace canopy_mcl {

// Multinomial draws in O(1) each (Walker/Vose alias method) instead of a binary search over the
// cumulative weights: resampling draws up to max_particles times per update.
class AliasSampler {
 public:
  // Weights need not be normalized; all must be finite and >= 0 with a positive sum.
  void build(const std::vector<double>& weights);
  std::size_t draw(std::mt19937_64& rng) const {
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

// The set of occupied KLD histogram bins (x, y, heading), cleared in O(1) between resamplings.
class KldBins {
 public:
  // Starts a new histogram able to hold up to `capacity` bins without slowing down.
  void reset(std::size_t capacity);
  // Adds the bin of a pose; true when the bin was not occupied yet.
  bool insert(double x, double y, double phi, double bin_xy, double bin_phi);
  std::size_t size() const { return count_; }

 private:
  std::vector<std::uint64_t> keys_;
  std::vector<std::uint32_t> stamp_;  // a slot is used when its stamp is the current one
  std::uint32_t current_ = 0;
  std::size_t count_ = 0;
  int shift_ = 64;
};

// amcl's pf_resample_limit: the particle count bounding the KL divergence by `err` with
// probability given by the normal quantile `z`, for k occupied bins; at most `max_particles`.
std::size_t kldParticleBound(std::size_t k, double err, double z, std::size_t max_particles);

}  // namespace canopy_mcl
