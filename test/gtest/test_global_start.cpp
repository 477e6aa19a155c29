// The scan-seeded global start (global_start.h): when a scan seeds, where the seeded poses go, the settle check and
// a remembered start pose's check.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <optional>
#include <vector>

#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/likelihood_field.h"
#include "canopy_mcl/virtual_scanner.h"
#include "free_space.h"
#include "global_start.h"

using namespace canopy_mcl;
using mrpt::math::TPose2D;

namespace {

constexpr double kRes = 0.1;

// 30 x 30 m: rows 5 m apart (along x) of crowns of uneven size and spacing, so that no two places look alike.
cv::Mat orchard() {
  cv::Mat mask = cv::Mat::zeros(300, 300, CV_8UC1);
  cv::RNG rng(7);
  for (int i = 0; i < 6; ++i)
    for (double x = 2.0 + rng.uniform(0.0, 1.5); x < 29; x += rng.uniform(3.2, 5.0))
      cv::circle(mask, cv::Point(static_cast<int>(x / kRes), static_cast<int>((2.5 + 5.0 * i) / kRes)),
                 static_cast<int>(rng.uniform(0.7, 1.5) / kRes), 255, -1);
  return mask;
}

ScanBeams beamsAt(const cv::Mat& mask, const TPose2D& pose, int max_beams = 30, double range_max_m = 0) {
  VirtualScanParams sp;
  if (range_max_m > 0) sp.range_max = range_max_m;
  const VirtualScan s = VirtualScanner(sp).scan(mask, {pose.x / kRes - 0.5, mask.rows - pose.y / kRes - 0.5}, kRes,
                                                cv::Mat(), pose.phi);
  return inRobotFrame(selectBeams(s.ranges, s.angle_min, s.angle_increment, s.range_max, max_beams, s.range_min),
                      TPose2D(0, 0, 0));
}

struct World {
  cv::Mat mask = orchard();
  CanopyMap map = buildCanopyMap(mask, kRes);
  LocalizerParams params;
  LikelihoodField field{map, params.laser};
  FreeSpace free;
  explicit World(LocalizerParams p = narrow()) : params(p), free(map, p.initial_heading_min, p.initial_heading_max) {}
  static LocalizerParams narrow() {
    LocalizerParams p;
    p.max_particles = 4000;
    p.initial_heading_min = -kPaperHeadingRange, p.initial_heading_max = kPaperHeadingRange;
    return p;
  }
};

}  // namespace

TEST(GlobalStart, TheFirstScanSeedsAndDuringTheSearchOneThatReachesFarther) {
  World w;
  pcg64 rng(1);
  GlobalStart start(w.field, w.free, w.params, rng);
  start.start();
  EXPECT_TRUE(start.pending());
  const TPose2D truth(12.0, 15.0, 0.0);
  const ScanBeams short_scan = beamsAt(w.mask, truth, 30, 3.0), full_scan = beamsAt(w.mask, truth);
  ASSERT_GT(full_scan.size(), short_scan.size());
  EXPECT_EQ(start.seedDue(short_scan), std::optional<size_t>(0));  // the first scan: nothing kept
  std::vector<TPose2D> seeded;
  EXPECT_GT(start.seed(short_scan, 4000, seeded), 0.0);
  EXPECT_EQ(seeded.size(), 4000u);
  EXPECT_FALSE(start.pending());
  EXPECT_EQ(start.seedDue(short_scan), std::nullopt);  // no farther than the last seeding's
  EXPECT_EQ(start.seedDue(full_scan), std::optional<size_t>(2000));  // half kept
  start.end();  // settled
  EXPECT_EQ(start.seedDue(full_scan), std::nullopt);
}

TEST(GlobalStart, TheSeededPosesGatherWhereTheScanFits) {
  World w;
  pcg64 rng(2);
  GlobalStart start(w.field, w.free, w.params, rng);
  start.start();
  const TPose2D truth(12.0, 15.0, 0.03);
  const ScanBeams beams = beamsAt(w.mask, truth);
  std::vector<TPose2D> seeded;
  start.seed(beams, 4000, seeded);
  const PreparedBeams prepared = w.field.prepare(beams);
  double seeded_weight = 0, uniform_weight = 0;
  int near = 0;
  for (const TPose2D& q : seeded) {
    seeded_weight += w.field.weight(q, prepared);
    uniform_weight += w.field.weight(w.free.randomPose(rng), prepared);
    near += std::hypot(q.x - truth.x, q.y - truth.y) < 0.2 && std::abs(q.phi - truth.phi) < 0.05;
  }
  EXPECT_GT(seeded_weight, 2 * uniform_weight);
  // the truth is among the places, with its share of the particles: uniform poses would leave about one there
  EXPECT_GE(near, 12);
}

TEST(GlobalStart, AThinnedSearchChecksItsSettleAFewTimesAtMost) {
  LocalizerParams p;  // every heading, 20 candidates per bin: capped at 50 x max_particles
  p.max_particles = 1000;
  p.global_candidates_per_bin = 20;
  World thinned(p);
  pcg64 rng(3);
  GlobalStart start(thinned.field, thinned.free, p, rng);
  ASSERT_GT(start.thinning(), 1.0);
  EXPECT_EQ(start.candidates(), 50u * 1000u);
  start.start();
  EXPECT_FALSE(start.settleCheckDue(false));  // not settled: nothing to check
  for (int i = 0; i < global_search::kSettleChecks; ++i) EXPECT_TRUE(start.settleCheckDue(true));
  EXPECT_FALSE(start.settleCheckDue(true));
  World dense;  // the narrow heading range: every candidate asked for is drawn
  GlobalStart unthinned(dense.field, dense.free, dense.params, rng);
  unthinned.start();
  EXPECT_LE(unthinned.thinning(), 1.0);
  EXPECT_FALSE(unthinned.settleCheckDue(true));
}

TEST(GlobalStart, ARememberedStartPoseIsRefusedWhereAPlaceElsewhereFitsTheScansBetter) {
  World w;
  pcg64 rng(4);
  GlobalStart start(w.field, w.free, w.params, rng);
  const TPose2D truth(12.0, 15.0, 0.0), elsewhere(20.0, 10.0, 0.0);
  start.startAt(StartPose::kRemembered);
  EXPECT_TRUE(start.checkingStartPose());
  EXPECT_FALSE(start.pending());
  const ScanBeams beams = beamsAt(w.mask, truth);
  EXPECT_FALSE(start.startPoseRefused(beams, elsewhere));  // one contradiction: alike rows may fit a place better
  EXPECT_TRUE(start.startPoseRefused(beams, elsewhere));
  // the robot where it was remembered: kept, and the checks end
  start.startAt(StartPose::kRemembered);
  for (int i = 0; i < global_search::kStartPoseChecks && start.checkingStartPose(); ++i)
    EXPECT_FALSE(start.startPoseRefused(beams, truth)) << "check " << i;
  EXPECT_FALSE(start.checkingStartPose());
  start.startAt(StartPose::kGiven);  // a person's: never checked
  EXPECT_FALSE(start.checkingStartPose());
}
