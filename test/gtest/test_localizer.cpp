// Localizer: global localization and tracking on canopy maps, and its bad-input handling.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/localizer.h"
#include "canopy_mcl/virtual_scanner.h"

using namespace canopy_mcl;
using mrpt::math::TPose2D;

namespace {

const char* kRealMap = CANOPY_MCL_SHARED_DATA "/real/cearlab_maps/map_canopies.yaml";

bool exists(const std::string& path) { return std::ifstream(path).good(); }

// A scan cast on the map's canopies (interior or outline) at a map pose, in the robot's frame.
Scan castScan(const cv::Mat& canopy_mask, const CanopyMap& map, const VirtualScanner& scanner,
              const TPose2D& pose) {
  const double u = (pose.x - map.origin_x) / map.resolution - 0.5;
  const double v = map.height() - (pose.y - map.origin_y) / map.resolution - 0.5;
  const VirtualScan s = scanner.scan(canopy_mask, {u, v}, map.resolution, cv::Mat(), pose.phi);
  return Scan{s.ranges, s.angle_min, s.angle_increment, s.range_max};
}

// The x (m) of the aisle nearest the map's middle: the column with the least canopy.
double aisleX(const cv::Mat& canopy_mask, const CanopyMap& map) {
  cv::Mat cols;
  cv::reduce(canopy_mask, cols, 0, cv::REDUCE_SUM, CV_64F);
  int best = -1;
  for (int c = map.width() / 4; c < 3 * map.width() / 4; ++c)
    if (best < 0 || cols.at<double>(c) < cols.at<double>(best)) best = c;
  return map.origin_x + (best + 0.5) * map.resolution;
}

struct DriveResult {
  bool converged = false;
  double settling_s = -1, mean_error_after = 0, final_error = 0;
  double mean_error_flagged = 0;  // over the updates whose estimate is flagged converged
};

// Drive along x = aisle from 15 % to 85 % of the map's height at 1 m/s, odometry = truth,
// one pose per 30 Hz step, global initialisation.
DriveResult drive(const CanopyMap& map, const cv::Mat& mask, const LocalizerParams& params) {
  Localizer loc(map, params);
  const VirtualScanner scanner;
  const double x = aisleX(mask, map), h = map.height() * map.resolution;
  DriveResult run;
  double sum = 0, sum_flagged = 0;
  int n = 0, n_flagged = 0;
  const double dt = 1.0 / 30, speed = 1.0;
  for (double y = 0.15 * h, t = 0; y < 0.85 * h; y += speed * dt, t += dt) {
    const TPose2D truth(x, y, 0.0);
    const UpdateReport r = loc.update(truth, castScan(mask, map, scanner, truth));
    if (!r.updated) continue;
    const PoseEstimate e = loc.estimate();
    const double err = std::hypot(e.mean.x - truth.x, e.mean.y - truth.y);
    if (!run.converged && err < 1.0) run.converged = true, run.settling_s = t;
    if (run.converged) sum += err, ++n;
    if (e.converged) sum_flagged += err, ++n_flagged;
    run.final_error = err;
  }
  run.mean_error_after = n ? sum / n : INFINITY;
  run.mean_error_flagged = n_flagged ? sum_flagged / n_flagged : INFINITY;
  return run;
}

}  // namespace

TEST(Localizer, ConvergesFromGlobalInitialisationOnTheRealCanopyMap) {
  if (!exists(kRealMap)) GTEST_SKIP() << "real map not found at " << kRealMap << " (only in CI and on developer machines)";
  CanopyMap map = loadMapServerFiles(kRealMap);
  map.resolution = 0.05;  // the YAML's 0.0125 is a placeholder (shared/data/README.md)
  const cv::Mat mask = map.image != kMapFree;
  int converged = 0;
  double worst_flagged = 0;
  std::vector<double> after;
  for (int seed = 1; seed <= 10; ++seed) {
    LocalizerParams p;
    p.seed = seed;
    const DriveResult r = drive(map, mask, p);
    std::printf("seed %2d: converged %d after %5.1f s, mean error after settling %.3f m, while flagged "
                "converged %.3f m, final %.3f m\n",
                seed, r.converged, r.settling_s, r.mean_error_after, r.mean_error_flagged, r.final_error);
    converged += r.converged;
    if (r.converged) after.push_back(r.mean_error_after), worst_flagged = std::max(worst_flagged, r.mean_error_flagged);
  }
  EXPECT_EQ(converged, 10);
  // Trust the pose while converged: then it is accurate in every seed. From the first entry into
  // the band on, a seed may still switch places once during its search (the estimate is the
  // heaviest core's, as amcl's is its heaviest cluster's): the median seed is accurate.
  EXPECT_LE(worst_flagged, 0.15);
  std::nth_element(after.begin(), after.begin() + after.size() / 2, after.end());
  EXPECT_LE(after[after.size() / 2], 0.10);
}

namespace {
// A small synthetic canopy map: 3 rows of irregular crowns (radius 1.6-2.4 m, random lobes), at
// 0.05 m/px, so that the tests need no data file.
CanopyMap syntheticMap(cv::Mat& mask_out) {
  const double res = 0.05;
  cv::Mat mask = cv::Mat::zeros(static_cast<int>(24 / res), static_cast<int>(40 / res), CV_8UC1);
  cv::RNG rng(5);
  for (int row = 0; row < 3; ++row)
    for (int i = 0; i < 6; ++i) {
      const double cx = 5 + i * 5.9, cy = 5 + row * 7.1, r = rng.uniform(1.6, 2.4);
      std::vector<cv::Point> poly;
      const double a2 = rng.uniform(0.0, 0.25), p2 = rng.uniform(0.0, 6.3);
      const double a3 = rng.uniform(0.0, 0.2), p3 = rng.uniform(0.0, 6.3);
      for (int k = 0; k < 90; ++k) {
        const double t = k * 2 * M_PI / 90;
        const double rr = r * (1 + a2 * std::cos(2 * t + p2) + a3 * std::cos(3 * t + p3));
        poly.emplace_back(static_cast<int>((cx + rr * std::cos(t)) / res),
                          static_cast<int>(mask.rows - (cy + rr * std::sin(t)) / res));
      }
      cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{poly}, 255);
    }
  mask_out = mask;
  return buildCanopyMap(mask, res);
}

// The synthetic orchard's mask and map, and scans cast on it as a lidar at a pose would see them.
struct SyntheticOrchard {
  cv::Mat mask;
  CanopyMap map = syntheticMap(mask);
  VirtualScanner scanner;
  Scan scan(const TPose2D& pose) const { return castScan(mask, map, scanner, pose); }
};

// A pose in the aisle between the first two rows, facing along it.
const TPose2D kInAnAisle(16.0, 8.6, 0.0);

}  // namespace

TEST(Localizer, AKidnappedRobotRelocalizes) {
  const SyntheticOrchard orchard;
  LocalizerParams p;
  p.seed = 3;
  Localizer loc(orchard.map, p);
  const double dt = 1.0 / 30;
  // Drive east along the aisle y = 8.55 for 30 s, back and forth between x = 4 and 34.
  auto truth_at = [](double t, double y) {
    const double s = std::fmod(t, 60.0), x = s < 30 ? 4 + s : 34 - (s - 30);
    return TPose2D(x, y, 0.0);
  };
  double t = 0, kidnap_t = 40, relocalized_t = -1;
  TPose2D odom(0, 0, 0), prev_truth = truth_at(0, 8.55);
  for (; t < 110; t += dt) {
    // at 40 s the robot is carried to the other aisle (y = 15.65) without odometry noticing
    const TPose2D truth = truth_at(t, t < kidnap_t ? 8.55 : 15.65);
    const TPose2D step_truth = truth_at(t, 8.55);
    odom.x += step_truth.x - prev_truth.x;
    prev_truth = step_truth;
    const UpdateReport r = loc.update(odom, orchard.scan(truth));
    if (!r.updated) continue;
    const PoseEstimate e = loc.estimate();
    const double err = std::hypot(e.mean.x - truth.x, e.mean.y - truth.y);
    if (t > 30 && t < kidnap_t) {
      EXPECT_LT(err, 1.0) << "localized before the kidnapping, t " << t;
    }
    if (t > kidnap_t && relocalized_t < 0 && err < 1.0 && t > kidnap_t + 1) relocalized_t = t;
    if (getenv("CANOPY_MCL_DEBUG") && t > 35)
      std::printf("t %5.1f err %6.2f N %5d slow %.3f fast %.3f random %d\n", t, err, e.particles,
                  r.w_slow, r.w_fast, r.random_particles);
  }
  ASSERT_GT(relocalized_t, 0) << "never re-localized";
  std::printf("re-localized %.1f s after the kidnapping\n", relocalized_t - kidnap_t);
  EXPECT_LE(relocalized_t - kidnap_t, 30.0);
}

// A diff-drive robot that turns: along the aisle y = 8.55 eastwards, a U-turn on the spot, back
// west, its scans in the frame of a lidar mounted 0.3 m ahead and 0.1 m left of it and turned
// by pi/2 (base_link -> laser). With the mounting given, the filter (diff-corrected, global start
// over +-pi) tracks it through the turn; told the lidar is at the robot, it does not.
TEST(Localizer, ATurningRobotWithAMountedLidarIsTracked) {
  cv::Mat mask;
  const CanopyMap map = syntheticMap(mask);
  const VirtualScanner scanner;
  const TPose2D mounting(0.3, 0.1, M_PI / 2);
  std::vector<TPose2D> truth;
  for (double x = 4; x < 34; x += 1.0 / 30) truth.emplace_back(x, 8.55, 0.0);
  for (double a = 0; a < M_PI; a += 1.0 / 30) truth.emplace_back(34, 8.55, a);
  for (double x = 34; x > 4; x -= 1.0 / 30) truth.emplace_back(x, 8.55, M_PI);
  auto run = [&](const TPose2D& told) {
    LocalizerParams p;
    p.seed = 2;
    p.odom.type = OdomModel::kDiffCorrected;
    p.initial_heading_min = -M_PI, p.initial_heading_max = M_PI;
    Localizer loc(map, p);
    double sum = 0;
    int n = 0;
    for (size_t k = 0; k < truth.size(); ++k) {
      const TPose2D& t = truth[k];
      const double c = std::cos(t.phi), s = std::sin(t.phi);
      const TPose2D laser(t.x + c * mounting.x - s * mounting.y, t.y + s * mounting.x + c * mounting.y,
                          t.phi + mounting.phi);
      const double u = (laser.x - map.origin_x) / map.resolution - 0.5;
      const double v = map.height() - (laser.y - map.origin_y) / map.resolution - 0.5;
      const VirtualScan vs = scanner.scan(mask, {u, v}, map.resolution, cv::Mat(), laser.phi);
      Scan scan{vs.ranges, vs.angle_min, vs.angle_increment, vs.range_max};
      scan.mounting = told;
      if (!loc.update(t, scan).updated || k < truth.size() / 3) continue;
      const PoseEstimate e = loc.estimate();
      sum += std::hypot(e.mean.x - t.x, e.mean.y - t.y), ++n;
    }
    return sum / std::max(1, n);
  };
  const double mounted = run(mounting), at_the_robot = run(TPose2D(0, 0, 0));
  std::printf("mean error over the last two thirds: %.3f m with the mounting, %.3f m without\n", mounted,
              at_the_robot);
  EXPECT_LT(mounted, 0.15);
  EXPECT_GT(at_the_robot, 0.3);
  Localizer loc(map, {});
  Scan bad{std::vector<float>(360, 3.0f), static_cast<float>(-M_PI), static_cast<float>(2 * M_PI / 360), 6.5f};
  bad.mounting.phi = NAN;
  EXPECT_THROW(loc.update({0, 0, 0}, bad), std::invalid_argument);
}

TEST(Localizer, AHiddenVehicleGetsTheMotionUpdateOnly) {
  cv::Mat mask;
  const CanopyMap map = syntheticMap(mask);
  Localizer loc(map, {});
  Scan hidden{std::vector<float>(360, NAN), static_cast<float>(-M_PI + M_PI / 360),
              static_cast<float>(2 * M_PI / 360), 6.5f};
  EXPECT_TRUE(loc.update({0, 0, 0}, hidden).scan_skipped);
  const UpdateReport r = loc.update({0.5, 0, 0}, hidden);
  EXPECT_TRUE(r.updated);
  EXPECT_TRUE(r.scan_skipped);
  EXPECT_FALSE(r.resampled);
  EXPECT_EQ(loc.skippedScans(), 2);
}

// amcl publishes its pose after the updates that resample and after the first update that
// follows a start (force_publication); we also after a hidden vehicle's motion-only update. A
// robot composes the held one with its odometry between.
TEST(Localizer, AnEstimateIsDueAfterResamplingAndAfterAStart) {
  const SyntheticOrchard orchard;
  LocalizerParams p;
  p.seed = 4;
  Localizer loc(orchard.map, p);
  auto drive = [&](double x0, int updates) {
    std::vector<UpdateReport> out;
    for (double x = x0; static_cast<int>(out.size()) < updates; x += 0.05) {
      const UpdateReport r = loc.update({x - x0, 0, 0}, orchard.scan(TPose2D(x, 8.55, 0)));
      if (r.updated) out.push_back(r);
    }
    return out;
  };
  auto check = [](const std::vector<UpdateReport>& rs, const char* start) {
    ASSERT_FALSE(rs.empty());
    EXPECT_TRUE(rs[0].publish) << start << ": the first update after it publishes";
    int published = 0;
    for (size_t k = 1; k < rs.size(); ++k) {
      EXPECT_EQ(rs[k].publish, rs[k].resampled) << start << ", update " << k;
      published += rs[k].publish;
    }
    EXPECT_GT(published, 0) << start;
    EXPECT_LT(published, static_cast<int>(rs.size()) - 1) << start << ": some updates hold the estimate";
  };
  check(drive(5.0, 30), "global localization");
  loc.restart(5);
  check(drive(5.0, 12), "restart");
  loc.setPose(TPose2D(20, 8.55, 0), Eigen::Vector3d(0.1, 0.1, 0.01).asDiagonal());
  loc.resetOdometry();
  check(drive(20.0, 12), "initial pose");
  // a hidden vehicle's motion-only update does not resample, but the estimate moved with it
  const Scan hidden{std::vector<float>(360, NAN), static_cast<float>(-M_PI + M_PI / 360),
                    static_cast<float>(2 * M_PI / 360), 6.5f};
  const UpdateReport r = loc.update({1.0, 0, 0}, hidden);
  ASSERT_TRUE(r.updated && r.scan_skipped);
  EXPECT_FALSE(r.resampled);
  EXPECT_TRUE(r.publish);
}

TEST(Localizer, AMapWithoutAFiniteOriginIsRefused) {
  cv::Mat mask;
  CanopyMap map = syntheticMap(mask);
  map.origin_x = NAN;  // a /map message's origin, as published
  EXPECT_THROW(Localizer(map, {}), std::invalid_argument);
}

TEST(Localizer, AnInitialPoseSpreadWiderThanTheMapIsNarrowedToIt) {
  cv::Mat mask;
  const CanopyMap map = syntheticMap(mask);
  Localizer loc(map, {});
  const double half_diagonal = 0.5 * std::hypot(map.width() * map.resolution, map.height() * map.resolution);
  // a covariance of 1e16 m^2 (a std of 1e8 m) once aborted the clustering of the estimate
  EXPECT_TRUE(loc.setPose({10, 8.55, 0}, Eigen::Vector3d(1e16, 1e16, 1e30).asDiagonal()));
  EXPECT_NO_THROW(loc.estimate());
  double far = 0;
  for (const TPose2D& q : loc.particles()) far = std::max(far, std::hypot(q.x - 10, q.y - 8.55));
  EXPECT_LT(far, 6 * half_diagonal);  // drawn with a std of the half-diagonal
  EXPECT_GT(far, 2 * half_diagonal);
  EXPECT_FALSE(loc.setPose({10, 8.55, 0}, Eigen::Matrix3d::Identity() * 0.01));
}

TEST(Localizer, BadInputIsRejectedAndTheStateKept) {
  cv::Mat mask;
  const CanopyMap map = syntheticMap(mask);
  Localizer loc(map, {});
  loc.setPose({10, 8.55, 0}, Eigen::Matrix3d::Identity() * 0.01);
  const PoseEstimate before = loc.estimate();
  const VirtualScanner scanner;
  const Scan scan = castScan(mask, map, scanner, {10, 8.55, 0});
  EXPECT_THROW(loc.update({NAN, 0, 0}, scan), std::invalid_argument);
  EXPECT_THROW(loc.update({0, INFINITY, 0}, scan), std::invalid_argument);
  EXPECT_THROW(loc.update({0, 0, 0}, Scan{}), std::invalid_argument);
  EXPECT_THROW(loc.setPose({-5, 3, 0}, Eigen::Matrix3d::Identity()), std::invalid_argument);
  EXPECT_THROW(loc.setPose({5, 3, 0}, Eigen::Matrix3d::Identity() * NAN), std::invalid_argument);
  Eigen::Matrix3d negative = Eigen::Matrix3d::Identity();
  negative(0, 0) = -1;
  EXPECT_THROW(loc.setPose({5, 3, 0}, negative), std::invalid_argument);
  const PoseEstimate after = loc.estimate();
  EXPECT_DOUBLE_EQ(before.mean.x, after.mean.x);
  EXPECT_EQ(before.particles, after.particles);
  // NaN and inf beams are skipped, not fatal
  Scan noisy = scan;
  noisy.ranges[3] = NAN;
  noisy.ranges[4] = -INFINITY;
  EXPECT_NO_THROW(loc.update({0, 0, 0}, noisy));
  // a map without free space, or without canopies, cannot be localized on
  CanopyMap no_free = map;
  no_free.image = cv::Mat(map.image.size(), CV_8UC1, cv::Scalar(kMapInterior));
  no_free.image.row(0).setTo(kMapOutline);
  EXPECT_THROW(Localizer{no_free}, std::invalid_argument);
  LocalizerParams bad;
  bad.max_particles = 10;  // below min_particles
  EXPECT_THROW(Localizer(map, bad), std::invalid_argument);
  bad = {};
  bad.odom.alpha1 = -1;
  EXPECT_THROW(Localizer(map, bad), std::invalid_argument);
}

TEST(Localizer, GlobalInitialisationHonoursTheHeadingRange) {
  cv::Mat mask;
  const CanopyMap map = syntheticMap(mask);
  LocalizerParams p;  // the paper's narrow range; the default is amcl's +-pi
  p.initial_heading_min = -kPaperHeadingRange, p.initial_heading_max = kPaperHeadingRange;
  Localizer narrow(map, p);
  for (const TPose2D& q : narrow.particles()) ASSERT_LE(std::abs(q.phi), kPaperHeadingRange + 1e-9);
  p.initial_heading_min = -M_PI;
  p.initial_heading_max = M_PI;
  Localizer wide(map, p);
  int beyond = 0;
  for (const TPose2D& q : wide.particles()) beyond += std::abs(q.phi) > 1.0;
  EXPECT_GT(beyond, static_cast<int>(wide.particles().size()) / 3);
  EXPECT_EQ(static_cast<int>(narrow.particles().size()), p.max_particles);
}

TEST(Localizer, GlobalInitialisationIsUniformOverTheFreeCells) {
  cv::Mat mask;
  const CanopyMap map = syntheticMap(mask);
  LocalizerParams p;
  Localizer loc(map, p);
  // Every particle on a free cell; the free area of each 4 m x 4 m block holds its share.
  const int bx = 10, by = 6;
  std::vector<double> count(bx * by, 0), free_cells(bx * by, 0);
  for (int v = 0; v < map.height(); ++v)
    for (int u = 0; u < map.width(); ++u)
      if (map.image.at<uint8_t>(v, u) == kMapFree)
        ++free_cells[(map.height() - 1 - v) * by / map.height() * bx + u * bx / map.width()];
  double total_free = 0;
  for (double f : free_cells) total_free += f;
  const auto ps = loc.particles();
  for (const TPose2D& q : ps) {
    const int u = static_cast<int>(q.x / map.resolution), row = static_cast<int>(q.y / map.resolution);
    ASSERT_EQ(map.image.at<uint8_t>(map.height() - 1 - row, u), kMapFree) << "particle off the free space";
    ++count[row * by / map.height() * bx + u * bx / map.width()];
  }
  for (int b = 0; b < bx * by; ++b) {
    const double expected = ps.size() * free_cells[b] / total_free;
    EXPECT_NEAR(count[b], expected, 5 * std::sqrt(expected) + 1) << "block " << b;
  }
  // restart() with a seed draws the same set as a new Localizer with that seed
  p.seed = 9;
  Localizer fresh(map, p);
  loc.restart(9);
  const auto a = loc.particles(), b = fresh.particles();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i].x, b[i].x);
}

TEST(Localizer, TheGlobalStartIsSeededByTheFirstScan) {
  // The seeded start weighs many more candidates than max_particles with the first scan and
  // climbs the heaviest to the place each stands for (global_search.h): the particles start where
  // the scan fits, and some stand at the truth even with a +-pi heading (the full-heading
  // start's convergence is measured on the real CearLab map, test/python/test_map_drive.py).
  const SyntheticOrchard orchard;
  const CanopyMap& map = orchard.map;
  const LikelihoodField field(map);
  const TPose2D truth = kInAnAisle;
  const Scan scan = orchard.scan(truth);
  const ScanBeams beams = selectBeams(scan.ranges, scan.angle_min, scan.angle_increment, scan.range_max, 30);
  auto meanFit = [&](const Localizer& loc) {
    double sum = 0;
    const auto ps = loc.particles();
    for (const TPose2D& q : ps) sum += (field.weight(q, beams) - 1) / beams.size();
    return sum / ps.size();
  };
  auto atTruth = [&](const Localizer& loc) {
    int n = 0;
    for (const TPose2D& q : loc.particles())
      n += std::hypot(q.x - truth.x, q.y - truth.y) < 0.1 && std::abs(angleDiff(q.phi, truth.phi)) < 0.02;
    return n;
  };
  double seeded = 0, plain = 0;
  int seeded_at_truth = 0, plain_at_truth = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    LocalizerParams p;
    p.seed = seed;
    p.max_particles = 2000;
    p.initial_heading_min = -M_PI, p.initial_heading_max = M_PI;
    Localizer with(map, p);
    const UpdateReport r = with.update(truth, scan);
    EXPECT_TRUE(r.updated && r.resampled);
    EXPECT_EQ(static_cast<int>(with.particles().size()), p.max_particles);
    seeded += meanFit(with) / 5;
    seeded_at_truth += atTruth(with);
    p.global_candidates_per_bin = 0;  // amcl's start: uniform, the first update only weighs
    Localizer without(map, p);
    EXPECT_FALSE(without.update(truth, scan).resampled);
    plain += meanFit(without) / 5;
    plain_at_truth += atTruth(without);
  }
  std::printf("particles' mean per-beam fit to the first scan: seeded start %.3f, amcl's start %.3f; "
              "within 0.1 m and 0.02 rad of the truth: %d and %d of 5 x 2000\n",
              seeded, plain, seeded_at_truth, plain_at_truth);
  EXPECT_GT(seeded, 3 * plain);  // measured: 5x
  EXPECT_GE(seeded_at_truth, 5 * 4);  // at least one climbed place (4 particles) per seed
  EXPECT_EQ(plain_at_truth, 0);
}

TEST(Localizer, TheGlobalStartFindsTheRobotWhicheverWayItFaces) {
  // With every heading the candidates are capped (kMaxGlobalCandidatesFactor) and lie far apart:
  // at 500 particles, 25000 candidates where global_candidates_per_bin asks for 2 M, as thin as
  // the default's million on a 4 ha parcel. Weighed with sigma_hit alone, which were climbed
  // depended on how the scan's 30 beams fell on the rows; coarse to fine (global_search.h), the
  // first scan's search holds the truth at every heading.
  const SyntheticOrchard orchard;
  const CanopyMap& map = orchard.map;
  for (const double heading : {0.0, 0.5, M_PI / 2, M_PI, -2.0}) {  // 0: down the aisle
    const TPose2D truth(16.0, 8.6, heading);
    const Scan scan = orchard.scan(truth);
    int found = 0;
    for (uint64_t seed = 1; seed <= 8; ++seed) {
      LocalizerParams p;
      p.seed = seed;
      p.max_particles = p.min_particles = 500;
      p.initial_heading_min = -M_PI, p.initial_heading_max = M_PI;
      Localizer loc(map, p);
      loc.update(truth, scan);
      bool at_truth = false;
      for (const TPose2D& q : loc.particles())
        at_truth |= std::hypot(q.x - truth.x, q.y - truth.y) < 0.1 && std::abs(angleDiff(q.phi, truth.phi)) < 0.02;
      found += at_truth;
    }
    EXPECT_GE(found, 7) << "heading " << heading << ": the first scan's search held the truth in " << found
                        << " of 8 seeds";
  }
}

TEST(Localizer, LaserMinAndMaxRangeLeaveOutReadingsAsAmclDoes) {
  // amcl's laser_min_range / laser_max_range: -1 takes the scan's own; set, readings below the
  // one or at or beyond the other are no return.
  const SyntheticOrchard orchard;
  const CanopyMap& map = orchard.map;
  const TPose2D truth = kInAnAisle;
  const Scan scan = orchard.scan(truth);
  auto validBeams = [&](double min_range, double max_range) {
    LocalizerParams p;
    p.laser.max_beams = 360;
    p.laser.min_range = min_range, p.laser.max_range = max_range;
    Localizer loc(map, p);
    return loc.update(truth, scan).valid_beams;
  };
  int near = 0, far = 0, all = 0;
  for (float r : scan.ranges)
    if (std::isfinite(r) && r < scan.range_max) ++all, near += r < 3.0f, far += r >= 2.0f;
  ASSERT_GT(near, 10);
  ASSERT_GT(far, 10);
  EXPECT_EQ(validBeams(-1, -1), all);
  EXPECT_EQ(validBeams(-1, 3.0), near);
  EXPECT_EQ(validBeams(2.0, -1), far);
  LocalizerParams bad;
  bad.laser.min_range = 4.0, bad.laser.max_range = 3.0;
  EXPECT_THROW(Localizer(map, bad), std::invalid_argument);
}

TEST(Localizer, SelectiveResamplingResamplesOnlyDegenerateWeights) {
  // amcl's selective_resampling: a filter tracking the robot with a wide laser sigma keeps its
  // weights even, so it resamples far less often than every resample_interval updates.
  const SyntheticOrchard orchard;
  const CanopyMap& map = orchard.map;
  auto resamplings = [&](bool selective) {
    LocalizerParams p;
    p.selective_resampling = selective;
    p.laser.sigma_hit = 1.0;  // flat weights once converged
    Localizer loc(map, p);
    loc.setPose(TPose2D(8.0, 8.55, 0.0), Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal());
    int n = 0, updates = 0;
    for (double x = 8.0; x < 30.0; x += 0.05) {
      const TPose2D truth(x, 8.55, 0.0);
      const UpdateReport r = loc.update(truth, orchard.scan(truth));
      updates += r.updated, n += r.resampled;
    }
    EXPECT_GT(updates, 50);
    return n;
  };
  const int every = resamplings(false), selective = resamplings(true);
  EXPECT_LT(selective, every / 2) << "every " << every << ", selective " << selective;
}

TEST(Localizer, AThinnedSearchDoesNotEndWhereAnotherPlaceFitsBetter) {
  // 300 particles with every heading: the candidates are thinned some 70-fold, and the search can
  // settle on a place beside the robot's. When it first settles, a fresh search of the scan
  // finds the better place and the search goes on (without that check: 74 of 80 runs).
  const SyntheticOrchard orchard;
  const CanopyMap& map = orchard.map;
  int found = 0, runs = 0;
  for (const double heading : {0.0, 0.5, M_PI / 2, M_PI, -2.0}) {
    for (uint64_t seed = 1; seed <= 16; ++seed, ++runs) {
      LocalizerParams p;
      p.seed = seed;
      p.max_particles = 300, p.min_particles = 100;
      p.initial_heading_min = -M_PI, p.initial_heading_max = M_PI;
      Localizer loc(map, p);
      TPose2D truth;
      for (double t = 0; t < 10; t += 0.1) {  // east along the aisle y = 8.55 at 1 m/s, facing `heading`
        truth = TPose2D(6 + t, 8.55, heading);
        loc.update(truth, orchard.scan(truth), true);
      }
      const TPose2D e = loc.estimate().mean;
      found += std::hypot(e.x - truth.x, e.y - truth.y) < 0.5;
    }
  }
  EXPECT_GE(found, 77) << "the estimate ended within 0.5 m of the robot in " << found << " of " << runs << " runs";
}

// A restart resumes from the pose an earlier run saved (save_pose_rate), unless the robot has
// been carried elsewhere since: then the first scan fits another place better, and a global
// search starts from it. A pose a person gives (initialpose) is kept, as amcl keeps it.
TEST(Localizer, ARememberedStartPoseThatTheScanContradictsStartsAGlobalSearch) {
  const SyntheticOrchard orchard;
  const CanopyMap& map = orchard.map;
  const Eigen::Matrix3d cov = Eigen::Vector3d(0.1, 0.1, 0.01).asDiagonal();
  struct Outcome {
    bool refused = false;
    double final_error = 0;
  };
  const auto run = [&](const TPose2D& start, StartPose kind, uint64_t seed) {
    LocalizerParams p;
    p.seed = seed;
    Localizer loc(map, p);
    loc.setPose(start, cov, kind);
    Outcome o;
    TPose2D truth;
    for (double t = 0; t < 15; t += 0.1) {  // east along the aisle y = 8.55 at 1 m/s
      truth = TPose2D(6 + t, 8.55, 0.0);
      o.refused |= loc.update(truth, orchard.scan(truth), true).start_pose_refused;
    }
    const TPose2D e = loc.estimate().mean;
    o.final_error = std::hypot(e.x - truth.x, e.y - truth.y);
    return o;
  };
  const TPose2D where_it_is(6, 8.55, 0), elsewhere(20, 15.65, 0);  // elsewhere: the next aisle, 14 m on
  int kept = 0, refused = 0, found = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const Outcome resumed = run(where_it_is, StartPose::kRemembered, seed);
    kept += !resumed.refused && resumed.final_error < 0.5;
    const Outcome moved = run(elsewhere, StartPose::kRemembered, seed);
    refused += moved.refused;
    found += moved.final_error < 0.5;
    EXPECT_FALSE(run(elsewhere, StartPose::kGiven, seed).refused) << "seed " << seed << ": a given pose is kept";
  }
  EXPECT_EQ(kept, 8) << "a restart where the robot is resumed there in " << kept << " of 8 seeds";
  EXPECT_GE(refused, 7) << "a pose 14 m off was refused in " << refused << " of 8 seeds";
  EXPECT_GE(found, 7) << "and the search found the robot in " << found << " of 8";
}

TEST(Localizer, TheSearchSeedsAgainFromAScanThatSeesMoreCanopy) {
  // A start where the scan sees little (5 beams): the search seeds again from the first scan
  // with kReseedGain times its reach, until the filter settles; never after an initial pose.
  const SyntheticOrchard orchard;
  const CanopyMap& map = orchard.map;
  const TPose2D truth = kInAnAisle;
  const Scan full = orchard.scan(truth);
  // 5 of the beams the filter uses (laser_max_beams of them, evenly spaced) see a canopy
  const auto valid = [&](const Scan& s) {
    return selectBeams(s.ranges, s.angle_min, s.angle_increment, s.range_max, 30).size();
  };
  Scan few = full;
  for (size_t i = few.ranges.size(); i-- > 0 && valid(few) > 5;) few.ranges[i] = NAN;
  ASSERT_EQ(valid(few), 5);
  ASSERT_GE(valid(full), 10);
  LocalizerParams p;
  p.max_particles = 2000;
  p.initial_heading_min = -M_PI, p.initial_heading_max = M_PI;
  Localizer loc(map, p);
  EXPECT_TRUE(loc.update(truth, few).resampled);   // the start's seed
  EXPECT_FALSE(loc.update(truth, few, true).resampled);  // as many beams: no new seed (interval 2)
  const UpdateReport again = loc.update(truth, full, true);
  EXPECT_TRUE(again.resampled);
  EXPECT_EQ(static_cast<int>(loc.particles().size()), p.max_particles);
  const auto within = [&](const Localizer& l, double d, double a) {
    int n = 0;
    for (const TPose2D& q : l.particles())
      n += std::hypot(q.x - truth.x, q.y - truth.y) < d && std::abs(angleDiff(q.phi, truth.phi)) < a;
    return n;
  };
  EXPECT_GE(within(loc, 0.2, 0.05), 4);  // a climbed place at the truth (measured: 7 particles)
  // after an initial pose the filter tracks: a scan that sees more only weighs
  Localizer tracking(map, p);
  tracking.setPose(truth, Eigen::Matrix3d::Identity() * 0.01);
  tracking.update(truth, few);
  tracking.update(truth, full, true);
  EXPECT_EQ(within(tracking, 1.0, 0.5), static_cast<int>(tracking.particles().size()));
}

TEST(Localizer, TheSearchSeedsAgainAfterAStartInAGapUnderACrown) {
  // A start in a gap under a crown (an olive grove's corner under other light): every beam
  // hits that crown a few centimetres away, so the first scan pins no place, yet all
  // laser_max_beams of its beams are valid and no later scan has more. The search must seed
  // again from the first scan that reaches farther (counting beams, it never did: 501's wide
  // passage under other light held a place 168 m off in 5 of 10 repetitions).
  const SyntheticOrchard orchard;
  const CanopyMap& map = orchard.map;
  const TPose2D truth = kInAnAisle;
  const Scan full = orchard.scan(truth);
  Scan enclosed = full;
  for (float& r : enclosed.ranges) r = 0.1f;
  const auto beams = [&](const Scan& s) {
    return selectBeams(s.ranges, s.angle_min, s.angle_increment, s.range_max, 30);
  };
  ASSERT_EQ(beams(enclosed).size(), 30);  // as many as a scan can have
  LocalizerParams p;
  p.max_particles = 2000;
  p.initial_heading_min = -M_PI, p.initial_heading_max = M_PI;
  Localizer loc(map, p);
  EXPECT_TRUE(loc.update(truth, enclosed).seeded);
  EXPECT_FALSE(loc.update(truth, enclosed, true).seeded);  // the same reach: no new seed
  EXPECT_TRUE(loc.update(truth, full, true).seeded);
  int near = 0;
  for (const TPose2D& q : loc.particles())
    near += std::hypot(q.x - truth.x, q.y - truth.y) < 0.2 && std::abs(angleDiff(q.phi, truth.phi)) < 0.05;
  EXPECT_GE(near, 4);  // a climbed place at the truth
}

// A robot with spare cores sets `threads`; its runs must not change with the count: every
// particle and weight the same, bit for bit, after a global start on 20000 particles (many
// blocks of particle_blocks.h, the set shrinking through KLD resampling).
TEST(Localizer, AnyThreadCountGivesTheSameRunBitForBit) {
  const SyntheticOrchard orchard;
  const CanopyMap& map = orchard.map;
  auto run = [&](int threads) {
    LocalizerParams p;
    p.seed = 11;
    p.threads = threads;
    p.max_particles = 20000;
    p.initial_heading_min = -kPaperHeadingRange, p.initial_heading_max = kPaperHeadingRange;  // settles in 3 s
    Localizer loc(map, p);
    for (int k = 0; k < 90; ++k) {  // 3 s east along the aisle y = 8.55 at 1 m/s
      const TPose2D truth(6 + k / 30.0, 8.55, 0.0);
      loc.update({k / 30.0, 0, 0}, orchard.scan(truth));
    }
    return std::make_pair(loc.particles(), loc.weights());
  };
  const auto one = run(1);
  EXPECT_LT(one.first.size(), 20000u);  // KLD resampled: the blocks changed on the way
  for (int threads : {2, 3}) {
    const auto other = run(threads);
    ASSERT_EQ(one.first.size(), other.first.size()) << threads << " threads";
    for (size_t i = 0; i < one.first.size(); ++i) {
      ASSERT_EQ(one.first[i].x, other.first[i].x) << threads << " threads, particle " << i;
      ASSERT_EQ(one.first[i].y, other.first[i].y) << threads << " threads, particle " << i;
      ASSERT_EQ(one.first[i].phi, other.first[i].phi) << threads << " threads, particle " << i;
      ASSERT_EQ(one.second[i], other.second[i]) << threads << " threads, particle " << i;
    }
  }
}
