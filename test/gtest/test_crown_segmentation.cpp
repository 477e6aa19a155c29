// The pieces of auto-mode extraction: the valid area, the seeded watershed, the smoothing.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <set>

#include "canopy_mcl/crown_segmentation.h"
#include "canopy_mcl/seeded_watershed.h"
#include "canopy_mcl/valid_area.h"

using namespace canopy_mcl;

TEST(ValidArea, WhiteOrBlackFillAtTheBorderIsNoData) {
  cv::Mat img(200, 300, CV_8UC3, cv::Scalar(90, 110, 130));
  cv::rectangle(img, {0, 0}, {299, 39}, cv::Scalar(255, 255, 255), cv::FILLED);  // outside the parcel
  cv::rectangle(img, {0, 180}, {299, 199}, cv::Scalar(0, 0, 0), cv::FILLED);     // raster padding
  cv::circle(img, {150, 110}, 10, cv::Scalar(255, 255, 255), cv::FILLED);        // a white roof
  const cv::Mat valid = findValidArea(img);
  EXPECT_EQ(valid.at<uint8_t>(10, 10), 0);
  EXPECT_EQ(valid.at<uint8_t>(190, 10), 0);
  EXPECT_EQ(valid.at<uint8_t>(110, 150), 255) << "white inside the image is not no-data";
  EXPECT_EQ(cv::countNonZero(valid), 300 * 140);
  EXPECT_EQ(cv::countNonZero(findValidArea(cv::Mat(50, 50, CV_8UC3, cv::Scalar(90, 110, 130)))), 2500);
}

TEST(ValidArea, FillOfAnyFlatColourAroundImageryIsNoData) {
  // Textured ground (as any photo), with the white fill of a rotated raster turned beige by a
  // colour correction of the whole image, and a flat beige roof inside.
  cv::Mat img(200, 300, CV_8UC3);
  cv::randu(img, cv::Scalar(60, 70, 80), cv::Scalar(160, 170, 180));
  std::vector<cv::Point> corner{{0, 0}, {120, 0}, {0, 80}};
  cv::fillConvexPoly(img, corner, cv::Scalar(175, 191, 207));
  cv::Mat fill = cv::Mat::zeros(img.size(), CV_8UC1);
  cv::fillConvexPoly(fill, corner, cv::Scalar(255));
  cv::rectangle(img, {200, 60}, {259, 119}, cv::Scalar(175, 191, 207), cv::FILLED);
  const cv::Mat valid = findValidArea(img);
  EXPECT_EQ(valid.at<uint8_t>(5, 5), 0);
  EXPECT_EQ(valid.at<uint8_t>(90, 230), 255) << "a flat patch inside the image is not no-data";
  EXPECT_EQ(cv::countNonZero(valid), 300 * 200 - cv::countNonZero(fill));
  // A registration's warp blends its first row with the black beyond the image: two flat
  // colours 6 apart, and JPEG's +-1 in the fill; the fill is still no-data, whole.
  cv::Mat warped = img.clone();
  warped(cv::Rect(0, 0, 300, 1)).setTo(cv::Scalar(170, 185, 201));
  for (int y = 1; y < 80; y += 2)
    for (int x = 0; x < 120; x += 3)
      if (fill.at<uint8_t>(y, x)) warped.at<cv::Vec3b>(y, x) = {175, 192, 205};
  const cv::Mat warped_valid = findValidArea(warped);
  EXPECT_EQ(cv::countNonZero(warped_valid & fill), 0);
  EXPECT_EQ(warped_valid.at<uint8_t>(90, 230), 255);
  // A drawn background of one colour is ground, whatever else is flat at its border.
  cv::Mat drawn(200, 300, CV_8UC3, cv::Scalar(90, 110, 130));
  cv::fillConvexPoly(drawn, corner, cv::Scalar(175, 191, 207));
  EXPECT_EQ(cv::countNonZero(findValidArea(drawn)), 300 * 200);
}

TEST(ValidArea, ASmoothShadowAtTheBorderIsGround) {
  // A crown's shadow cut by the frame's edge, in imagery resampled to a finer scale (a scan
  // window of the live stream): its colours change by a level or two per pixel, within a flat
  // fill's tolerance, but spread over many colours where fill is one.
  cv::Mat img(200, 300, CV_8UC3);
  cv::randu(img, cv::Scalar(60, 70, 80), cv::Scalar(160, 170, 180));
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 150; ++x) {
      const int d = static_cast<int>(std::lround(3 * std::sin(x / 7.0) + 2 * std::cos(y / 5.0)));
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(47 + d, 49 + d, 59 + d);
    }
  EXPECT_EQ(cv::countNonZero(findValidArea(img)), 300 * 200);
}

TEST(ValidArea, EachFloodOfFillIsJudgedOnItsOwn) {
  // A true fill in one corner and, along the same border, a smooth gradient of about the same
  // grey (7 levels): the fill is no-data, the gradient is ground, though the fill alone would
  // outvote it and the gradient reaches farther from the first run's colour than the fill does.
  for (const int first : {97, 103}) {
    cv::Mat img(200, 300, CV_8UC3);
    cv::theRNG().state = 1;
    cv::randu(img, cv::Scalar(60, 70, 80), cv::Scalar(160, 170, 180));
    img(cv::Rect(0, 0, 100, 80)).setTo(cv::Scalar(100, 100, 100));
    for (int y = 0; y < 60; ++y)
      for (int x = 150; x < 300; ++x) img.at<cv::Vec3b>(y, x) = cv::Vec3b(first + y * 7 / 60, 100, 100);
    const cv::Mat valid = findValidArea(img);
    EXPECT_EQ(valid.at<uint8_t>(40, 50), 0) << "the fill, gradient from " << first;
    EXPECT_EQ(cv::countNonZero(valid(cv::Rect(150, 0, 150, 60))), 150 * 60) << "the gradient from " << first;
  }
}

TEST(ValidArea, AKnownMaskIsCombinedAndChecked) {
  cv::Mat img(100, 100, CV_8UC3, cv::Scalar(90, 110, 130));
  cv::Mat known(img.size(), CV_8UC1, cv::Scalar(255));
  known(cv::Rect(0, 0, 30, 100)).setTo(0);
  EXPECT_EQ(cv::countNonZero(validArea(img, known)), 70 * 100);
  EXPECT_THROW(validArea(img, cv::Mat(10, 10, CV_8UC1)), std::invalid_argument);
  EXPECT_THROW(validArea(img, cv::Mat(100, 100, CV_32FC1)), std::invalid_argument);
}

namespace {

// Two basins side by side, lowest at x = 20 and x = 60 (a 100 x 40 relief).
cv::Mat twoBasins() {
  cv::Mat relief(40, 100, CV_32FC1);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 100; ++x)
      relief.at<float>(y, x) = static_cast<float>(std::min(std::abs(x - 20), std::abs(x - 60)));
  return relief;
}

}  // namespace

TEST(SeededWatershed, RegionsMeetAtTheRidgeAndStayInTheAllowedArea) {
  const cv::Mat relief = twoBasins();
  cv::Mat seeds = cv::Mat::zeros(relief.size(), CV_32SC1);
  seeds.at<int>(20, 20) = 1;
  seeds.at<int>(20, 60) = 2;
  cv::Mat allowed(relief.size(), CV_8UC1, cv::Scalar(255));
  allowed(cv::Rect(85, 0, 15, 40)).setTo(0);
  const cv::Mat labels = seededWatershed(relief, seeds, allowed);
  EXPECT_EQ(labels.at<int>(5, 35), 1);
  EXPECT_EQ(labels.at<int>(5, 45), 2);
  EXPECT_EQ(labels.at<int>(5, 0), 1);
  EXPECT_EQ(labels.at<int>(5, 84), 2);
  EXPECT_EQ(labels.at<int>(5, 90), 0) << "not allowed";
}

TEST(SeededWatershed, RegionsAreConnectedAndHoldTheirSeed) {
  const cv::Mat relief = twoBasins();
  cv::Mat seeds = cv::Mat::zeros(relief.size(), CV_32SC1);
  seeds.at<int>(20, 20) = 1;
  cv::Mat allowed(relief.size(), CV_8UC1, cv::Scalar(255));
  allowed.col(50).setTo(0);  // a wall: the right half cannot be reached from the seed
  const cv::Mat labels = seededWatershed(relief, seeds, allowed);
  EXPECT_EQ(cv::countNonZero(labels.colRange(51, 100)), 0);
  EXPECT_EQ(cv::countNonZero(labels.colRange(0, 50)), 50 * 40);
}

TEST(SeededWatershed, MaxDistanceBoundsARegion) {
  cv::Mat relief(81, 81, CV_32FC1, cv::Scalar(0));
  cv::Mat seeds = cv::Mat::zeros(relief.size(), CV_32SC1);
  seeds.at<int>(40, 40) = 7;
  const cv::Mat labels = seededWatershed(relief, seeds, cv::Mat(relief.size(), CV_8UC1, cv::Scalar(255)), 10.0);
  EXPECT_EQ(labels.at<int>(40, 50), 7);
  EXPECT_EQ(labels.at<int>(40, 52), 0);
  EXPECT_NEAR(cv::countNonZero(labels), M_PI * 100, 0.1 * M_PI * 100);
}

TEST(SeededWatershed, CutsLeaveNoTwoLabelsAdjacent) {
  cv::RNG rng(3);
  cv::Mat labels(60, 60, CV_32SC1);
  rng.fill(labels, cv::RNG::UNIFORM, 0, 4);
  cutBetweenLabels(labels);
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 60; ++x)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= 60 || ny >= 60) continue;
          const int a = labels.at<int>(y, x), b = labels.at<int>(ny, nx);
          ASSERT_FALSE(a && b && a != b) << x << "," << y;
        }
}

TEST(Smooth, ThreeBoxesApproximateTheGaussian) {
  cv::Mat impulse = cv::Mat::zeros(201, 201, CV_32FC1), ours, exact;
  impulse.at<float>(100, 100) = 1.f;
  for (double sigma : {4.0, 10.0, 25.0}) {
    smooth(impulse, ours, sigma);
    cv::GaussianBlur(impulse, exact, cv::Size(), sigma);
    // Same spread: the second moment along x.
    double m2 = 0, total = 0;
    for (int x = 0; x < 201; ++x) {
      const double w = ours.at<float>(100, x);
      m2 += w * (x - 100) * (x - 100), total += w;
    }
    EXPECT_NEAR(std::sqrt(m2 / total), sigma, 0.06 * sigma);
    EXPECT_NEAR(cv::sum(ours)[0], 1.0, 1e-3);
  }
}

TEST(WorkingFactor, IntegerNearestToTheWorkingResolution) {
  EXPECT_EQ(workingFactor(0.026, 0.13), 5);
  EXPECT_EQ(workingFactor(0.2, 0.13), 1);
  EXPECT_EQ(workingFactor(0.0157, 0.13), 8);
}
