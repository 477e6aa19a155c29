// When the nodelets' tf feed takes time to have gone back (a bag's loop) and when not.
#include <gtest/gtest.h>

#include "tf_feed.h"

namespace canopy_mcl {
namespace {

ros::Time at(double s) { return ros::Time(s); }

TEST(TfTimeline, ALoopedBagGoesBackInTimeOnceForAllFrames) {
  TfTimeline timeline;
  for (double t = 90.0; t <= 100.0; t += 0.1) {
    EXPECT_FALSE(timeline.wentBack("base_link", at(t)));
    EXPECT_FALSE(timeline.wentBack("uav_camera", at(t)));
  }
  EXPECT_TRUE(timeline.wentBack("base_link", at(0.0)));
  // the other frames' first transforms of the new time do not clear the buffer again
  EXPECT_FALSE(timeline.wentBack("uav_camera", at(0.0)));
  EXPECT_FALSE(timeline.wentBack("base_link", at(0.1)));
}

TEST(TfTimeline, AnEstimatePublishedLateIsNotTimeGoingBack) {
  TfTimeline timeline;
  for (double t = 0.0; t <= 5.0; t += 0.1) EXPECT_FALSE(timeline.wentBack("base_link", at(t)));
  // map -> odom for the scan at 3 s, after a slow update, while the odometry is at 5 s
  EXPECT_FALSE(timeline.wentBack("odom", at(3.1)));
  EXPECT_FALSE(timeline.wentBack("base_link", at(5.1)));
  EXPECT_FALSE(timeline.wentBack("odom", at(3.3)));
}

TEST(TfTimeline, JitterWithinASecondIsNotALoop) {
  TfTimeline timeline;
  EXPECT_FALSE(timeline.wentBack("base_link", at(10.0)));
  EXPECT_FALSE(timeline.wentBack("base_link", at(9.2)));
  EXPECT_TRUE(timeline.wentBack("base_link", at(8.0)));
}

}  // namespace
}  // namespace canopy_mcl
