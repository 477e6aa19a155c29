// Particle clusters (the estimate's heaviest hypothesis): checked against a plain reference that
// compares every pair of occupied bins.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <stdexcept>
#include <tuple>
#include <vector>

#include "canopy_mcl/particle_clusters.h"

using namespace canopy_mcl;
using mrpt::math::TPose2D;

namespace {
constexpr double kXY = 0.5, kPhi = 10 * M_PI / 180;

// Cluster number per particle by brute force: bins adjacent when every coordinate differs by at
// most one, headings compared modulo the number of heading bins.
std::vector<int> reference(const std::vector<TPose2D>& poses) {
  const long phi_bins = static_cast<long>(std::ceil(2 * M_PI / kPhi));
  const long phi_lo = static_cast<long>(std::floor(-M_PI / kPhi));
  std::map<std::tuple<long, long, long>, int> bins;
  std::vector<int> bin_of;
  for (const auto& p : poses) {
    long b = (static_cast<long>(std::floor(p.phi / kPhi)) - phi_lo) % phi_bins;
    if (b < 0) b += phi_bins;
    const auto key = std::make_tuple(static_cast<long>(std::floor(p.x / kXY)),
                                     static_cast<long>(std::floor(p.y / kXY)), b);
    bin_of.push_back(bins.emplace(key, static_cast<int>(bins.size())).first->second);
  }
  std::vector<std::tuple<long, long, long>> coord(bins.size());
  for (const auto& [k, id] : bins) coord[id] = k;
  std::vector<int> label(bins.size());
  for (size_t i = 0; i < label.size(); ++i) label[i] = static_cast<int>(i);
  for (bool changed = true; changed;) {  // propagate the smallest label until nothing changes
    changed = false;
    for (size_t a = 0; a < coord.size(); ++a)
      for (size_t b = 0; b < coord.size(); ++b) {
        const auto [ax, ay, ap] = coord[a];
        const auto [bx, by, bp] = coord[b];
        const long dp = std::abs(ap - bp);
        if (std::abs(ax - bx) <= 1 && std::abs(ay - by) <= 1 && (dp <= 1 || dp == phi_bins - 1) &&
            label[b] < label[a])
          label[a] = label[b], changed = true;
      }
  }
  std::vector<int> out;
  for (int b : bin_of) out.push_back(label[b]);
  return out;
}

// The same partition: particles together in one are together in the other.
void expectSamePartition(const std::vector<int>& a, const std::vector<int>& b) {
  ASSERT_EQ(a.size(), b.size());
  std::map<int, int> ab, ba;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(ab.emplace(a[i], b[i]).first->second, b[i]) << "particle " << i;
    EXPECT_EQ(ba.emplace(b[i], a[i]).first->second, a[i]) << "particle " << i;
  }
}
}  // namespace

TEST(ParticleClusters, MatchTheBruteForceReferenceOnRandomSets) {
  std::mt19937_64 rng(7);
  ParticleClusterer clusterer(kXY, kPhi);
  for (int trial = 0; trial < 20; ++trial) {
    // Blobs of several sizes plus scattered particles, headings across the +-pi seam.
    std::vector<TPose2D> poses;
    std::normal_distribution<double> n01(0, 1);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int blob = 0; blob < 4; ++blob) {
      const double cx = 10 * u(rng), cy = 10 * u(rng), cp = M_PI * u(rng), s = 0.2 + 0.5 * blob;
      for (int k = 0; k < 60; ++k) {
        double phi = cp + 0.3 * n01(rng);
        phi = std::atan2(std::sin(phi), std::cos(phi));
        poses.emplace_back(cx + s * n01(rng), cy + s * n01(rng), phi);
      }
    }
    for (int k = 0; k < 100; ++k) poses.emplace_back(15 * u(rng), 15 * u(rng), M_PI * u(rng));
    poses.emplace_back(0.1, 0.1, M_PI);  // exactly on the seam
    poses.emplace_back(0.1, 0.1, -M_PI + 1e-9);
    const std::vector<double> w(poses.size(), 1.0);
    const ParticleClusters& c = clusterer.cluster(poses, w);
    expectSamePartition(c.of_particle, reference(poses));
  }
}

TEST(ParticleClusters, SumTheWeightsOfEachCluster) {
  ParticleClusterer clusterer(kXY, kPhi);
  // Two groups far apart; in the first, adjacent bins in x and across the heading seam.
  const std::vector<TPose2D> poses = {{0.1, 0.1, 3.1}, {0.6, 0.1, -3.1}, {0.6, 0.1, -3.1}, {20, 20, 0}};
  const std::vector<double> w = {1.0, 2.0, 0.5, 4.0};
  const ParticleClusters& c = clusterer.cluster(poses, w);
  ASSERT_EQ(c.weight.size(), 2u);
  EXPECT_EQ(c.of_particle[0], c.of_particle[1]);
  EXPECT_EQ(c.of_particle[1], c.of_particle[2]);
  EXPECT_NE(c.of_particle[0], c.of_particle[3]);
  EXPECT_DOUBLE_EQ(c.weight[c.of_particle[0]], 3.5);
  EXPECT_DOUBLE_EQ(c.weight[c.of_particle[3]], 4.0);
}

TEST(ParticleClusters, RejectBadInput) {
  EXPECT_THROW(ParticleClusterer(0, kPhi), std::invalid_argument);
  ParticleClusterer clusterer(kXY, kPhi);
  EXPECT_THROW(clusterer.cluster({{0, 0, 0}}, {}), std::invalid_argument);
  EXPECT_THROW(clusterer.cluster({{NAN, 0, 0}}, {1.0}), std::invalid_argument);
  EXPECT_TRUE(clusterer.cluster({}, {}).weight.empty());
}

TEST(ParticleClusters, FindTheDenseCoreInsideASprawlingCluster) {
  // A global search: one particle per bin over a 20 m x 20 m block (all one cluster), and a
  // place where 200 particles gather in about two bins. The core is that place alone.
  ParticleClusterer clusterer(kXY, kPhi);
  std::vector<TPose2D> poses;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) poses.emplace_back(0.25 + 0.5 * i, 0.25 + 0.5 * j, 0.05);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 0.1);
  for (int k = 0; k < 200; ++k) poses.emplace_back(12.5 + n(rng), 7.5 + n(rng), 0.05);
  const std::vector<double> w(poses.size(), 1.0);
  const ParticleClusters& c = clusterer.cluster(poses, w);
  ASSERT_EQ(c.weight.size(), 1u);  // amcl's clusters: everything joined
  ASSERT_FALSE(c.core_weight.empty());
  const int best = static_cast<int>(std::max_element(c.core_weight.begin(), c.core_weight.end()) - c.core_weight.begin());
  EXPECT_EQ(c.cluster_of_core[best], 0);
  for (size_t i = 1600; i < poses.size(); ++i) EXPECT_EQ(c.core_of_particle[i], best) << i;
  int background_in_core = 0;
  for (size_t i = 0; i < 1600; ++i) background_in_core += c.core_of_particle[i] == best;
  EXPECT_LE(background_in_core, 9);  // at most the bins under the place
  EXPECT_GE(c.core_weight[best], 200);
  EXPECT_LE(c.core_weight[best], 209);
}

TEST(ParticleClusters, ACompactSetIsItsOwnCore) {
  // Once converged, the core is the cluster without the bins lighter than the mean bin.
  ParticleClusterer clusterer(kXY, kPhi);
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0, 0.25);
  std::vector<TPose2D> poses;
  for (int k = 0; k < 2000; ++k) poses.emplace_back(5 + n(rng), 5 + n(rng), 0.3 * n(rng));
  const std::vector<double> w(poses.size(), 1.0);
  const ParticleClusters& c = clusterer.cluster(poses, w);
  ASSERT_EQ(c.weight.size(), 1u);
  double heaviest = 0;
  for (double v : c.core_weight) heaviest = std::max(heaviest, v);
  EXPECT_GT(heaviest, 0.6 * 2000);
}
