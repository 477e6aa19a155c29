// Clusters of a particle set, as amcl's pf_cluster_stats: particles binned on the KLD histogram
// (x, y, heading), a cluster is a 26-connected group of occupied bins, headings wrapping around.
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
};

class ParticleClusterer {
 public:
  ParticleClusterer(double bin_xy, double bin_phi);

  // Weights are linear (not log) and >= 0. The result stays valid until the next call.
  const ParticleClusters& cluster(const std::vector<mrpt::math::TPose2D>& poses,
                                  const std::vector<double>& weights);

 private:
  int root(int b);
  void unite(int a, int b) { parent_[root(a)] = root(b); }

  double bin_xy_, bin_phi_;
  std::int64_t phi_lo_, phi_bins_;  // heading bins: phi_lo_ .. phi_lo_ + phi_bins_ - 1
  // Scratch kept between calls: no allocation per update.
  std::vector<std::int64_t> bx_, by_, bp_;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order_, scratch_;  // (bin key, particle)
  std::vector<std::uint64_t> bin_key_;                          // sorted, one per occupied bin
  std::vector<int> bin_of_, parent_, cluster_of_bin_;
  ParticleClusters out_;
};

}  // namespace canopy_mcl
