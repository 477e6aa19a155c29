// A later flight's colours put in the map image's (colour_calibration.h).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <stdexcept>

#include "canopy_mcl/colour_calibration.h"

using namespace canopy_mcl;

namespace {

// Textured ground with darker green discs: an orchard's colours, no fill.
cv::Mat orchard() {
  cv::Mat img(300, 400, CV_8UC3);
  cv::randu(img, cv::Scalar(90, 120, 150), cv::Scalar(130, 160, 190));
  cv::RNG rng(3);
  for (int i = 0; i < 40; ++i)
    cv::circle(img, {rng.uniform(20, 380), rng.uniform(20, 280)}, rng.uniform(8, 18),
               cv::Scalar(rng.uniform(40, 60), rng.uniform(80, 100), rng.uniform(50, 70)), cv::FILLED);
  return img;
}

// Another light: each channel scaled (exposure and white balance).
cv::Mat relit(const cv::Mat& img, cv::Scalar gains) {
  cv::Mat f, out;
  img.convertTo(f, CV_32FC3);
  cv::multiply(f, gains, f);
  f.convertTo(out, CV_8UC3);
  return out;
}

double meanAbsDifference(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  const cv::Scalar m = cv::mean(d);
  return (m[0] + m[1] + m[2]) / 3;
}

}  // namespace

TEST(ColourCalibration, AnotherLightIsUndone) {
  const cv::Mat map = orchard();
  const cv::Mat later = relit(map, {0.69, 0.75, 0.81});  // darker and warmer
  ASSERT_GT(meanAbsDifference(later, map), 20);
  const ColourCalibration c = calibrateColours(later, cv::Mat(), map, cv::Mat());
  EXPECT_EQ(c.overlap_px, 300 * 400);
  EXPECT_LT(meanAbsDifference(applyColourCalibration(later, c), map), 1.0);
}

TEST(ColourCalibration, TheSameImageIsLeftAsItIs) {
  const cv::Mat map = orchard();
  const cv::Mat out = applyColourCalibration(map, calibrateColours(map, cv::Mat(), map, cv::Mat()));
  EXPECT_EQ(cv::norm(out, map, cv::NORM_INF), 0);
}

TEST(ColourCalibration, OnlyTheOverlapIsFittedAndOnlyTheValidAreaChanged) {
  const cv::Mat map = orchard();
  cv::Mat later = relit(map, {0.8, 0.8, 0.8});
  cv::Mat valid(map.size(), CV_8UC1, cv::Scalar(255));
  valid(cv::Rect(0, 0, 100, 300)).setTo(0);
  later(cv::Rect(0, 0, 100, 300)).setTo(cv::Scalar(255, 0, 255));  // no data: anything may be there
  const ColourCalibration c = calibrateColours(later, valid, map, cv::Mat());
  EXPECT_EQ(c.overlap_px, 300 * 300);
  const cv::Mat out = applyColourCalibration(later, c, valid);
  const cv::Rect inside(100, 0, 300, 300);
  EXPECT_LT(meanAbsDifference(out(inside), map(inside)), 1.0);
  EXPECT_EQ(out.at<cv::Vec3b>(10, 10), cv::Vec3b(255, 0, 255)) << "outside the valid area it is left as it is";
}

TEST(ColourCalibration, ImagesThatCannotBeMatchedAreNamed) {
  const cv::Mat map = orchard();
  try {
    calibrateColours(map(cv::Rect(0, 0, 200, 300)).clone(), cv::Mat(), map, cv::Mat());
    FAIL() << "another size";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("registered onto the reference"), std::string::npos) << e.what();
  }
  cv::Mat valid = cv::Mat::zeros(map.size(), CV_8UC1);
  valid(cv::Rect(0, 0, 50, 50)).setTo(255);
  try {
    calibrateColours(map, valid, map, cv::Mat());
    FAIL() << "too small an overlap";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("2500 pixels in common"), std::string::npos) << e.what();
  }
  EXPECT_THROW(calibrateColours(cv::Mat(300, 400, CV_8UC1, cv::Scalar(9)), cv::Mat(), map, cv::Mat()),
               std::invalid_argument);
}
