// A later flight's colours put in the map image's (colour_calibration.h).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <fstream>
#include <stdexcept>
#include <string>

#include "canopy_mcl/colour_calibration.h"
#include "canopy_mcl/errors.h"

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

namespace {

std::string writeFile(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

std::string levels(int count, int start = 0, int step = 1) {
  std::string s = "[";
  for (int v = 0; v < count; ++v) s += (v ? ", " : "") + std::to_string(std::min(255, start + step * v));
  return s + "]";
}

std::string messageOf(const std::string& path) {
  try {
    loadColourCalibration(path);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ColourCalibration, TheFileAUserMakesIsRead) {
  const std::string path = writeFile("calibration.yaml", "format: canopy_mcl/colour_calibration\nversion: 1\n"
                                                         "curves: {blue: " + levels(256) + ", green: " +
                                                         levels(256, 10) + ", red: " + levels(256, 0, 2) + "}\n");
  const ColourCalibration c = loadColourCalibration(path);
  EXPECT_EQ(c.curve[0][100], 100);
  EXPECT_EQ(c.curve[1][100], 110);
  EXPECT_EQ(c.curve[2][100], 200);
  EXPECT_EQ(c.curve[2][200], 255);
}

TEST(ColourCalibration, AFileThatIsNotOneIsNamed) {
  EXPECT_THROW(loadColourCalibration(testing::TempDir() + "missing.yaml"), FileError);
  const std::string curves = ", green: " + levels(256) + ", red: " + levels(256) + "}\n";
  const auto named = [&](const std::string& file, const std::string& text, const std::string& says) {
    const std::string message = messageOf(writeFile(file, text));
    EXPECT_NE(message.find(file), std::string::npos) << message;
    EXPECT_NE(message.find(says), std::string::npos) << message;
  };
  named("map.yaml", "image: map.pgm\nresolution: 0.1\n", "not a colour calibration");
  named("short.yaml", "format: canopy_mcl/colour_calibration\ncurves: {blue: " + levels(255) + curves,
        "curves.blue must be a list of 256 levels");
  named("falls.yaml", "format: canopy_mcl/colour_calibration\ncurves: {blue: " + levels(256, 255, -1) + curves,
        "must not decrease");
  named("words.yaml", "format: canopy_mcl/colour_calibration\ncurves: {blue: [a" + levels(255).replace(0, 1, ", ") +
        curves, "must be a level 0-255");
}
