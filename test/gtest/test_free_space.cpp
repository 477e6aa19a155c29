// The free space (free_space.h): where random poses go, and the prefetching draws that leave them unchanged.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "canopy_mcl/canopy_map.h"
#include "free_space.h"

using namespace canopy_mcl;
using mrpt::math::TPose2D;

namespace {

// 20 x 10 m at 0.1 m/px, origin (-5, 2): one crown of 3 m radius at (5, 7) and the left half unknown (not free).
CanopyMap halfMap() {
  cv::Mat mask = cv::Mat::zeros(100, 200, CV_8UC1);
  cv::circle(mask, cv::Point(100, 50), 30, 255, -1);
  CanopyMap map = buildCanopyMap(mask, 0.1);
  map.image(cv::Rect(0, 0, 100, 100)).setTo(kMapInterior);
  map.origin_x = -5, map.origin_y = 2;
  return map;
}

}  // namespace

TEST(FreeSpace, RandomPosesAreUniformOverTheFreeCellsWithinTheHeadingRange) {
  const CanopyMap map = halfMap();
  const FreeSpace free(map, -0.2, 0.3);
  EXPECT_GT(free.freeCells(), 0u);
  EXPECT_LT(free.freeCells(), 100u * 100u);  // the right half, less its part of the crown
  pcg64 rng(1);
  int top = 0, bottom = 0;  // two free 3 x 3 m corners
  const int n = 40000;
  for (int i = 0; i < n; ++i) {
    const TPose2D q = free.randomPose(rng);
    ASSERT_TRUE(free.isFree(q.x, q.y)) << q.x << ", " << q.y;
    ASSERT_GE(q.x, 5.0);  // the left half is unknown
    ASSERT_GT(std::hypot(q.x - 5.0, q.y - 7.0), 2.7);  // off the crown
    ASSERT_GE(q.phi, -0.2);
    ASSERT_LE(q.phi, 0.3);
    top += q.x >= 12.0 && q.y >= 9.0;
    bottom += q.x >= 12.0 && q.y < 5.0;
  }
  const double expected = n * 9.0 / (free.freeCells() * 0.01), sd = std::sqrt(expected);
  EXPECT_NEAR(top, expected, 4 * sd);
  EXPECT_NEAR(bottom, expected, 4 * sd);
}

TEST(FreeSpace, IsFreeKnowsTheMapsEdgesAndCells) {
  const CanopyMap map = halfMap();
  const FreeSpace free(map, 0, 0);
  EXPECT_EQ(free.minX(), -5.0);
  EXPECT_EQ(free.minY(), 2.0);
  EXPECT_DOUBLE_EQ(free.maxX(), 15.0);
  EXPECT_DOUBLE_EQ(free.maxY(), 12.0);
  EXPECT_TRUE(free.isFree(14.95, 11.95));
  EXPECT_FALSE(free.isFree(15.05, 11.95));  // off the map
  EXPECT_FALSE(free.isFree(14.95, 1.95));
  EXPECT_FALSE(free.isFree(0.0, 5.0));  // unknown
  EXPECT_FALSE(free.isFree(5.0, 7.0));  // the crown
}

TEST(FreeSpace, TheDrawsThatPrefetchAreTheEnginesDraws) {
  const CanopyMap map = halfMap();
  const FreeSpace free(map, -M_PI, M_PI);
  pcg64 plain(5), engine(5);
  {
    FreeSpace::Draws draws(free, engine);
    for (int i = 0; i < 1000; ++i) {
      const TPose2D a = free.randomPose(plain), b = free.randomPose(draws);
      ASSERT_EQ(a.x, b.x);
      ASSERT_EQ(a.y, b.y);
      ASSERT_EQ(a.phi, b.phi);
      ASSERT_EQ(plain(), draws());  // any other use of a draw too
    }
  }
  EXPECT_EQ(plain(), engine());  // the engine has stepped with them
}

TEST(FreeSpace, AMapWithoutAFreeCellIsRefused) {
  CanopyMap map = halfMap();
  map.image.setTo(kMapInterior);
  EXPECT_THROW(FreeSpace(map, 0, 0), std::invalid_argument);
}
