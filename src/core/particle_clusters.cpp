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

namespace {

// The particles' bin range in x and y.
struct BinBounds {
  std::int64_t x0 = INT64_MAX, x1 = INT64_MIN, y0 = INT64_MAX, y1 = INT64_MIN;
};

// Each particle's bin coordinates (bx, by, bp), headings wrapped into [phi_lo, phi_lo + phi_bins);
// throws on a pose that is not finite.
BinBounds binCoordinates(const std::vector<mrpt::math::TPose2D>& poses, double bin_xy, double bin_phi,
                         std::int64_t phi_lo, std::int64_t phi_bins, std::vector<std::int64_t>& bx,
                         std::vector<std::int64_t>& by, std::vector<std::int64_t>& bp) {
  const size_t n = poses.size();
  bx.resize(n), by.resize(n), bp.resize(n);
  BinBounds r;
  for (size_t i = 0; i < n; ++i) {
    const auto& p = poses[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.phi))
      throw std::invalid_argument("ParticleClusterer: a particle pose is not finite");
    bx[i] = floorToInt(p.x / bin_xy);
    by[i] = floorToInt(p.y / bin_xy);
    std::int64_t b = floorToInt(p.phi / bin_phi) - phi_lo;
    b %= phi_bins;
    bp[i] = b < 0 ? b + phi_bins : b;
    r.x0 = std::min(r.x0, bx[i]), r.x1 = std::max(r.x1, bx[i]);
    r.y0 = std::min(r.y0, by[i]), r.y1 = std::max(r.y1, by[i]);
  }
  return r;
}

// The bin keys' fields (x, y, heading), each padded by a bin on both sides so that key + offset
// is exactly the neighbour's key (no carry into the next field).
struct KeyLayout {
  std::uint64_t nx, ny, np;
};

KeyLayout keyLayout(const BinBounds& bounds, std::int64_t phi_bins) {
  const std::uint64_t np = phi_bins + 2, ny = static_cast<std::uint64_t>(bounds.y1 - bounds.y0) + 3;
  const std::uint64_t nx = static_cast<std::uint64_t>(bounds.x1 - bounds.x0) + 3;
  if (nx > (1ull << 62) / (ny * np))
    throw std::invalid_argument("ParticleClusterer: the particles spread too far to bin");
  return {nx, ny, np};
}

// (bin key, particle) of every particle, sorted by key: a bin's particles side by side.
void sortedBinKeys(const std::vector<std::int64_t>& bx, const std::vector<std::int64_t>& by,
                   const std::vector<std::int64_t>& bp, const BinBounds& bounds, const KeyLayout& layout,
                   std::vector<std::pair<std::uint64_t, std::uint32_t>>& order,
                   std::vector<std::pair<std::uint64_t, std::uint32_t>>& scratch) {
  const size_t n = bx.size();
  const std::uint64_t ny = layout.ny, np = layout.np;
  order.resize(n);
  for (size_t i = 0; i < n; ++i)
    order[i] = {((static_cast<std::uint64_t>(bx[i] - bounds.x0) + 1) * ny +
                 static_cast<std::uint64_t>(by[i] - bounds.y0) + 1) * np +
                    static_cast<std::uint64_t>(bp[i]) + 1,
                static_cast<std::uint32_t>(i)};
  sortByKey(order, scratch, layout.nx * ny * np);
}

// The occupied bins, numbered in key order: their keys, each particle's bin, and the bins of the
// first and of the last heading bin. Returns the number of bins.
int occupiedBins(const std::vector<std::pair<std::uint64_t, std::uint32_t>>& order, const std::vector<std::int64_t>& bp,
                 std::int64_t phi_bins, std::vector<std::uint64_t>& bin_key, std::vector<int>& first_heading_bins,
                 std::vector<int>& last_heading_bins, std::vector<int>& bin_of) {
  bin_key.clear();
  first_heading_bins.clear();
  last_heading_bins.clear();
  bin_of.resize(order.size());
  for (const auto& [key, i] : order) {
    if (bin_key.empty() || bin_key.back() != key) {
      bin_key.push_back(key);
      const int b = static_cast<int>(bin_key.size()) - 1;
      if (bp[i] == 0) first_heading_bins.push_back(b);
      if (bp[i] == phi_bins - 1) last_heading_bins.push_back(b);
    }
    bin_of[i] = static_cast<int>(bin_key.size()) - 1;
  }
  return static_cast<int>(bin_key.size());
}

// Each bin's summed weight, and whether it is dense: at least the mean bin weight.
void denseBins(const std::vector<int>& bin_of, const std::vector<double>& weights, int bins,
               std::vector<double>& bin_weight, std::vector<char>& dense) {
  bin_weight.assign(bins, 0.0);
  double total = 0;
  for (size_t i = 0; i < bin_of.size(); ++i) bin_weight[bin_of[i]] += weights[i], total += weights[i];
  dense.resize(bins);
  for (int b = 0; b < bins; ++b) dense[b] = bin_weight[b] * bins >= total;  // >= the mean bin weight
}

// Clusters numbered in bin order, one per union-find tree; a zero weight appended for each.
// Every parent is at most its bin (unite's invariant), so in bin order a bin's parent already
// points at its root: one step flattens each tree.
void numberClusters(int bins, std::vector<int>& parent, std::vector<int>& cluster_of_bin,
                    std::vector<double>& weight) {
  cluster_of_bin.assign(bins, -1);
  for (int b = 0; b < bins; ++b) {
    const int r = parent[b] = parent[parent[b]];
    if (cluster_of_bin[r] < 0) cluster_of_bin[r] = static_cast<int>(weight.size()), weight.push_back(0);
    cluster_of_bin[b] = cluster_of_bin[r];
  }
}

// Cores numbered in bin order, one per tree of dense bins (-1: not dense), each with its
// cluster and a zero weight; flattened as the clusters.
void numberCores(int bins, std::vector<int>& core_parent, const std::vector<char>& dense,
                 const std::vector<int>& cluster_of_bin, std::vector<int>& core_of_bin, ParticleClusters& out) {
  core_of_bin.assign(bins, -1);
  for (int b = 0; b < bins; ++b) {
    const int r = core_parent[b] = core_parent[core_parent[b]];
    if (!dense[b]) continue;
    if (core_of_bin[r] < 0) {
      core_of_bin[r] = static_cast<int>(out.core_weight.size());
      out.core_weight.push_back(0);
      out.cluster_of_core.push_back(cluster_of_bin[b]);
    }
    core_of_bin[b] = core_of_bin[r];
  }
}

// Each particle's cluster and core (-1: none), their weights summed in particle order.
void assignParticles(const std::vector<double>& weights, const std::vector<int>& bin_of,
                     const std::vector<int>& cluster_of_bin, const std::vector<int>& core_of_bin,
                     ParticleClusters& out) {
  const size_t n = weights.size();
  out.core_of_particle.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const int c = cluster_of_bin[bin_of[i]], k = core_of_bin[bin_of[i]];
    out.of_particle[i] = c;
    out.weight[c] += weights[i];
    out.core_of_particle[i] = k;
    if (k >= 0) out.core_weight[k] += weights[i];
  }
}

}  // namespace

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

  const BinBounds bounds = binCoordinates(poses, bin_xy_, bin_phi_, phi_lo_, phi_bins_, bx_, by_, bp_);
  const KeyLayout layout = keyLayout(bounds, phi_bins_);
  sortedBinKeys(bx_, by_, bp_, bounds, layout, order_, scratch_);
  const int bins = occupiedBins(order_, bp_, phi_bins_, bin_key_, first_heading_bins_, last_heading_bins_, bin_of_);
  bin_key_.insert(bin_key_.end(), 3, UINT64_MAX);  // forEachAdjacentPair's sentinels
  ny_ = layout.ny, np_ = layout.np;
  denseBins(bin_of_, weights, bins, bin_weight_, dense_);

  // Clusters and cores: union-find over adjacent occupied bins, and over adjacent dense ones.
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

  numberClusters(bins, parent_, cluster_of_bin_, out_.weight);
  numberCores(bins, core_parent_, dense_, cluster_of_bin_, core_of_bin_, out_);
  assignParticles(weights, bin_of_, cluster_of_bin_, core_of_bin_, out_);
  return out_;
}

}  // namespace canopy_mcl
