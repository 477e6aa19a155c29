// The resamplers (resampler.h): amcl's KLD resampling after the weighting, and MRPT's KLD step before it.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/kld_sampling.h"
#include "canopy_mcl/likelihood_field.h"
#include "canopy_mcl/virtual_scanner.h"
#include "free_space.h"
#include "mrpt_filter.h"
#include "particle_weights.h"
#include "resampler.h"
#include "sensor_model.h"

using namespace canopy_mcl;
using mrpt::math::TPose2D;

namespace {

constexpr double kRes = 0.1;

// 30 x 30 m: crowns of 1.2 m radius every 4 m along rows 5 m apart (along x).
CanopyMap orchardMap(cv::Mat& mask) {
  mask = cv::Mat::zeros(300, 300, CV_8UC1);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 8; ++j)
      cv::circle(mask, cv::Point(static_cast<int>((2.0 + 4.0 * j) / kRes), static_cast<int>((2.5 + 5.0 * i) / kRes)),
                 static_cast<int>(1.2 / kRes), 255, -1);
  return buildCanopyMap(mask, kRes);
}

LocalizerParams counts(int min_particles, int max_particles) {
  LocalizerParams p;
  p.min_particles = min_particles;
  p.max_particles = max_particles;
  return p;
}

// `n` particles around `at` with a spread of `std` (m; a tenth of it in heading), with uneven weights.
void scatter(MrptFilter& f, size_t n, const TPose2D& at, double std, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  f.m_particles.resize(n);
  for (auto& q : f.m_particles) {
    q.d = TPose2D(at.x + std * n01(rng), at.y + std * n01(rng), at.phi + 0.1 * std * n01(rng));
    q.log_w = -0.5 * std::abs(n01(rng));
  }
}

size_t binsOf(const Particles& ps, const LocalizerParams& p) {
  KldBins bins;
  bins.reset(ps.size());
  for (const auto& q : ps) bins.insert(q.d.x, q.d.y, q.d.phi, p.kld_bin_xy, p.kld_bin_phi);
  return bins.size();
}

}  // namespace

TEST(AmclKldResampler, TheCountIsTheKldBoundOfTheBinsItsDrawsOccupyWithinMinAndMax) {
  cv::Mat mask;
  const CanopyMap map = orchardMap(mask);
  const LocalizerParams p = counts(300, 6000);
  const FreeSpace free(map, p.initial_heading_min, p.initial_heading_max);
  MrptFilter filter(map, p);
  pcg64 rng(1);
  const auto resampler = makeResampler(p, filter, free, rng);
  std::vector<size_t> resampled;
  for (const double std : {0.01, 0.3, 1.0, 8.0}) {  // from one bin to more bins than max_particles needs
    scatter(filter, 4000, {15.25, 15.25, 0.087}, std, 3);  // the middle of a bin
    ASSERT_TRUE(resampler->resamples(true));
    resampler->resampleAfterWeighing(0.0);
    const size_t n = filter.m_particles.size(), k = binsOf(filter.m_particles, p);
    EXPECT_GE(n, 300u);
    EXPECT_LE(n, 6000u);
    EXPECT_EQ(n, std::max<size_t>(300, kldParticleBound(k, p.kld_err, p.kld_z, 6000))) << "spread " << std;
    EXPECT_EQ(resampler->randomParticles(), 0);
    for (const auto& q : filter.m_particles) ASSERT_EQ(q.log_w, 0.0);
    resampled.push_back(n);
  }
  EXPECT_LT(resampled[1], resampled[2]);  // more bins, more particles
  EXPECT_EQ(resampled[3], 6000u);
  EXPECT_EQ(resampled[0], 6000u);  // a single bin bounds nothing (amcl's pf_resample_limit)
}

TEST(AmclKldResampler, RecoveryDrawsRandomPosesInFreeCellsAtItsShare) {
  cv::Mat mask;
  const CanopyMap map = orchardMap(mask);
  LocalizerParams p = counts(500, 5000);
  p.initial_heading_min = -0.1, p.initial_heading_max = 0.1;
  const FreeSpace free(map, p.initial_heading_min, p.initial_heading_max);
  MrptFilter filter(map, p);
  pcg64 rng(2);
  const auto resampler = makeResampler(p, filter, free, rng);
  scatter(filter, 2000, {15.0, 15.0, 0.0}, 0.2, 4);
  resampler->resampleAfterWeighing(0.3);
  const size_t n = filter.m_particles.size();
  const int random = resampler->randomParticles();
  EXPECT_NEAR(random, 0.3 * n, 4 * std::sqrt(0.3 * 0.7 * n));
  // the random ones spread over the map; every one on a free cell, heading in the range
  int far = 0;
  for (const auto& q : filter.m_particles) far += std::hypot(q.d.x - 15.0, q.d.y - 15.0) > 3.0;
  EXPECT_NEAR(far, random, 0.1 * random);
  scatter(filter, 2000, {15.0, 15.0, 0.0}, 0.2, 5);
  resampler->resampleAfterWeighing(1.0);  // lost: every draw random
  EXPECT_EQ(resampler->randomParticles(), static_cast<int>(filter.m_particles.size()));
  for (const auto& q : filter.m_particles) {
    ASSERT_TRUE(free.isFree(q.d.x, q.d.y)) << q.d.x << ", " << q.d.y;
    ASSERT_GE(q.d.phi, -0.1);
    ASSERT_LE(q.d.phi, 0.1);
  }
}

TEST(AmclKldResampler, SelectiveResamplingWaitsForDegenerateWeights) {
  cv::Mat mask;
  const CanopyMap map = orchardMap(mask);
  LocalizerParams p = counts(100, 1000);
  p.selective_resampling = true;
  const FreeSpace free(map, p.initial_heading_min, p.initial_heading_max);
  MrptFilter filter(map, p);
  pcg64 rng(3);
  const auto resampler = makeResampler(p, filter, free, rng);
  scatter(filter, 1000, {15.0, 15.0, 0.0}, 0.5, 6);
  for (auto& q : filter.m_particles) q.log_w = 0;
  EXPECT_FALSE(resampler->resamples(true));  // even weights: N_eff = N
  for (size_t i = 0; i < filter.m_particles.size(); ++i) filter.m_particles[i].log_w = i < 100 ? 0.0 : -20.0;
  EXPECT_TRUE(resampler->resamples(true));  // N_eff about 100
  EXPECT_FALSE(resampler->resamples(false));  // not due
}

TEST(MrptKldResampler, RandomParticlesJoinBeforeItsKldStepResamplesAndWeighs) {
  cv::Mat mask;
  const CanopyMap map = orchardMap(mask);
  LocalizerParams p = counts(200, 3000);
  p.resampler = KldResampler::kMrpt;
  seedMrptGenerator(p.seed);
  const FreeSpace free(map, p.initial_heading_min, p.initial_heading_max);
  const LikelihoodField field(map, p.laser);
  MrptFilter filter(map, p);
  pcg64 rng(4);
  const auto resampler = makeResampler(p, filter, free, rng);
  const auto sensor = makeSensorModel(p, field, filter);
  const TPose2D truth(14.0, 15.0, 0.0);
  const VirtualScan s = VirtualScanner().scan(mask, {truth.x / kRes - 0.5, mask.rows - truth.y / kRes - 0.5}, kRes);
  Scan scan{s.ranges, s.angle_min, s.angle_increment, s.range_max};
  sensor->prepare(scan, inRobotFrame(selectBeams(scan.ranges, scan.angle_min, scan.angle_increment, scan.range_max,
                                                 p.laser.max_beams), scan.mounting));
  scatter(filter, 1000, truth, 0.3, 7);
  PriorWeights prior;
  prior.total = linearWeights(filter.m_particles, prior.w);
  // not due: weighs only
  EXPECT_GT(resampler->weigh(false, 0.5, *sensor, prior), 0.0);
  EXPECT_EQ(filter.m_particles.size(), 1000u);
  EXPECT_EQ(resampler->randomParticles(), 0);
  EXPECT_FALSE(resampler->resamples(false));
  // due: ceil(0.25 n) random particles join, then MRPT's KLD step draws a new set and weighs it
  scatter(filter, 1000, truth, 0.3, 8);
  prior.total = linearWeights(filter.m_particles, prior.w);
  EXPECT_GT(resampler->weigh(true, 0.25, *sensor, prior), 0.0);
  EXPECT_EQ(resampler->randomParticles(), 250);
  EXPECT_TRUE(resampler->resamples(true));
  const size_t n = filter.m_particles.size();
  EXPECT_GE(n, 200u);
  EXPECT_LE(n, 3000u);
  double max_log = -INFINITY;
  int far = 0;
  for (const auto& q : filter.m_particles) max_log = std::max(max_log, q.log_w), far += std::hypot(q.d.x - truth.x, q.d.y - truth.y) > 3.0;
  EXPECT_EQ(max_log, 0.0);  // MRPT's step normalised the weights
  EXPECT_GT(far, 0.1 * n);  // the random particles hold a quarter of the weight: drawn about as often
  EXPECT_LT(far, 0.4 * n);
}
