// simulateRun: the offline loop, and the pose a robot would use at every step.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <vector>

#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/localizer.h"
#include "canopy_mcl/simulated_run.h"

using namespace canopy_mcl;
using mrpt::math::TPose2D;

namespace {

// 30 x 30 m at 0.1 m/px: crowns of 1.2 m every 4 m along rows 5 m apart (along x), some missing.
cv::Mat orchard() {
  cv::Mat mask(300, 300, CV_8UC1, cv::Scalar(0));
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 7; ++j) {
      if ((i == 1 && j == 2) || (i == 3 && j == 4) || (i == 4 && j == 1)) continue;
      const double x = 2.0 + 4 * j, y = 2.5 + 5 * i;
      cv::circle(mask, {static_cast<int>(x / 0.1), static_cast<int>(y / 0.1)}, 12, 255, -1);
    }
  return mask;
}

}  // namespace

TEST(SimulatedRun, ThePoseFollowsTheOdometryBetweenUpdates) {
  const cv::Mat mask = orchard();
  LocalizerParams p;
  p.max_particles = 5000;
  p.seed = 7;
  p.initial_heading_min = -kPaperHeadingRange, p.initial_heading_max = kPaperHeadingRange;  // the paper's start
  Localizer loc(buildCanopyMap(mask, 0.1), p);
  SimulatedRunInput in;
  in.metres_per_pixel = 0.1;
  for (int k = 0; k < 420; ++k) {  // along the aisle at y = 15 m, 1.5 m/s at 30 Hz
    in.truth.push_back({4.0 + 0.05 * k, 15.0, 0.0});
    in.odometry.push_back({0.05 * k, 0.0, 0.0});  // the odom frame starts at its origin
  }
  const std::vector<SimulatedStep> steps = simulateRun(loc, mask, in);
  double held = 0, composed = 0;
  int n = 0, updates = 0;
  for (size_t k = 1; k < steps.size(); ++k) {
    const SimulatedStep& s = steps[k];
    ASSERT_TRUE(s.have_estimate);
    if (s.updated) {  // at a new estimate the pose is the estimate
      ++updates;
      EXPECT_DOUBLE_EQ(s.pose.x, s.estimate.mean.x);
      EXPECT_DOUBLE_EQ(s.pose.y, s.estimate.mean.y);
    } else {          // between estimates it moves as the odometry did (heading ~0 here)
      const double step = std::hypot(s.pose.x - steps[k - 1].pose.x, s.pose.y - steps[k - 1].pose.y);
      EXPECT_NEAR(step, 0.05, 0.01) << k;
    }
    if (k >= 330) {   // converged by then (about step 250)
      held += std::hypot(s.estimate.mean.x - in.truth[k].x, s.estimate.mean.y - in.truth[k].y);
      composed += std::hypot(s.pose.x - in.truth[k].x, s.pose.y - in.truth[k].y);
      ++n;
    }
  }
  // 21 m at update_min_d 0.2 m: about 84 filter updates; amcl's rule publishes after every
  // second (resample_interval 2), so about 42 new estimates
  EXPECT_GT(updates, 35);
  EXPECT_LT(updates, 50);
  // the confidence flag: not during the global search, nearly always once converged
  EXPECT_FALSE(steps[5].estimate.converged);
  int flagged = 0;
  for (size_t k = 330; k < steps.size(); ++k) flagged += steps[k].estimate.converged;
  EXPECT_GT(flagged, 0.9 * (steps.size() - 330));
  EXPECT_EQ(steps.back().estimate.clusters, 1);
  EXPECT_LT(composed / n, 0.3);
  // the held estimate lags up to update_min_d (0.2 m) behind; the composed pose does not
  EXPECT_LT(composed / n, held / n - 0.05) << "held " << held / n << " m, composed " << composed / n << " m";
}
