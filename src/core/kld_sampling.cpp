#include "canopy_mcl/kld_sampling.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace canopy_mcl {

void AliasSampler::build(const std::vector<double>& weights) {
  const std::size_t n = weights.size();
  double total = 0;
  for (double w : weights) {
    if (!(w >= 0) || !std::isfinite(w)) throw std::invalid_argument("AliasSampler: a weight is negative or not finite");
    total += w;
  }
  if (n == 0 || !(total > 0)) throw std::invalid_argument("AliasSampler: no weights, or all zero");
  prob_.resize(n);
  alias_.resize(n);
  small_.clear();
  large_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    prob_[i] = weights[i] * n / total;
    (prob_[i] < 1.0 ? small_ : large_).push_back(static_cast<std::uint32_t>(i));
  }
  while (!small_.empty() && !large_.empty()) {
    const std::uint32_t s = small_.back(), l = large_.back();
    small_.pop_back();
    alias_[s] = l;  // column s: itself with prob_[s], else l
    prob_[l] -= 1.0 - prob_[s];
    if (prob_[l] < 1.0) {
      large_.pop_back();
      small_.push_back(l);
    }
  }
  // What is left is 1 up to rounding.
  for (std::uint32_t i : large_) prob_[i] = 1.0, alias_[i] = i;
  for (std::uint32_t i : small_) prob_[i] = 1.0, alias_[i] = i;
}

void KldBins::reset(std::size_t capacity) {
  std::size_t slots = 64;
  int bits = 6;
  while (slots < 2 * capacity) slots <<= 1, ++bits;
  if (keys_.size() != slots) {
    keys_.assign(slots, 0);
    stamp_.assign(slots, 0);
    current_ = 0;
    shift_ = 64 - bits;
  }
  if (++current_ == 0) {  // the stamp wrapped: clear for real
    std::fill(stamp_.begin(), stamp_.end(), 0);
    current_ = 1;
  }
  count_ = 0;
}

bool KldBins::insert(double x, double y, double phi, double bin_xy, double bin_phi) {
  const auto ix = static_cast<std::int64_t>(std::floor(x / bin_xy));
  const auto iy = static_cast<std::int64_t>(std::floor(y / bin_xy));
  const auto ip = static_cast<std::int64_t>(std::floor(phi / bin_phi));
  const std::uint64_t key = (static_cast<std::uint64_t>(ix) << 42) ^
                            (static_cast<std::uint64_t>(iy & 0x1FFFFF) << 21) ^
                            static_cast<std::uint64_t>(ip & 0x1FFFFF);
  const std::size_t mask = keys_.size() - 1;
  std::size_t i = (key * 0x9E3779B97F4A7C15ull) >> shift_;
  while (stamp_[i] == current_) {
    if (keys_[i] == key) return false;
    i = (i + 1) & mask;
  }
  if (2 * (count_ + 1) > keys_.size()) {  // more bins than reserved: grow, keeping the entries
    std::vector<std::uint64_t> old;
    for (std::size_t j = 0; j < keys_.size(); ++j)
      if (stamp_[j] == current_) old.push_back(keys_[j]);
    keys_.assign(keys_.size() * 2, 0);
    stamp_.assign(keys_.size(), 0);
    --shift_;
    current_ = 1;
    const std::size_t m = keys_.size() - 1;
    for (std::uint64_t k : old) {
      std::size_t j = (k * 0x9E3779B97F4A7C15ull) >> shift_;
      while (stamp_[j] == current_) j = (j + 1) & m;
      keys_[j] = k, stamp_[j] = current_;
    }
    i = (key * 0x9E3779B97F4A7C15ull) >> shift_;
    while (stamp_[i] == current_) i = (i + 1) & m;
  }
  keys_[i] = key;
  stamp_[i] = current_;
  ++count_;
  return true;
}

std::size_t kldParticleBound(std::size_t k, double err, double z, std::size_t max_particles) {
  if (k <= 1) return max_particles;
  const double b = 2.0 / (9.0 * (k - 1));
  const double x = 1.0 - b + std::sqrt(b) * z;
  const double m = std::ceil((k - 1) / (2.0 * err) * x * x * x);
  return static_cast<std::size_t>(std::min<double>(m, max_particles));
}

}  // namespace canopy_mcl
