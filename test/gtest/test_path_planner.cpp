// Trajectory planning: traversal cost from a canopy mask and 8-connected A*.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>

#include "canopy_mcl/path_planner.h"

using namespace canopy_mcl;

namespace {
constexpr double kRes = 0.05;  // m/px

double length(const std::vector<cv::Point>& path) {
  double l = 0;
  for (size_t i = 1; i < path.size(); ++i) l += std::hypot(path[i].x - path[i - 1].x, path[i].y - path[i - 1].y);
  return l;
}
}  // namespace

TEST(TraversalCost, IsCheapInTheOpenCostlyNearCanopiesAndImpassableDeepInside) {
  cv::Mat mask = cv::Mat::zeros(200, 200, CV_8UC1);
  cv::circle(mask, {100, 100}, 40, 255, cv::FILLED);  // a 2 m crown
  const cv::Mat cost = traversalCost(mask, kRes);
  EXPECT_FLOAT_EQ(cost.at<float>(100, 5), 1.0f);                      // 3 m from the crown
  EXPECT_GT(cost.at<float>(100, 58), 1.0f);                            // 0.1 m outside
  EXPECT_GT(cost.at<float>(100, 58), cost.at<float>(100, 50));         // rising towards it
  EXPECT_FLOAT_EQ(cost.at<float>(100, 65), 50.0f);                     // under the crown's edge
  EXPECT_TRUE(std::isinf(cost.at<float>(100, 100)));                   // at the trunk
  EXPECT_THROW(traversalCost(cv::Mat(), kRes), std::invalid_argument);
  EXPECT_THROW(traversalCost(mask, 0.0), std::invalid_argument);
}

TEST(PlanPath, GoesStraightInTheOpenAndIsEightConnected) {
  const cv::Mat cost(100, 100, CV_32F, cv::Scalar(1.0f));
  const auto path = planPath(cost, {10, 20}, {80, 60});
  ASSERT_GE(path.size(), 2u);
  EXPECT_EQ(path.front(), cv::Point(10, 20));
  EXPECT_EQ(path.back(), cv::Point(80, 60));
  for (size_t i = 1; i < path.size(); ++i) {
    EXPECT_LE(std::abs(path[i].x - path[i - 1].x), 1);
    EXPECT_LE(std::abs(path[i].y - path[i - 1].y), 1);
  }
  // optimal on a uniform 8-connected grid: 40 diagonal + 30 straight steps
  EXPECT_NEAR(length(path), 40 * std::sqrt(2.0) + 30, 1e-6);
}

TEST(PlanPath, GoesAroundACanopyRatherThanUnderIt) {
  cv::Mat mask = cv::Mat::zeros(200, 300, CV_8UC1);
  cv::circle(mask, {150, 100}, 30, 255, cv::FILLED);
  const cv::Mat cost = traversalCost(mask, kRes);
  const auto path = planPath(cost, {20, 100}, {280, 100});
  for (const auto& p : path) EXPECT_EQ(mask.at<uint8_t>(p), 0) << "under the canopy at " << p;
  double closest = 1e9;
  for (const auto& p : path) closest = std::min(closest, std::hypot(p.x - 150.0, p.y - 100.0));
  EXPECT_GT(closest, 30.0);
}

TEST(PlanPath, PassesUnderTouchingCrownsWhenThatIsTheOnlyWay) {
  // A wall of crowns, touching, across the whole image: the path has to cross under their edges
  // where they meet, never through a trunk.
  cv::Mat mask = cv::Mat::zeros(200, 200, CV_8UC1);
  for (int y = -20; y <= 220; y += 50) cv::circle(mask, {100, y}, 27, 255, cv::FILLED);  // overlapping by 4 px
  const cv::Mat cost = traversalCost(mask, kRes);
  const auto path = planPath(cost, {10, 100}, {190, 100});
  int under = 0;
  for (const auto& p : path) {
    under += mask.at<uint8_t>(p) != 0;
    EXPECT_TRUE(std::isfinite(cost.at<float>(p)));
  }
  EXPECT_GT(under, 0);
}

TEST(PlanPath, NamesTheProblemWithBadEnds) {
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
  cv::rectangle(mask, {45, 0}, {55, 99}, 255, cv::FILLED);  // a wall deeper than max_depth
  TraversalCostParams p;
  p.max_depth_m = 0.1;
  const cv::Mat cost = traversalCost(mask, kRes, p);
  EXPECT_THROW(planPath(cost, {-1, 5}, {10, 10}), std::invalid_argument);   // outside
  EXPECT_THROW(planPath(cost, {50, 50}, {10, 10}), std::invalid_argument);  // impassable
  EXPECT_THROW(planPath(cost, {10, 50}, {90, 50}), std::runtime_error);     // walled off
}
