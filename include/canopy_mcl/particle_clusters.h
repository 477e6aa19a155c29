// Clusters of a particle set, as amcl's pf_cluster_stats: particles binned on the KLD histogram
// (x, y, heading), a cluster is a 26-connected group of occupied bins, headings wrapping around.
// Also the clusters' dense cores: 26-connected groups of the bins holding at least the mean
// weight of an occupied bin. During a global search the occupied bins join into a few sprawling
// clusters, and the place where the particles gather is a core inside one of them.
//
// By sorting rather than hashing: the bins are numbered along one sorted key, so that the 13
// neighbour directions are 4 merge passes over the sorted keys. At 20000 particles spread
// over an orchard (a global search: nearly one bin per particle) this is several times faster
// than 13 hash lookups per bin (bench_localizer, BM_Clusters).
#pragma once

#include <mrpt/math/TPose2D.h>

#include <cstdint>
#include <utility>
#include <vector>

namespace canopy_mcl {

struct ParticleClusters {
  std::vector<int> of_particle;  // cluster number of each particle
  std::vector<double> weight;    // summed particle weight of each cluster
  std::vector<int> core_of_particle;  // core number of each particle, -1 outside every core
  std::vector<double> core_weight;    // summed particle weight of each core
  std::vector<int> cluster_of_core;   // the cluster each core lies in
};

class ParticleClusterer {
 public:
  ParticleClusterer(double bin_xy, double bin_phi);

  // Weights are linear (not log) and >= 0. The result stays valid until the next call.
  const ParticleClusters& cluster(const std::vector<mrpt::math::TPose2D>& poses,
                                  const std::vector<double>& weights);

 private:
  // Rem's union with splicing: every parent is at most its bin's index (a tree's root is its
  // smallest bin), and it stops where the two paths meet instead of walking to the roots (long
  // walks over a search's spread particles, BM_Clusters/2).
  static void unite(int* parent, int a, int b) {
    while (parent[a] != parent[b]) {
      if (parent[a] < parent[b]) std::swap(a, b);
      if (a == parent[a]) {
        parent[a] = parent[b];
        return;
      }
      const int up = parent[a];
      parent[a] = parent[b];
      a = up;
    }
  }
  // Calls f(a, b) once for each pair of adjacent occupied bins (of the first `bins` keys).
  template <class F>
  void forEachAdjacentPair(int bins, F f) const;

  double bin_xy_, bin_phi_;
  std::int64_t phi_lo_, phi_bins_;  // heading bins: phi_lo_ .. phi_lo_ + phi_bins_ - 1
  // Scratch kept between calls: no allocation per update.
  std::vector<std::int64_t> bx_, by_, bp_;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order_, scratch_;  // (bin key, particle)
  std::vector<std::uint64_t> bin_key_;  // sorted, one per occupied bin (then 3 sentinels)
  // the occupied bins of the first and of the last heading bin (they touch), in key order
  std::vector<int> first_heading_bins_, last_heading_bins_;
  std::vector<int> bin_of_, parent_, cluster_of_bin_;
  std::vector<int> core_parent_, core_of_bin_;
  std::vector<double> bin_weight_;
  std::vector<char> dense_;
  std::uint64_t ny_ = 0, np_ = 0;
  ParticleClusters out_;
};

}  // namespace canopy_mcl
