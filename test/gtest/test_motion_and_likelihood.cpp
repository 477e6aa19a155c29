// Motion models (amcl's four) and amcl-style likelihood field.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include "canopy_mcl/float_math.h"
#include "canopy_mcl/likelihood_field.h"
#include "canopy_mcl/motion_model.h"
#include "canopy_mcl/ziggurat.h"
#include "beam_sum.h"

using namespace canopy_mcl;
using mrpt::math::TPose2D;

MotionParams noiseless(OdomModel type) {
  MotionParams p;
  p.type = type;
  p.alpha1 = p.alpha2 = p.alpha3 = p.alpha4 = p.alpha5 = 0;
  return p;
}

TEST(OmniMotionModel, WithoutNoiseEveryParticleMovesByTheIncrementInItsOwnFrame) {
  MotionModel m(noiseless(OdomModel::kOmniCorrected));
  m.setIncrement({1, 1, 0}, {2, 1, 0.1});  // 1 m forward in odom, +0.1 rad
  std::mt19937_64 rng(1);
  TPose2D a{0, 0, 0}, b{5, 5, M_PI / 2};
  m.sample(a, rng);
  m.sample(b, rng);
  const double tol = 1e-6;  // m: the step's direction comes from float sine and cosine (1e-7)
  EXPECT_NEAR(a.x, 1, tol);
  EXPECT_NEAR(a.y, 0, tol);
  EXPECT_NEAR(a.phi, 0.1, 1e-12);
  EXPECT_NEAR(b.x, 5, tol);  // facing +y: forward is +y
  EXPECT_NEAR(b.y, 6, tol);
  EXPECT_NEAR(b.phi, M_PI / 2 + 0.1, 1e-12);
}

// Spread of 200000 particles after one increment: (mean, sd) of x, y and phi.
struct Spread {
  double mx, sx, sy, sphi;
};
Spread spreadAfter(const MotionParams& p, const TPose2D& to) {
  MotionModel m(p);
  m.setIncrement({0, 0, 0}, to);
  std::mt19937_64 rng(2);
  double sx = 0, sxx = 0, sy = 0, syy = 0, sp = 0, spp = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    TPose2D q{0, 0, 0};
    m.sample(q, rng);
    sx += q.x, sxx += q.x * q.x, sy += q.y, syy += q.y * q.y, sp += q.phi, spp += q.phi * q.phi;
  }
  auto sd = [&](double s, double ss) { return std::sqrt(ss / n - (s / n) * (s / n)); };
  return {sx / n, sd(sx, sxx), sd(sy, syy), sd(sp, spp)};
}

TEST(OmniMotionModel, NoiseSpreadMatchesTheAlphas) {
  MotionParams p;  // paper's alphas, omni-corrected
  const Spread s = spreadAfter(p, {0.5, 0, 0});  // 0.5 m straight
  EXPECT_NEAR(s.mx, 0.5, 0.002);
  EXPECT_NEAR(s.sx, std::sqrt(p.alpha3) * 0.5, 0.003);    // translation
  EXPECT_NEAR(s.sy, std::sqrt(p.alpha5) * 0.5, 0.003);    // strafe
  EXPECT_NEAR(s.sphi, std::sqrt(p.alpha2) * 0.5, 0.003);  // rotation from translation
}

TEST(StandardNormal, DrawsTheStandardNormalDistributionTailsIncluded) {
  std::mt19937_64 rng(3);
  const StandardNormal normal;
  const int n = 4000000;
  double sum = 0, sq = 0, fourth = 0;
  int beyond2 = 0, beyond_r = 0;  // r = 3.4426: the ziggurat's tail starts there
  for (int i = 0; i < n; ++i) {
    const double x = normal(rng);
    sum += x, sq += x * x, fourth += x * x * x * x;
    beyond2 += std::abs(x) > 2, beyond_r += std::abs(x) > 3.442619855899;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.002);
  EXPECT_NEAR(sq / n, 1.0, 0.003);
  EXPECT_NEAR(fourth / n, 3.0, 0.02);
  EXPECT_NEAR(beyond2 / double(n), 0.04550, 0.0006);     // 2 (1 - Phi(2)); ~6 sigma of the count
  EXPECT_NEAR(beyond_r / double(n), 5.763e-4, 0.8e-4);   // ~6 sigma of the count
}

TEST(MotionModel, RejectsBadAlphasAndModels) {
  MotionParams p;
  p.alpha3 = -0.1;
  EXPECT_THROW(MotionModel{p}, std::invalid_argument);
  p.alpha3 = NAN;
  EXPECT_THROW(MotionModel{p}, std::invalid_argument);
  p.alpha3 = 0.1;
  p.type = static_cast<OdomModel>(7);
  EXPECT_THROW(MotionModel{p}, std::invalid_argument);
  EXPECT_NEAR(angleDiff(M_PI - 0.1, -M_PI + 0.1), -0.2, 1e-12);
}

namespace {
// 20 m x 10 m map at 0.05 m/px with one round canopy of radius 1 m centred at (10, 5).
CanopyMap discMap() {
  cv::Mat mask = cv::Mat::zeros(200, 400, CV_8UC1);
  cv::circle(mask, {200, 100}, 20, 255, cv::FILLED);
  return buildCanopyMap(mask, 0.05);
}

// A 360-beam scan from (7, 5) facing +x: it sees discMap's near side at 2 m.
ScanBeams discScanFrom7() {
  std::vector<float> ranges(360, INFINITY);
  const double inc = 2 * M_PI / 360, amin = -M_PI + inc / 2;
  for (int i = 0; i < 360; ++i) {
    const double a = amin + i * inc, b = (7 - 10) * std::cos(a), c = (7 - 10) * (7 - 10) - 1.0;
    if (b * b - c >= 0 && -b - std::sqrt(b * b - c) > 0) ranges[i] = -b - std::sqrt(b * b - c);
  }
  return selectBeams(ranges, amin, inc, 6.5f, 360);
}
}  // namespace

TEST(LikelihoodField, DistanceIsToTheCanopiesEdge) {
  const LikelihoodField f(discMap());
  EXPECT_NEAR(f.distance(10.0, 5.0 + 2.0), 1.0, 0.08);   // 1 m outside a 1 m radius disc
  EXPECT_NEAR(f.distance(10.0, 5.0), 1.0, 0.08);         // inside, the depth: the centre 1 m
  EXPECT_NEAR(f.distance(1.0, 1.0), 2.0, 1e-6);          // capped at max_dist
  EXPECT_NEAR(f.distance(-5.0, 1.0), 2.0, 1e-6);         // outside the map
}

TEST(LikelihoodField, AnEndPointInsideACanopyIsOffAsMuchAsOneOutside) {
  // A straight canopy edge: the canopy fills columns 200-299, x 10-15 m at 0.05 m/px; a ray
  // stops on the edge at x = 10 m. Each cell holds its centre's distance from the edge, on
  // either side. amcl's distance to the nearest occupied cell is 0 across the whole 3 px
  // outline, so a beam could sink 2 px into it for free but not 2 px out of it, and with more
  // beams on the nearer canopies the posterior leaned towards them.
  cv::Mat mask = cv::Mat::zeros(200, 400, CV_8UC1);
  mask(cv::Rect(200, 0, 100, 200)).setTo(255);
  const LikelihoodField f(buildCanopyMap(mask, 0.05));
  for (int k = 0; k < 10; ++k) {
    const double d = (k + 0.5) * 0.05;  // the k-th cell's centre from the edge
    EXPECT_NEAR(f.distance(10.0 + d, 5.0), d, 0.01) << k << " cells inside";
    EXPECT_NEAR(f.distance(10.0 - d, 5.0), d, 0.01) << k << " cells outside";
  }
}

TEST(LikelihoodField, TheTruePoseOutweighsAShiftedOne) {
  const LikelihoodField f(discMap());
  const ScanBeams beams = discScanFrom7();
  EXPECT_GT(beams.size(), 5);
  const double at_truth = f.weight({7, 5, 0}, beams);
  EXPECT_GT(at_truth, f.weight({7.5, 5, 0}, beams));
  EXPECT_GT(at_truth, f.weight({7, 5.5, 0}, beams));
  EXPECT_GT(at_truth, f.weight({7, 5, 0.3}, beams));
  EXPECT_NEAR(at_truth, 1.0 + beams.size() * std::pow(0.95 + 0.05 / 6.5, 3), 0.25 * beams.size());
}

TEST(LikelihoodField, AWiderSigmaStillPeaksAtTheTruthAndReachesFarther) {
  // The global search's coarse levels weigh with a wider sigma (global_search::levelSigmas): at
  // sigma_hit the same bits as the plain prepare; wider, a pose 0.6 m off still scores well
  // above a scan that fits nowhere, while the truth stays the heaviest.
  const LikelihoodField f(discMap());
  const ScanBeams beams = discScanFrom7();
  const PreparedBeams fine = f.prepare(beams), same = f.prepare(beams, f.params().sigma_hit);
  const PreparedBeams coarse = f.prepare(beams, 0.8);
  for (const mrpt::math::TPose2D& q : {mrpt::math::TPose2D(7, 5, 0), mrpt::math::TPose2D(7.6, 5.3, 0.1)})
    EXPECT_EQ(f.weight(q, fine), f.weight(q, same));
  const mrpt::math::TPose2D truth(7, 5, 0), off(7, 5.6, 0), nowhere(2, 8, 0);
  // the share of the truth's fit (above a pose where the scan fits nowhere) that `off` keeps
  const auto kept = [&](const PreparedBeams& b) {
    return (f.weight(off, b) - f.weight(nowhere, b)) / (f.weight(truth, b) - f.weight(nowhere, b));
  };
  std::printf("fit kept 0.6 m off: %.2f at sigma_hit, %.2f at 0.8 m\n", kept(fine), kept(coarse));
  EXPECT_GT(f.weight(truth, coarse), f.weight(off, coarse));
  EXPECT_GT(kept(coarse), kept(fine) + 0.3);
  EXPECT_THROW(f.prepare(beams, 0.0), std::invalid_argument);
  EXPECT_THROW(f.prepare(beams, NAN), std::invalid_argument);
}

namespace {
// `n` beams of random directions and ranges up to 6 m, as a scan of range_max 6.5 m.
ScanBeams randomBeams(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> range(0.1, 6.0);
  std::vector<float> ranges(n);
  for (auto& r : ranges) r = static_cast<float>(range(rng));
  return selectBeams(ranges, -M_PI, 2 * M_PI / n, 6.5f, n);
}
}  // namespace

TEST(LikelihoodField, WeightIsAmclsSumOfCubesAlsoForBeamsLeavingTheMap) {
  const LikelihoodField f(discMap());
  const LikelihoodFieldParams& p = f.params();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> x(-7, 27), y(-7, 17), phi(-M_PI, M_PI);  // the map is 20 x 10 m
  for (int k = 0; k < 300; ++k) {
    const ScanBeams beams = randomBeams(1 + k % 70, rng);
    const TPose2D pose{x(rng), y(rng), phi(rng)};
    double expected = 1;
    for (int i = 0; i < beams.size(); ++i) {
      const double c = std::cos(pose.phi), s = std::sin(pose.phi);
      const double d = f.distance(pose.x + c * beams.end_x[i] - s * beams.end_y[i],
                                  pose.y + s * beams.end_x[i] + c * beams.end_y[i]);
      expected += std::pow(p.z_hit * std::exp(-d * d / (2 * p.sigma_hit * p.sigma_hit)) + p.z_rand / 6.5, 3);
    }
    // the end points land in the same cells but for a few on a cell's edge (float against double)
    EXPECT_NEAR(f.weight(pose, beams), expected, 0.01 * beams.size()) << "pose " << k;
  }
}

TEST(LikelihoodField, PlainAndAvx2SumsGiveTheSameBits) {
  if (!beam_sum::useAvx2(true)) GTEST_SKIP() << "this CPU has no AVX2";
  const LikelihoodField f(discMap());
  EXPECT_TRUE(f.usesFarBlocks());  // mostly far from its one disc: the AVX2 sum's far blocks too
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> x(-3, 23), y(-3, 13), phi(-M_PI, M_PI);
  for (int k = 0; k < 2000; ++k) {
    const PreparedBeams beams = f.prepare(randomBeams(1 + k % 70, rng));  // every tail length
    const TPose2D pose{x(rng), y(rng), phi(rng)};
    beam_sum::useAvx2(false);
    const double plain = f.weight(pose, beams);
    beam_sum::useAvx2(true);
    ASSERT_EQ(plain, f.weight(pose, beams)) << "pose " << k << ", " << beams.size() << " beams";
  }
}

// A trunks-like map (small discs 5 m apart, 0.2 m across, in 40 x 30 m) is mostly far from every
// outline: the AVX2 sum reads such blocks' beams from one cell of the padding, and every weight
// stays the same bits as the plain sum's, which reads each beam's own cell. A canopies-like map
// (crowns 4 m across, 5 m apart) keeps its own cells.
TEST(LikelihoodField, TheFarBlocksOfASparseMapLeaveEveryWeightAsItWas) {
  if (!beam_sum::useAvx2(true)) GTEST_SKIP() << "this CPU has no AVX2";
  auto grid = [](int radius_px) {
    cv::Mat mask = cv::Mat::zeros(600, 800, CV_8UC1);
    for (int r = 50; r < 600; r += 100)
      for (int c = 50; c < 800; c += 100) cv::circle(mask, {c, r}, radius_px, 255, cv::FILLED);
    return buildCanopyMap(mask, 0.05);
  };
  EXPECT_FALSE(LikelihoodField(grid(40)).usesFarBlocks());
  const LikelihoodField f(grid(2));
  ASSERT_TRUE(f.usesFarBlocks());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> x(-3, 43), y(-3, 33), phi(-M_PI, M_PI);
  int near = 0;
  for (int k = 0; k < 3000; ++k) {
    const PreparedBeams beams = f.prepare(randomBeams(1 + k % 70, rng));
    const TPose2D pose{x(rng), y(rng), phi(rng)};
    beam_sum::useAvx2(false);
    const double plain = f.weight(pose, beams);
    beam_sum::useAvx2(true);
    ASSERT_EQ(plain, f.weight(pose, beams)) << "pose " << k << ", " << beams.size() << " beams";
    near += plain > 1.0 + beams.size() * beams.term_of_q[255] + 1e-6;  // some beam near a disc
  }
  EXPECT_GT(near, 1000);  // the poses test both kinds of block
}

// The particles' log weights: within float rounding of std::log over the weights' whole range
// (1 to 1 + the beams), and beyond it, and the vector version bit for bit the one-by-one one.
TEST(LikelihoodField, TheLogOfAWeightIsStdLogToFloatPrecisionOnEveryCpu) {
  std::vector<float> x;
  for (float v = 1.0f; v < 3000.0f; v *= 1.0001f) x.push_back(v);
  for (float v : {1e-30f, 1e-6f, 0.1f, 0.5f, 0.70710677f, 0.70710683f, 0.99999994f, 1.0000001f, 2.0f, 1e30f})
    x.push_back(v);
  std::vector<float> plain(x.size()), vector(x.size());
  beam_sum::useAvx2(false);
  logPositive(x.data(), plain.data(), static_cast<int>(x.size()));
  const bool avx2 = beam_sum::useAvx2(true);
  logPositive(x.data(), vector.data(), static_cast<int>(x.size()));
  for (size_t i = 0; i < x.size(); ++i) {
    const double exact = std::log(static_cast<double>(x[i]));
    // 2 float roundings of the result, and an absolute 1e-7 where log x is near 0 (x near 1)
    ASSERT_NEAR(plain[i], exact, 2.4e-7 * std::abs(exact) + 1e-7) << "x = " << x[i];
    ASSERT_EQ(plain[i], logPositive(x[i])) << "x = " << x[i];
    if (avx2) {
      ASSERT_EQ(plain[i], vector[i]) << "x = " << x[i] << ", element " << i;
    }
  }
}

// The step headings' sines and cosines: within float rounding of the exact values over every
// heading a step can have (a particle's, in (-pi, pi], plus the increment's bearing), the
// vector version bit for bit the one-by-one one, and the particle moved by either the same.
TEST(OmniMotionModel, TheStepHeadingsSineAndCosineAreExactToFloatPrecisionOnEveryCpu) {
  std::vector<float> x;
  for (float v = -8.0f; v <= 8.0f; v += 1.37e-4f) x.push_back(v);
  for (float v : {0.0f, -0.0f, 1e-30f, -1e-30f, 0.78539819f, 1.5707964f, 3.1415927f, -3.1415927f, 4.712389f})
    x.push_back(v);
  std::vector<float> s(x.size()), c(x.size()), vs(x.size()), vc(x.size());
  beam_sum::useAvx2(false);
  sinCos(x.data(), s.data(), c.data(), static_cast<int>(x.size()));
  const bool avx2 = beam_sum::useAvx2(true);
  sinCos(x.data(), vs.data(), vc.data(), static_cast<int>(x.size()));
  for (size_t i = 0; i < x.size(); ++i) {
    ASSERT_NEAR(s[i], std::sin(static_cast<double>(x[i])), 1.2e-7) << "x = " << x[i];
    ASSERT_NEAR(c[i], std::cos(static_cast<double>(x[i])), 1.2e-7) << "x = " << x[i];
    float s1, c1;
    sinCos(x[i], s1, c1);
    ASSERT_EQ(s[i], s1) << "x = " << x[i];
    ASSERT_EQ(c[i], c1) << "x = " << x[i];
    if (avx2) {
      ASSERT_EQ(s[i], vs[i]) << "x = " << x[i] << ", element " << i;
      ASSERT_EQ(c[i], vc[i]) << "x = " << x[i] << ", element " << i;
    }
  }
  // one particle at a time and a chunk at a time: the same draws and values, in every model
  for (OdomModel type : {OdomModel::kDiff, OdomModel::kOmni, OdomModel::kDiffCorrected, OdomModel::kOmniCorrected}) {
    MotionParams p;
    p.type = type;
    MotionModel m(p);
    m.setIncrement({0, 0, 0.1}, {0.15, 0.1, 0.2});
    std::vector<TPose2D> one(300), chunk;
    for (size_t i = 0; i < one.size(); ++i) one[i] = TPose2D(0.01 * i, 2, -3.1 + 0.02 * i);
    chunk = one;
    std::mt19937_64 ra(5), rb(5);
    for (auto& q : one) m.sample(q, ra);
    for (size_t first = 0; first < chunk.size(); first += MotionModel::kChunk)
      m.sampleChunk(chunk.begin() + first, std::min(MotionModel::kChunk, chunk.size() - first),
                    [](TPose2D& q) -> TPose2D& { return q; }, rb);
    for (size_t i = 0; i < one.size(); ++i) {
      ASSERT_EQ(one[i].x, chunk[i].x) << "model " << static_cast<int>(type) << ", particle " << i;
      ASSERT_EQ(one[i].y, chunk[i].y);
      ASSERT_EQ(one[i].phi, chunk[i].phi);
    }
  }
}

// amcl's diff model: rotate, drive straight, rotate, in the particle's own frame.
TEST(DiffMotionModel, WithoutNoiseEveryParticleTurnsDrivesAndTurnsInItsOwnFrame) {
  MotionModel m(noiseless(OdomModel::kDiffCorrected));
  m.setIncrement({1, 1, 0}, {2, 2, M_PI / 2});  // rot1 pi/4, sqrt(2) m, rot2 pi/4
  std::mt19937_64 rng(1);
  TPose2D a{0, 0, 0}, b{5, 5, M_PI / 2};
  m.sample(a, rng);
  m.sample(b, rng);
  EXPECT_NEAR(a.x, 1, 1e-6);
  EXPECT_NEAR(a.y, 1, 1e-6);
  EXPECT_NEAR(a.phi, M_PI / 2, 1e-12);
  EXPECT_NEAR(b.x, 4, 1e-6);  // facing +y, the step goes up and to the left
  EXPECT_NEAR(b.y, 6, 1e-6);
  EXPECT_NEAR(std::abs(b.phi), M_PI, 1e-12);
  // a turn on the spot moves no particle; driving backwards moves it backwards
  m.setIncrement({0, 0, 0}, {0.005, 0, 0.5});
  TPose2D c{1, 1, 0.2};
  m.sample(c, rng);
  EXPECT_NEAR(c.x, 1 + 0.005 * std::cos(0.2), 1e-6);  // along its own heading
  EXPECT_NEAR(c.y, 1 + 0.005 * std::sin(0.2), 1e-6);
  EXPECT_NEAR(c.phi, 0.7, 1e-12);
  m.setIncrement({0, 0, 0}, {-0.5, 0, 0});
  TPose2D d{1, 1, M_PI / 2};
  m.sample(d, rng);
  EXPECT_NEAR(d.x, 1, 1e-6);
  EXPECT_NEAR(d.y, 0.5, 1e-6);
  EXPECT_NEAR(d.phi, M_PI / 2, 1e-12);
}

TEST(DiffMotionModel, NoiseSpreadMatchesAmclsAlphas) {
  MotionParams p;
  p.type = OdomModel::kDiffCorrected;
  p.alpha1 = 0.2, p.alpha2 = 0.1, p.alpha3 = 0.3, p.alpha4 = 0.05, p.alpha5 = 5;  // alpha5: unused
  // 0.5 m straight: translation sd sqrt(alpha3) * 0.5; each turn sqrt(alpha2) * 0.5, so the
  // heading's sd is sqrt(2 alpha2) * 0.5, and the step goes along the first turn's noise
  Spread s = spreadAfter(p, {0.5, 0, 0});
  const double turn = std::sqrt(p.alpha2) * 0.5, trans = std::sqrt(p.alpha3) * 0.5;
  EXPECT_NEAR(s.mx, 0.5 * std::exp(-turn * turn / 2), 0.003);  // E[cos] of the turn
  EXPECT_NEAR(s.sphi, std::sqrt(2.0) * turn, 0.003);
  EXPECT_NEAR(s.sy, std::sqrt((0.25 + trans * trans) * (1 - std::exp(-2 * turn * turn)) / 2), 0.003);
  // a turn of 0.8 rad on the spot: the heading's sd from alpha1 (rot1 is 0 there)
  s = spreadAfter(p, {0, 0, 0.8});
  EXPECT_NEAR(s.sphi, std::sqrt(p.alpha1) * 0.8, 0.003);
  EXPECT_NEAR(s.sx, std::sqrt(p.alpha4) * 0.8, 0.003);  // translation noise from rotation
  // the plain model takes the sums as standard deviations, as amcl's does
  p.type = OdomModel::kDiff;
  s = spreadAfter(p, {0.5, 0, 0});
  EXPECT_NEAR(s.sx, p.alpha3 * 0.25, 0.002);
  EXPECT_NEAR(s.sphi, std::sqrt(2.0) * p.alpha2 * 0.25, 0.002);
}

TEST(OmniMotionModel, ThePlainModelTakesTheSumsAsStandardDeviations) {
  MotionParams p;
  p.type = OdomModel::kOmni;
  const Spread s = spreadAfter(p, {0.5, 0, 0});
  EXPECT_NEAR(s.sx, p.alpha3 * 0.25, 0.002);
  EXPECT_NEAR(s.sy, p.alpha5 * 0.25, 0.002);
  EXPECT_NEAR(s.sphi, p.alpha2 * 0.25, 0.002);
}

TEST(LikelihoodField, SelectBeamsSkipsInvalidAndKeepsAtMostMaxBeams) {
  std::vector<float> r(360, 3.0f);
  r[0] = NAN;
  r[1] = INFINITY;
  r[2] = 6.5f;  // at range_max: no return
  const ScanBeams b = selectBeams(r, -3.1f, 0.0175f, 6.5f, 30);
  EXPECT_LE(b.size(), 30);
  EXPECT_GE(b.size(), 28);
  const ScanBeams none = selectBeams(std::vector<float>(360, NAN), -3.1f, 0.0175f, 6.5f, 30);
  EXPECT_EQ(none.size(), 0);
  EXPECT_THROW(LikelihoodField(buildCanopyMap(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)), 0.1)),
               std::invalid_argument);
}

TEST(MotionModel, AnOdometryJumpIsFartherThanTheRobotCanDrive) {
  const TPose2D at(10, 5, 0);
  EXPECT_FALSE(odometryJumped(at, TPose2D(10.5, 5, 0), 0.1, 10.0));    // 5 m/s
  EXPECT_FALSE(odometryJumped(at, TPose2D(12.5, 5, 0), 0.2, 10.0));    // within the metre's slack
  EXPECT_TRUE(odometryJumped(at, TPose2D(1010, 5, 0), 0.1, 10.0));     // 1 km in a tenth of a second
  EXPECT_TRUE(odometryJumped(at, TPose2D(10, 7, 0), -1.0, 10.0));      // time going back: no distance allowed
  EXPECT_FALSE(odometryJumped(at, TPose2D(1010, 5, 0), 0.1, 0.0));     // the check off
}
