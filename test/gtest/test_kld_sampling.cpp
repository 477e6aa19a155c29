// The pieces of KLD resampling: multinomial draws, the bin histogram, the particle bound.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "canopy_mcl/kld_sampling.h"

using namespace canopy_mcl;

TEST(AliasSampler, DrawsEachIndexInProportionToItsWeight) {
  const std::vector<double> w = {0.0, 1.0, 2.0, 7.0, 0.5, 0.0, 9.5};  // sum 20
  AliasSampler s;
  s.build(w);
  std::mt19937_64 rng(3);
  std::vector<int> count(w.size(), 0);
  const int n = 200000;
  for (int i = 0; i < n; ++i) ++count[s.draw(rng)];
  for (size_t i = 0; i < w.size(); ++i) {
    const double p = w[i] / 20.0;
    const double sd = std::sqrt(n * p * (1 - p));
    EXPECT_NEAR(count[i], n * p, 5 * sd + 1) << "index " << i;  // zero weight: never drawn
  }
}

TEST(AliasSampler, RejectsWeightsThatAreNotADistribution) {
  AliasSampler s;
  EXPECT_THROW(s.build({}), std::invalid_argument);
  EXPECT_THROW(s.build({0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(s.build({1.0, -1.0}), std::invalid_argument);
  EXPECT_THROW(s.build({1.0, NAN}), std::invalid_argument);
}

TEST(KldBins, CountsDistinctBinsAndStartsAfreshOnReset) {
  KldBins bins;
  bins.reset(4);  // fewer than inserted below: it must grow
  int fresh = 0;
  for (int i = 0; i < 1000; ++i) fresh += bins.insert(0.05 * i, -0.3, 0.1, 0.5, 0.17);
  EXPECT_EQ(fresh, 100);  // 50 m of x in 0.5 m bins
  EXPECT_EQ(bins.size(), 100u);
  EXPECT_FALSE(bins.insert(0.2, -0.3, 0.1, 0.5, 0.17));
  EXPECT_TRUE(bins.insert(0.2, -0.3, -0.1, 0.5, 0.17));  // another heading bin
  EXPECT_TRUE(bins.insert(0.2, 0.3, 0.1, 0.5, 0.17));    // another y bin
  bins.reset(4);
  EXPECT_EQ(bins.size(), 0u);
  EXPECT_TRUE(bins.insert(0.2, -0.3, 0.1, 0.5, 0.17));
}

TEST(KldParticleBound, FollowsFoxsFormulaAndItsLimits) {
  // Fox 2003 / amcl: n = (k-1)/(2 err) * (1 - 2/(9(k-1)) + sqrt(2/(9(k-1))) z)^3
  const double k = 100, err = 0.01, z = 3.0, b = 2 / (9 * (k - 1));
  const double expected = std::ceil((k - 1) / (2 * err) * std::pow(1 - b + std::sqrt(b) * z, 3));
  EXPECT_EQ(kldParticleBound(100, err, z, 100000), static_cast<size_t>(expected));
  EXPECT_EQ(kldParticleBound(100, err, z, 500), 500u);  // capped at max_particles
  EXPECT_EQ(kldParticleBound(1, err, z, 777), 777u);    // one bin: no bound yet
  EXPECT_LT(kldParticleBound(10, err, z, 100000), kldParticleBound(1000, err, z, 100000));
}

// Resampling stops binning once the bound reaches max_particles, which is exact only while no
// later bin can lower it: check the claim over the quantiles it is made for, and that it is
// false beyond them (so the test can tell).
TEST(KldParticleBound, GrowsWithTheBinsWhereResamplingReliesOnIt) {
  const size_t no_cap = static_cast<size_t>(1e15);
  for (const double z : {0.0, 0.99, 2.33, 3.0, 5.0, 6.1}) {
    ASSERT_TRUE(kldBoundGrowsWithBins(z)) << "z " << z;
    for (size_t k = 2; k < 200000; ++k)
      ASSERT_LE(kldParticleBound(k, 0.01, z, no_cap), kldParticleBound(k + 1, 0.01, z, no_cap))
          << "z " << z << ", k " << k;
  }
  EXPECT_FALSE(kldBoundGrowsWithBins(7.0));
  EXPECT_FALSE(kldBoundGrowsWithBins(-1.0));
  EXPECT_GT(kldParticleBound(2, 0.01, 7.0, no_cap), kldParticleBound(3, 0.01, 7.0, no_cap));
}
