// The pose estimate of a particle set (pose_estimator.h): the heaviest place's, with its spread and weight share.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "particle_weights.h"
#include "pose_estimator.h"

using namespace canopy_mcl;
using mrpt::math::TPose2D;

namespace {

// `n` particles of log weight `log_w` around `at`, `std` m apart (a tenth of it in heading), appended to `ps`.
void addPlace(Particles& ps, size_t n, const TPose2D& at, double std, double log_w, std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0, 1);
  for (size_t i = 0; i < n; ++i) {
    ps.emplace_back();
    ps.back().d = TPose2D(at.x + std * n01(rng), at.y + std * n01(rng), at.phi + 0.1 * std * n01(rng));
    ps.back().log_w = log_w;
  }
}

}  // namespace

TEST(PoseEstimator, TheEstimateIsTheHeaviestPlacesAndConvergedWhenItHoldsNearlyAll) {
  const PoseEstimator estimator(0.5, 10 * M_PI / 180);
  std::mt19937_64 rng(1);
  Particles ps;
  addPlace(ps, 940, {10.0, 5.0, 0.3}, 0.1, 0.0, rng);
  addPlace(ps, 60, {20.0, -5.0, -1.0}, 0.1, 0.0, rng);
  const PoseEstimate e = estimator.estimate(ps);
  EXPECT_NEAR(e.mean.x, 10.0, 0.02);
  EXPECT_NEAR(e.mean.y, 5.0, 0.02);
  EXPECT_NEAR(e.mean.phi, 0.3, 0.01);
  EXPECT_EQ(e.particles, 1000);
  EXPECT_NEAR(e.effective_sample_size, 1000.0, 1e-6);
  EXPECT_NEAR(e.cluster_weight, 0.94, 0.01);
  EXPECT_EQ(e.clusters, 2);
  EXPECT_TRUE(e.converged);
  EXPECT_NEAR(e.covariance(0, 0), 0.01, 0.003);  // the place's spread, 0.1 m
}

TEST(PoseEstimator, TwoEvenPlacesAreNotConvergedAndTheWeightsDecide) {
  const PoseEstimator estimator(0.5, 10 * M_PI / 180);
  std::mt19937_64 rng(2);
  Particles ps;
  addPlace(ps, 500, {10.0, 5.0, 0.0}, 0.1, -1.0, rng);
  addPlace(ps, 500, {0.0, 5.0, 0.0}, 0.1, 0.0, rng);  // e times heavier
  const PoseEstimate e = estimator.estimate(ps);
  EXPECT_NEAR(e.mean.x, 0.0, 0.02);
  EXPECT_NEAR(e.cluster_weight, 1.0 / (1.0 + std::exp(-1.0)), 0.01);
  EXPECT_EQ(e.clusters, 2);
  EXPECT_FALSE(e.converged);
  // the whole set's position spread: about the distance between the places, weighted
  const double p = 1.0 / (1.0 + std::exp(-1.0));
  EXPECT_NEAR(estimator.positionSpread(ps), 10.0 * std::sqrt(p * (1 - p)), 0.05);
}

TEST(PoseEstimator, AnEmptySetHasNoEstimate) {
  const PoseEstimator estimator(0.5, 0.17);
  const PoseEstimate e = estimator.estimate(Particles{});
  EXPECT_EQ(e.particles, 0);
  EXPECT_FALSE(e.converged);
  EXPECT_EQ(estimator.positionSpread(Particles{}), INFINITY);
}
