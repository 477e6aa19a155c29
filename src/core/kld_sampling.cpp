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

KldBins::Bin KldBins::binOf(double x, double y, double phi, double bin_xy, double bin_phi) {
  return {floorToInt(x / bin_xy), floorToInt(y / bin_xy), floorToInt(phi / bin_phi)};
}

std::uint64_t KldBins::key(const Bin& b) {
  return (static_cast<std::uint64_t>(b.x) << 42) ^ (static_cast<std::uint64_t>(b.y & 0x1FFFFF) << 21) ^
         static_cast<std::uint64_t>(b.phi & 0x1FFFFF);
}

void KldBins::reset(std::size_t capacity) {
  std::size_t slots = 64;
  int bits = 6;
  while (slots < 2 * capacity) slots <<= 1, ++bits;
  if (keys_.size() != slots) {
    keys_.assign(slots, 0);
    ids_.assign(slots, 0);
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

std::pair<int, bool> KldBins::insert(const Bin& b) {
  if (2 * (count_ + 1) > keys_.size()) grow();
  const std::uint64_t k = key(b);
  const std::size_t mask = keys_.size() - 1;
  std::size_t i = slot(k);
  for (; stamp_[i] == current_; i = (i + 1) & mask)
    if (keys_[i] == k) return {ids_[i], false};
  keys_[i] = k;
  ids_[i] = static_cast<std::int32_t>(count_);
  stamp_[i] = current_;
  return {static_cast<int>(count_++), true};
}

void KldBins::grow() {  // more bins than reserved: double, keeping the entries and numbers
  std::vector<std::pair<std::uint64_t, std::int32_t>> old;
  for (std::size_t j = 0; j < keys_.size(); ++j)
    if (stamp_[j] == current_) old.emplace_back(keys_[j], ids_[j]);
  const std::size_t slots = std::max<std::size_t>(64, keys_.size() * 2);
  keys_.assign(slots, 0);
  ids_.assign(slots, 0);
  stamp_.assign(slots, 0);
  shift_ = 64;
  for (std::size_t s = slots; s > 1; s >>= 1) --shift_;
  current_ = 1;
  const std::size_t mask = slots - 1;
  for (const auto& [k, id] : old) {
    std::size_t j = slot(k);
    while (stamp_[j] == current_) j = (j + 1) & mask;
    keys_[j] = k, ids_[j] = id, stamp_[j] = current_;
  }
}

std::size_t kldParticleBound(std::size_t k, double err, double z, std::size_t max_particles) {
  if (k <= 1) return max_particles;
  const double b = 2.0 / (9.0 * (k - 1));
  const double x = 1.0 - b + std::sqrt(b) * z;
  const double m = std::ceil((k - 1) / (2.0 * err) * x * x * x);
  return static_cast<std::size_t>(std::min<double>(m, max_particles));
}

bool kldBoundGrowsWithBins(double z) {
  // With t = sqrt(2 / (9 (k - 1))), the bound is ((2/9) / t^2) (1 - t^2 + z t)^3 / (2 err); its
  // derivative in t has the sign of z t - 4 t^2 - 2, negative for t in (0, sqrt(2) / 3] (k >= 2)
  // while z < 2 / t + 4 t, whose least value there is 13 sqrt(2) / 3.
  return z >= 0 && z < 13.0 * std::sqrt(2.0) / 3.0;
}

}  // namespace canopy_mcl
