// Vehicle detection and scale calibration.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "canopy_mcl/scale_calibration.h"
#include "canopy_mcl/vehicle_detector.h"

using namespace canopy_mcl;

TEST(VehicleDetector, FindsTheLargestPurpleBlob) {
  cv::Mat img(300, 400, CV_8UC3, cv::Scalar(70, 95, 135));
  const cv::Scalar purple(217, 101, 43);  // H 220 deg, S 80 %, V 85 %
  cv::rectangle(img, {200, 100}, {219, 115}, purple, cv::FILLED);  // marker
  cv::rectangle(img, {50, 50}, {52, 52}, purple, cv::FILLED);       // small speck
  const auto v = detectVehicle(img);
  ASSERT_TRUE(v.has_value());
  EXPECT_NEAR(v->pixel.x, 209.5, 0.6);
  EXPECT_NEAR(v->pixel.y, 107.5, 0.6);
}

// A stream frame is searched coarse to fine: the pixel must be the full-resolution search's,
// and a marker too small for the coarse search must still be found.
TEST(VehicleDetector, CoarseToFineOnAStreamFrameGivesTheFullResolutionPixel) {
  cv::Mat img(1080, 1920, CV_8UC3, cv::Scalar(70, 95, 135));
  const cv::Scalar purple(217, 101, 43);
  cv::circle(img, {1203, 417}, 16, purple, cv::FILLED);
  cv::rectangle(img, {300, 300}, {303, 302}, purple, cv::FILLED);  // a speck
  const auto v = detectVehicle(img);
  ASSERT_TRUE(v.has_value());
  EXPECT_NEAR(v->pixel.x, 1203.0, 0.01);
  EXPECT_NEAR(v->pixel.y, 417.0, 0.01);
  const auto crop = detectVehicle(img(cv::Rect(1100, 300, 200, 200)).clone());  // under 256 px: one search
  ASSERT_TRUE(crop.has_value());
  EXPECT_NEAR(crop->pixel.x + 1100, v->pixel.x, 1e-9);
  EXPECT_NEAR(crop->pixel.y + 300, v->pixel.y, 1e-9);
  cv::Mat tiny(1080, 1920, CV_8UC3, cv::Scalar(70, 95, 135));
  cv::rectangle(tiny, {701, 501}, {702, 502}, purple, cv::FILLED);  // 2 x 2 px: between every 4th pixel
  const auto t = detectVehicle(tiny);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(t->pixel.x, 701.5, 0.6);
  EXPECT_NEAR(t->pixel.y, 501.5, 0.6);
}

// A marker that points forward (a triangle, apex ahead) gives the vehicle's heading; a
// rectangle its axis only (front or back unknown); a disc neither.
TEST(VehicleDetector, TheMarkersShapeGivesTheVehiclesOrientation) {
  const cv::Scalar ground(70, 95, 135), purple(217, 101, 43);
  auto drawn = [&](double heading, const std::vector<cv::Point2d>& shape) {
    cv::Mat img(300, 400, CV_8UC3, ground);
    const double c = std::cos(heading), s = std::sin(heading);
    std::vector<cv::Point> poly;
    for (const auto& q : shape)  // shape in metres-like units, x forward, y left; image y down
      poly.emplace_back(static_cast<int>(std::lround(200 + c * q.x - s * q.y)),
                        static_cast<int>(std::lround(150 - (s * q.x + c * q.y))));
    cv::fillPoly(img, std::vector<std::vector<cv::Point>>{poly}, purple, cv::LINE_8);
    return img;
  };
  const std::vector<cv::Point2d> triangle{{16, 0}, {-8, 9}, {-8, -9}};  // centroid at 0
  const std::vector<cv::Point2d> rectangle{{12, 8}, {-12, 8}, {-12, -8}, {12, -8}};
  for (double h : {0.0, 0.7, 2.0, 3.1, -1.2, -2.6}) {
    const auto t = detectVehicle(drawn(h, triangle));
    ASSERT_TRUE(t.has_value());
    EXPECT_NEAR(std::remainder(t->heading - h, 2 * M_PI), 0.0, 0.06) << "heading " << h;
    const auto r = detectVehicle(drawn(h, rectangle));
    ASSERT_TRUE(r.has_value());
    EXPECT_TRUE(std::isnan(r->heading)) << "heading " << h;
    EXPECT_NEAR(std::remainder(r->axis - h, M_PI), 0.0, 0.06) << "heading " << h;
    EXPECT_GE(r->axis, 0.0);
    EXPECT_LT(r->axis, M_PI);
  }
  // a small marker (12 x 9 px, as the synthetic UGV's at 0.05 m/px) too
  const std::vector<cv::Point2d> small{{8, 0}, {-4, 4.5}, {-4, -4.5}};
  for (double h : {0.0, 1.0, -2.0}) {
    const auto t = detectVehicle(drawn(h, small));
    ASSERT_TRUE(t.has_value());
    EXPECT_NEAR(std::remainder(t->heading - h, 2 * M_PI), 0.0, 0.15) << "small marker, heading " << h;
  }
  cv::Mat disc(300, 400, CV_8UC3, ground);
  cv::circle(disc, {200, 150}, 12, purple, cv::FILLED);
  const auto d = detectVehicle(disc);
  ASSERT_TRUE(d.has_value());
  EXPECT_TRUE(std::isnan(d->axis));
  EXPECT_TRUE(std::isnan(d->heading));
}

TEST(VehicleDetector, NotVisibleWithoutAMarker) {
  const cv::Mat img(300, 400, CV_8UC3, cv::Scalar(40, 120, 70));
  EXPECT_FALSE(detectVehicle(img).has_value());
  EXPECT_THROW(detectVehicle(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(detectVehicle(cv::Mat(5, 5, CV_8UC1)), std::invalid_argument);
}

TEST(ScaleCalibration, RecoversMetresPerPixelFromARotatedGridOfTrees) {
  // 6 rows x 9 trees, 7.1 m x 5.9 m, at 0.05 m/px, rotated by 20 deg, with planting jitter.
  const double mpp = 0.05, angle = 20 * M_PI / 180;
  std::mt19937 rng(3);
  std::normal_distribution<double> jitter(0.0, 0.1 / mpp);
  std::vector<cv::Point2d> c;
  for (int r = 0; r < 6; ++r)
    for (int t = 0; t < 9; ++t) {
      if (r == 2 && t == 4) continue;  // a missing tree
      const double u = t * 5.9 / mpp, v = r * 7.1 / mpp;
      c.push_back({500 + u * std::cos(angle) - v * std::sin(angle) + jitter(rng),
                   300 + u * std::sin(angle) + v * std::cos(angle) + jitter(rng)});
    }
  const ScaleEstimate e = estimateScale(c, 7.1, 5.9);
  EXPECT_NEAR(e.metres_per_pixel, mpp, 0.01 * mpp);
  EXPECT_NEAR(e.row_direction, angle, 0.03);
  EXPECT_THROW(estimateScale({{0, 0}, {1, 1}}, 7.1, 5.9), std::invalid_argument);
  EXPECT_THROW(estimateScale(c, 0.0, 5.9), std::invalid_argument);
}
