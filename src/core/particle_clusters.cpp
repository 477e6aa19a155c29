#include "canopy_mcl/particle_clusters.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "canopy_mcl/kld_sampling.h"

namespace canopy_mcl {

ParticleClusterer::ParticleClusterer(double bin_xy, double bin_phi)
    : bin_xy_(bin_xy), bin_phi_(bin_phi) {
  if (!(bin_xy > 0) || !(bin_phi > 0)) throw std::invalid_argument("ParticleClusterer: bin sizes must be positive");
  phi_bins_ = static_cast<std::int64_t>(std::ceil(2 * M_PI / bin_phi));
  phi_lo_ = static_cast<std::int64_t>(std::floor(-M_PI / bin_phi));
}

namespace {

// LSD radix sort by key (11 bits a pass, as many passes as max_key needs): stable, and at a
// filter's particle counts faster than std::sort (bench_localizer's BM_Clusters).
void sortByKey(std::vector<std::pair<std::uint64_t, std::uint32_t>>& v,
               std::vector<std::pair<std::uint64_t, std::uint32_t>>& tmp, std::uint64_t max_key) {
  constexpr int kBits = 11;
  constexpr std::size_t kBuckets = 1u << kBits;
  tmp.resize(v.size());
  std::size_t count[kBuckets];
  for (int shift = 0; shift < 64 && (max_key >> shift) != 0; shift += kBits) {
    std::fill(count, count + kBuckets, 0);
    for (const auto& e : v) ++count[(e.first >> shift) & (kBuckets - 1)];
    std::size_t sum = 0;
    for (std::size_t& c : count) {
      const std::size_t n = c;
      c = sum, sum += n;
    }
    for (const auto& e : v) tmp[count[(e.first >> shift) & (kBuckets - 1)]++] = e;
    v.swap(tmp);
  }
}

}  // namespace

template <class F>
void ParticleClusterer::forEachAdjacentPair(int bins, F f) const {
  const std::uint64_t ny = ny_, np = np_;
  const std::uint64_t* key = bin_key_.data();  // `bins` keys, then 3 sentinels (UINT64_MAX)
  // The 13 neighbours "ahead" in key order cover every adjacent pair once. The next heading bin
  // is the next key.
  for (int b = 0; b + 1 < bins; ++b)
    if (key[b + 1] == key[b] + 1) f(b, b + 1);
  // The other 12 neighbours: 4 runs of 3 consecutive keys, one merge of the keys with each
  // run's first keys. A merge steps either the key or the run, without a branch on which (with
  // particles spread over the map the step is a coin toss, and the branchy merge cost 5x more);
  // each step waits on the one before, so the 4 merges go side by side, one step of each per
  // iteration, for the CPU to overlap them (a sixth off the whole clustering of particles spread
  // over the map: bench_localizer's BM_Clusters/1).
  constexpr int kRuns = 4;
  const std::int64_t run_dx[kRuns] = {0, 1, 1, 1}, run_dy[kRuns] = {1, -1, 0, 1};
  std::uint64_t delta[kRuns];  // each run's first key, less the key (unsigned wrap is exact)
  int b[kRuns], j[kRuns];
  for (int r = 0; r < kRuns; ++r) delta[r] = (run_dx[r] * ny + run_dy[r]) * np - 1, b[r] = j[r] = 0;
  const auto step = [&](int r) {
    const std::uint64_t first = key[b[r]] + delta[r];
    const std::uint64_t* k = key + j[r];
    const bool behind = k[0] < first;
    // the keys j, j + 1, j + 2 in [first, first + 2], each one unsigned compare (the sentinels
    // never are); rare while the particles are spread, so the branch is predicted
    if (k[0] - first <= 2) {
      f(b[r], j[r]);
      if (k[1] - first <= 2) f(b[r], j[r] + 1);
      if (k[2] - first <= 2) f(b[r], j[r] + 2);
    }
    j[r] += behind;
    b[r] += !behind;
  };
  // A run ends when its b reaches `bins`; all four take between bins and 2 bins steps.
  while (b[0] < bins && b[1] < bins && b[2] < bins && b[3] < bins) step(0), step(1), step(2), step(3);
  for (int r = 0; r < kRuns; ++r)
    while (b[r] < bins) step(r);
  // Headings wrap: the first heading bin touches the last one. Both lists are in key order, and
  // so are a first-heading list's neighbour keys for each of the 9 (x, y) offsets: one merge of
  // the two lists per offset (binary searches of all keys cost an eighth of the clustering).
  if (phi_bins_ > 2)
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        const std::uint64_t offset = (dx * ny + dy) * np + (phi_bins_ - 1);
        size_t j = 0;
        for (const int b : first_heading_bins_) {
          const std::uint64_t want = key[b] + offset;
          while (j < last_heading_bins_.size() && key[last_heading_bins_[j]] < want) ++j;
          if (j == last_heading_bins_.size()) break;
          if (key[last_heading_bins_[j]] == want) f(b, last_heading_bins_[j]);
        }
      }
}

const ParticleClusters& ParticleClusterer::cluster(const std::vector<mrpt::math::TPose2D>& poses,
                                                   const std::vector<double>& weights) {
  const size_t n = poses.size();
  if (weights.size() != n) throw std::invalid_argument("ParticleClusterer: one weight per pose needed");
  out_.of_particle.resize(n);
  out_.weight.clear();
  out_.core_of_particle.assign(n, -1);
  out_.core_weight.clear();
  out_.cluster_of_core.clear();
  if (n == 0) return out_;

  // Bin coordinates; headings wrapped into [phi_lo_, phi_lo_ + phi_bins_).
  bx_.resize(n), by_.resize(n), bp_.resize(n);
  std::int64_t x0 = INT64_MAX, x1 = INT64_MIN, y0 = INT64_MAX, y1 = INT64_MIN;
  for (size_t i = 0; i < n; ++i) {
    const auto& p = poses[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.phi))
      throw std::invalid_argument("ParticleClusterer: a particle pose is not finite");
    bx_[i] = floorToInt(p.x / bin_xy_);
    by_[i] = floorToInt(p.y / bin_xy_);
    std::int64_t b = floorToInt(p.phi / bin_phi_) - phi_lo_;
    b %= phi_bins_;
    bp_[i] = b < 0 ? b + phi_bins_ : b;
    x0 = std::min(x0, bx_[i]), x1 = std::max(x1, bx_[i]);
    y0 = std::min(y0, by_[i]), y1 = std::max(y1, by_[i]);
  }
  // One key per bin, each field padded by a bin on both sides so that key + offset is exactly
  // the neighbour's key (no carry into the next field).
  const std::uint64_t np = phi_bins_ + 2, ny = static_cast<std::uint64_t>(y1 - y0) + 3;
  const std::uint64_t nx = static_cast<std::uint64_t>(x1 - x0) + 3;
  if (nx > (1ull << 62) / (ny * np))
    throw std::invalid_argument("ParticleClusterer: the particles spread too far to bin");
  order_.resize(n);
  for (size_t i = 0; i < n; ++i)
    order_[i] = {((static_cast<std::uint64_t>(bx_[i] - x0) + 1) * ny + static_cast<std::uint64_t>(by_[i] - y0) + 1) * np +
                     static_cast<std::uint64_t>(bp_[i]) + 1,
                 static_cast<std::uint32_t>(i)};
  sortByKey(order_, scratch_, nx * ny * np);

  bin_key_.clear();
  first_heading_bins_.clear();
  last_heading_bins_.clear();
  bin_of_.resize(n);
  for (const auto& [key, i] : order_) {
    if (bin_key_.empty() || bin_key_.back() != key) {
      bin_key_.push_back(key);
      const int b = static_cast<int>(bin_key_.size()) - 1;
      if (bp_[i] == 0) first_heading_bins_.push_back(b);
      if (bp_[i] == phi_bins_ - 1) last_heading_bins_.push_back(b);
    }
    bin_of_[i] = static_cast<int>(bin_key_.size()) - 1;
  }
  const int bins = static_cast<int>(bin_key_.size());
  bin_key_.insert(bin_key_.end(), 3, UINT64_MAX);  // forEachAdjacentPair's sentinels
  ny_ = ny, np_ = np;
  bin_weight_.assign(bins, 0.0);
  double total = 0;
  for (size_t i = 0; i < n; ++i) bin_weight_[bin_of_[i]] += weights[i], total += weights[i];
  dense_.resize(bins);
  for (int b = 0; b < bins; ++b) dense_[b] = bin_weight_[b] * bins >= total;  // >= the mean bin weight
  parent_.resize(bins);
  core_parent_.resize(bins);
  for (int b = 0; b < bins; ++b) parent_[b] = core_parent_[b] = b;
  // Raw pointers: through the vectors the compiler reloads their data after every store.
  int *const parent = parent_.data(), *const core_parent = core_parent_.data();
  const char* const dense = dense_.data();
  forEachAdjacentPair(bins, [parent, core_parent, dense](int a, int b) {
    unite(parent, a, b);
    if (dense[a] && dense[b]) unite(core_parent, a, b);
  });

  cluster_of_bin_.assign(bins, -1);
  core_of_bin_.assign(bins, -1);
  // Every parent is at most its bin (unite's invariant), so in bin order a bin's parent already
  // points at its root: one step flattens each tree.
  for (int b = 0; b < bins; ++b) {
    const int r = parent_[b] = parent_[parent_[b]];
    if (cluster_of_bin_[r] < 0) cluster_of_bin_[r] = static_cast<int>(out_.weight.size()), out_.weight.push_back(0);
    cluster_of_bin_[b] = cluster_of_bin_[r];
  }
  for (int b = 0; b < bins; ++b) {
    const int r = core_parent_[b] = core_parent_[core_parent_[b]];
    if (!dense_[b]) continue;
    if (core_of_bin_[r] < 0) {
      core_of_bin_[r] = static_cast<int>(out_.core_weight.size());
      out_.core_weight.push_back(0);
      out_.cluster_of_core.push_back(cluster_of_bin_[b]);
    }
    core_of_bin_[b] = core_of_bin_[r];
  }
  out_.core_of_particle.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const int c = cluster_of_bin_[bin_of_[i]], k = core_of_bin_[bin_of_[i]];
    out_.of_particle[i] = c;
    out_.weight[c] += weights[i];
    out_.core_of_particle[i] = k;
    if (k >= 0) out_.core_weight[k] += weights[i];
  }
  return out_;
}

}  // namespace canopy_mcl
