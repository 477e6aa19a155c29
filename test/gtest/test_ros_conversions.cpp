// ROS <-> core conversions (src/nodelets/ros_conversions.h), one test each.
#include <gtest/gtest.h>

#include <cmath>

#include <tf2_geometry_msgs/tf2_geometry_msgs.h>

#include "../../src/nodelets/ros_conversions.h"

using namespace canopy_mcl;
using mrpt::math::TPose2D;

TEST(RosConversions, OccupancyGridRoundTripKeepsCellsRowsAndOrigin) {
  CanopyMap map;
  map.resolution = 0.05, map.origin_x = -3, map.origin_y = 2, map.origin_yaw = 0;
  map.image = cv::Mat(4, 5, CV_8UC1, cv::Scalar(kMapFree));
  map.image.at<uint8_t>(0, 1) = kMapOutline;   // top row of the image
  map.image.at<uint8_t>(3, 4) = kMapInterior;  // bottom row
  const nav_msgs::OccupancyGrid grid = toOccupancyGrid(map, "map", ros::Time(5));
  EXPECT_EQ(grid.header.frame_id, "map");
  EXPECT_EQ(grid.info.width, 5u);
  EXPECT_EQ(grid.info.height, 4u);
  EXPECT_EQ(grid.data[3 * 5 + 1], 100);  // the grid's row 0 is the image's bottom row
  EXPECT_EQ(grid.data[0 * 5 + 4], -1);
  EXPECT_EQ(grid.data[0], 0);
  const CanopyMap back = toCanopyMap(grid);
  EXPECT_EQ(cv::countNonZero(back.image != map.image), 0);
  EXPECT_EQ(back.resolution, 0.05);  // the decimal, not the float's 0.0500000007
  EXPECT_DOUBLE_EQ(back.origin_x, -3);
  EXPECT_DOUBLE_EQ(back.origin_y, 2);
}

TEST(RosConversions, OccupancyGridIsReadTrinaryAsMapServer) {
  nav_msgs::OccupancyGrid grid;
  grid.info.width = 4, grid.info.height = 1, grid.info.resolution = 0.1f;
  grid.info.origin.orientation.w = 1;
  grid.data = {0, 19, 50, 65};
  const CanopyMap map = toCanopyMap(grid);
  EXPECT_EQ(map.image.at<uint8_t>(0, 0), kMapFree);
  EXPECT_EQ(map.image.at<uint8_t>(0, 1), kMapFree);
  EXPECT_EQ(map.image.at<uint8_t>(0, 2), kMapInterior);
  EXPECT_EQ(map.image.at<uint8_t>(0, 3), kMapOutline);
}

TEST(RosConversions, LaserScanBothWays) {
  VirtualScan v;
  v.ranges = {1.f, INFINITY, NAN};
  v.angle_min = -1, v.angle_max = 1, v.angle_increment = 1, v.range_min = 0.1f, v.range_max = 6.5f;
  std_msgs::Header h;
  h.frame_id = "base_link";
  const sensor_msgs::LaserScan msg = toLaserScan(v, h);
  EXPECT_EQ(msg.header.frame_id, "base_link");
  EXPECT_EQ(msg.ranges.size(), 3u);
  EXPECT_FLOAT_EQ(msg.angle_max, 1);
  const Scan s = toScan(msg);
  EXPECT_EQ(s.ranges.size(), 3u);
  EXPECT_FLOAT_EQ(s.ranges[0], 1);
  EXPECT_TRUE(std::isinf(s.ranges[1]) && std::isnan(s.ranges[2]));
  EXPECT_FLOAT_EQ(s.angle_min, -1);
  EXPECT_FLOAT_EQ(s.angle_increment, 1);
  EXPECT_FLOAT_EQ(s.range_max, 6.5f);
}

TEST(RosConversions, PosesAndTransformsKeepTheHeading) {
  for (double yaw : {0.0, 0.7, -2.5, M_PI}) {
    const TPose2D p(1.5, -2, yaw);
    const TPose2D back = toPose2D(toPoseMsg(p));
    EXPECT_DOUBLE_EQ(back.x, 1.5);
    EXPECT_DOUBLE_EQ(back.y, -2);
    EXPECT_NEAR(std::remainder(back.phi - yaw, 2 * M_PI), 0, 1e-12) << yaw;
    geometry_msgs::Transform t;
    t.translation.x = p.x, t.translation.y = p.y;
    t.rotation = toPoseMsg(p).orientation;
    EXPECT_NEAR(std::remainder(toPose2D(t).phi - yaw, 2 * M_PI), 0, 1e-12);
  }
  // map -> odom = (map -> base) (odom -> base)^-1 puts base where the filter says
  const TPose2D map_base(10, 5, 0.5), odom_base(2, 1, -0.3);
  const tf2::Transform map_odom = toTransform(map_base) * toTransform(odom_base).inverse();
  const tf2::Vector3 base = map_odom * tf2::Vector3(odom_base.x, odom_base.y, 0);
  EXPECT_NEAR(base.x(), 10, 1e-12);
  EXPECT_NEAR(base.y(), 5, 1e-12);
}

TEST(RosConversions, AGeoreferenceIsTheUtmToMapTransform) {
  const Georeference g{"EPSG:32633", 601594.8, 4568241.2, 0.3};
  const geometry_msgs::TransformStamped t = toTransform(g, "utm", "map", ros::Time(5));
  EXPECT_EQ(t.header.frame_id, "utm");
  EXPECT_EQ(t.child_frame_id, "map");
  EXPECT_EQ(t.header.stamp, ros::Time(5));
  // a map point 10 m along the map's x axis lies 10 m along yaw from the origin in UTM
  tf2::Transform tf;
  tf2::fromMsg(t.transform, tf);
  const tf2::Vector3 p = tf * tf2::Vector3(10, 0, 0);
  EXPECT_NEAR(p.x(), 601594.8 + 10 * std::cos(0.3), 1e-6);
  EXPECT_NEAR(p.y(), 4568241.2 + 10 * std::sin(0.3), 1e-6);
  EXPECT_NEAR(p.z(), 0, 1e-12);
}

TEST(RosConversions, CovarianceUsesTheXYYawBlock) {
  Eigen::Matrix3d c;
  c << 1, 2, 3, 2, 4, 5, 3, 5, 6;
  const auto six = toCovariance6(c);
  EXPECT_EQ(six[0], 1);
  EXPECT_EQ(six[1], 2);
  EXPECT_EQ(six[5], 3);        // x-yaw
  EXPECT_EQ(six[6 + 1], 4);    // y-y
  EXPECT_EQ(six[35], 6);       // yaw-yaw
  EXPECT_EQ(six[14], 0);       // z-z untouched
  EXPECT_EQ(toCovariance3(six), c);
}

TEST(RosConversions, ImagesOfOtherEncodingsAreRefused) {
  sensor_msgs::Image msg;
  msg.encoding = "mono16";
  msg.width = msg.height = 2;
  msg.step = 4;
  msg.data.assign(8, 0);
  cv::Mat out;
  std::string error;
  EXPECT_FALSE(imageToBgr(msg, out, error));
  EXPECT_NE(error.find("mono16"), std::string::npos);
  msg.encoding = "rgb8";
  msg.step = 6;
  msg.data = {255, 0, 0, 0, 255, 0, 0, 0, 255, 1, 2, 3};
  ASSERT_TRUE(imageToBgr(msg, out, error)) << error;
  EXPECT_EQ(out.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 255));  // red, as BGR
}

TEST(RosConversions, AnImageWhoseSizesDisagreeIsRefusedBeforeItIsRead) {
  sensor_msgs::Image msg;  // height x step overflows 32 bits to a size the data seems to have
  msg.encoding = "bgr8";
  msg.height = 65536, msg.width = 21845, msg.step = 65537;
  msg.data.assign(65536, 0);
  cv::Mat out;
  std::string error;
  EXPECT_FALSE(imageToBgr(msg, out, error));
  EXPECT_NE(error.find("image sizes disagree: 21845 x 65536 px, step 65537 (at least 65535), 65536 bytes"),
            std::string::npos) << error;
  msg.height = 2, msg.width = 2, msg.step = 5;  // a row shorter than its pixels
  msg.data.assign(10, 0);
  EXPECT_FALSE(imageToBgr(msg, out, error));
  msg.width = 0, msg.step = 0, msg.data.clear();
  EXPECT_FALSE(imageToBgr(msg, out, error));
}

TEST(RosConversions, CameraInfoAndTheCamerasTfGiveItsModelAndPose) {
  sensor_msgs::CameraInfo info;
  info.width = 640, info.height = 360;
  info.distortion_model = "plumb_bob";
  info.D = {-0.1, 0.01, 0, 0, 0};
  info.K = {400, 0, 319.5, 0, 400, 179.5, 0, 0, 1};
  PinholeCamera camera;
  std::string error;
  ASSERT_TRUE(toPinholeCamera(info, camera, error)) << error;
  EXPECT_EQ(camera.width, 640);
  EXPECT_DOUBLE_EQ(camera.K(0, 2), 319.5);
  EXPECT_DOUBLE_EQ(camera.D[1], 0.01);
  info.distortion_model = "equidistant";
  EXPECT_FALSE(toPinholeCamera(info, camera, error));
  EXPECT_NE(error.find("equidistant"), std::string::npos);
  info.distortion_model = "plumb_bob";
  info.K[0] = 0;
  EXPECT_FALSE(toPinholeCamera(info, camera, error));
  // a nadir camera 25 m up, its image's x axis to the north: the tf's rotation is the pose's
  const CameraPose nadir = nadirCamera(0, 0, 25, M_PI / 2);
  tf2::Matrix3x3 m;
  for (int i = 0; i < 3; ++i) m[i].setValue(nadir.rotation(i, 0), nadir.rotation(i, 1), nadir.rotation(i, 2));
  tf2::Quaternion q;
  m.getRotation(q);
  geometry_msgs::Transform t;
  t.translation.z = 25;
  t.rotation.x = q.x(), t.rotation.y = q.y(), t.rotation.z = q.z(), t.rotation.w = q.w();
  const CameraPose back = toCameraPose(t);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(back.rotation.val[i], nadir.rotation.val[i], 1e-9);
  EXPECT_DOUBLE_EQ(back.position[2], 25);
}

TEST(RosConversions, FilterStatsCarryTheUpdateTheEstimateAndTheNodesCounts) {
  UpdateReport r;
  r.updated = r.resampled = true;
  r.valid_beams = 28;
  r.skipped_beams = 2;
  r.random_particles = 7;
  r.seconds = 0.002;
  PoseEstimate e;
  e.particles = 5000;
  e.cluster_weight = 0.95;
  e.clusters = 1;
  e.converged = true;
  std_msgs::Header h;
  h.stamp = ros::Time(12.5);
  h.frame_id = "map";
  const canopy_mcl::FilterStats s = toFilterStats(r, e, 3, {4, 5}, h);
  EXPECT_EQ(s.header.frame_id, "map");
  EXPECT_EQ(s.header.stamp, ros::Time(12.5));
  EXPECT_EQ(s.particles, 5000u);
  EXPECT_EQ(s.valid_beams, 28u);
  EXPECT_EQ(s.skipped_beams, 2u);
  EXPECT_EQ(s.random_particles, 7u);
  EXPECT_TRUE(s.resampled && s.converged);
  EXPECT_FALSE(s.scan_skipped || s.seeded);
  EXPECT_DOUBLE_EQ(s.cluster_weight, 0.95);
  EXPECT_EQ(s.skipped_scans, 3u);
  EXPECT_EQ(s.lost_scans, 4u);
  EXPECT_EQ(s.dropped_scans, 5u);
}
