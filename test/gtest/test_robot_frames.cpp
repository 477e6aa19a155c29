// The LocalizationNodelet's reading of the robot's frames: odometry at a scan's time, the
// sensor's mounting looked up once, and what it says when tf has neither.
#include <gtest/gtest.h>
#include <tf2/LinearMath/Quaternion.h>

#include <cmath>

#include "robot_frames.h"

namespace canopy_mcl {
namespace {

geometry_msgs::TransformStamped transform(const std::string& parent, const std::string& child, double t,
                                          double x, double y, double yaw) {
  geometry_msgs::TransformStamped m;
  m.header.frame_id = parent, m.child_frame_id = child, m.header.stamp = ros::Time(t);
  m.transform.translation.x = x, m.transform.translation.y = y;
  tf2::Quaternion q;
  q.setRPY(0, 0, yaw);
  m.transform.rotation.x = q.x(), m.transform.rotation.y = q.y(), m.transform.rotation.z = q.z();
  m.transform.rotation.w = q.w();
  return m;
}

TEST(RobotFrames, OdometryAtTheScansTimeFromTf) {
  tf2_ros::Buffer tf;
  tf.setTransform(transform("odom", "base_link", 1.0, 0.0, 0.0, 0.0), "test");
  tf.setTransform(transform("odom", "base_link", 2.0, 1.0, 0.5, 0.4), "test");
  RobotFrames frames(tf, "odom", "base_link", false);
  std::string why;
  const auto odom = frames.odometryAt(ros::Time(1.5), why);
  ASSERT_TRUE(odom) << why;
  EXPECT_NEAR(odom->x, 0.5, 1e-9);
  EXPECT_NEAR(odom->y, 0.25, 1e-9);
  EXPECT_NEAR(odom->phi, 0.2, 1e-9);
  EXPECT_FALSE(frames.odometryAt(ros::Time(3.0), why)) << "no extrapolation past the last transform";
  EXPECT_NE(why.find("no odometry odom -> base_link at the scan's time"), std::string::npos) << why;
}

TEST(RobotFrames, OdometryFromTheTopicIsTheLastMessage) {
  tf2_ros::Buffer tf;
  RobotFrames frames(tf, "odom", "base_link", true);
  std::string why;
  EXPECT_FALSE(frames.odometryAt(ros::Time(1.0), why));
  EXPECT_EQ(why, "no nav_msgs/Odometry received on odom yet");
  nav_msgs::OdometryPtr msg(new nav_msgs::Odometry);
  msg->pose.pose.position.x = 3.0;
  msg->pose.pose.orientation.w = 1.0;
  frames.onOdom(msg);
  const auto odom = frames.odometryAt(ros::Time(1.0), why);
  ASSERT_TRUE(odom);
  EXPECT_DOUBLE_EQ(odom->x, 3.0);
}

TEST(RobotFrames, TheMountingIsLookedUpOnceAndKept) {
  tf2_ros::Buffer tf;
  RobotFrames frames(tf, "odom", "base_link", false);
  std::string why;
  bool first = true;
  const auto own = frames.mountingOf("base_link", why, first);
  ASSERT_TRUE(own);
  EXPECT_FALSE(first);
  EXPECT_EQ(own->x, 0.0);
  EXPECT_FALSE(frames.mountingOf("laser", why, first)) << "no base_link -> laser yet";
  EXPECT_NE(why.find("no transform base_link -> laser"), std::string::npos) << why;
  tf.setTransform(transform("base_link", "laser", 0.0, 0.3, 0.1, M_PI / 2), "test", true);
  const auto m = frames.mountingOf("laser", why, first);
  ASSERT_TRUE(m) << why;
  EXPECT_TRUE(first);
  EXPECT_NEAR(m->x, 0.3, 1e-12);
  EXPECT_NEAR(m->phi, M_PI / 2, 1e-12);
  tf.setTransform(transform("base_link", "laser", 0.0, 9.0, 9.0, 0.0), "test", true);
  const auto again = frames.mountingOf("laser", why, first);
  EXPECT_FALSE(first);
  EXPECT_NEAR(again->x, 0.3, 1e-12) << "a lidar's mounting does not move: the first one is kept";
}

}  // namespace
}  // namespace canopy_mcl
