// The particles' weights (particle_weights.h): linear weights, the normalisation, the degeneracy test.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "particle_weights.h"

using namespace canopy_mcl;

namespace {

Particles withLogWeights(const std::vector<double>& log_w) {
  Particles ps(log_w.size());
  for (size_t i = 0; i < log_w.size(); ++i) ps[i].log_w = log_w[i];
  return ps;
}

std::vector<double> randomLogWeights(size_t n, double offset) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n01(0, 1);
  std::vector<double> log_w(n);
  for (double& v : log_w) v = offset + 30.0 * n01(rng);
  return log_w;
}

}  // namespace

TEST(LinearWeights, TheLargestIsOneAndTheSumIsReturned) {
  const Particles ps = withLogWeights({-3.0, 2.0, 2.0 - std::log(2.0), -200.0});
  std::vector<double> w;
  const double total = linearWeights(ps, w);
  ASSERT_EQ(w.size(), 4u);
  EXPECT_EQ(w[1], 1.0);
  EXPECT_NEAR(w[2], 0.5, 1e-7);  // a float's exp
  EXPECT_NEAR(w[0], std::exp(-5.0), 1e-9);
  EXPECT_EQ(w[3], 0.0);  // far below the largest: 0
  EXPECT_DOUBLE_EQ(total, w[0] + w[1] + w[2] + w[3]);
  // a resampled set: all equal, every weight exactly 1
  EXPECT_EQ(linearWeights(withLogWeights(std::vector<double>(1500, -7.25)), w), 1500.0);
  for (double v : w) ASSERT_EQ(v, 1.0);
}

TEST(NormaliseLogWeights, TheLargestBecomesZeroAndNormalisedWeightsStayBitForBit) {
  Particles ps = withLogWeights(randomLogWeights(3000, 55.0));
  normaliseLogWeights(ps);
  double largest = -INFINITY;
  for (const auto& p : ps) largest = std::max(largest, p.log_w);
  EXPECT_EQ(largest, 0.0);
  // on weights MRPT's step has normalised already: no bit changes
  const Particles before = ps;
  normaliseLogWeights(ps);
  for (size_t i = 0; i < ps.size(); ++i) ASSERT_EQ(ps[i].log_w, before[i].log_w);
}

TEST(ParticleWeights, AnyThreadCountGivesTheSameBits) {
  const std::vector<double> log_w = randomLogWeights(5000, -12.0);  // ten blocks of particles, the last partial
  Particles one = withLogWeights(log_w), three = withLogWeights(log_w);
  std::vector<double> w1, w3;
  EXPECT_EQ(linearWeights(one, w1, 1), linearWeights(three, w3, 3));
  EXPECT_EQ(w1, w3);
  normaliseLogWeights(one, 1);
  normaliseLogWeights(three, 3);
  for (size_t i = 0; i < log_w.size(); ++i) ASSERT_EQ(one[i].log_w, three[i].log_w);
}

TEST(WeightsDegenerate, IsAmclsTestOfTheEffectiveSampleSize) {
  std::vector<double> scratch;
  EXPECT_FALSE(weightsDegenerate(withLogWeights(std::vector<double>(100, 0.0)), scratch));  // N_eff = N
  std::vector<double> log_w(100, -50.0);
  for (int i = 0; i < 49; ++i) log_w[i] = 0.0;
  EXPECT_TRUE(weightsDegenerate(withLogWeights(log_w), scratch));  // N_eff 49 < N / 2
  for (int i = 49; i < 52; ++i) log_w[i] = 0.0;
  EXPECT_FALSE(weightsDegenerate(withLogWeights(log_w), scratch));  // N_eff 52
}
