#include "canopy_mcl/colour_calibration.h"

#include <opencv2/core.hpp>
#include <yaml-cpp/yaml.h>

#include <stdexcept>
#include <string>

#include "canopy_mcl/errors.h"
#include "canopy_mcl/valid_area.h"
#include "yaml_file.h"

namespace canopy_mcl {
namespace {

std::string sizeText(const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); }

using Histogram = std::array<double, 256>;

// Per channel, over `where`.
std::array<Histogram, 3> histograms(const cv::Mat& bgr, const cv::Mat& where) {
  std::array<Histogram, 3> h{};
  for (int y = 0; y < bgr.rows; ++y) {
    const uint8_t* c = bgr.ptr<uint8_t>(y);
    const uint8_t* w = where.ptr<uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x)
      if (w[x])
        for (int k = 0; k < 3; ++k) h[k][c[3 * x + k]] += 1.0;
  }
  return h;
}

// Each level's place in its distribution: the cumulative share below it plus half its own (a
// level held by many pixels maps to the middle of the reference's run of them).
Histogram midCumulative(const Histogram& h, double total) {
  Histogram cum{};
  double below = 0;
  for (int v = 0; v < 256; ++v) {
    cum[v] = (below + 0.5 * h[v]) / total;
    below += h[v];
  }
  return cum;
}

// The reference level at each source level's place (linear between the reference's levels).
std::array<uint8_t, 256> matchingCurve(const Histogram& source, const Histogram& reference, double total) {
  const Histogram s = midCumulative(source, total), r = midCumulative(reference, total);
  std::array<uint8_t, 256> curve{};
  int j = 0;
  for (int v = 0; v < 256; ++v) {
    while (j < 255 && r[j + 1] <= s[v]) ++j;
    double level = j;
    if (j < 255 && r[j + 1] > r[j] && s[v] > r[j]) level += (s[v] - r[j]) / (r[j + 1] - r[j]);
    if (s[v] <= r[0]) level = 0;
    curve[v] = static_cast<uint8_t>(std::min(255.0, std::max(0.0, level + 0.5)));
  }
  return curve;
}

}  // namespace

ColourCalibration calibrateColours(const cv::Mat& bgr, const cv::Mat& valid, const cv::Mat& reference,
                                   const cv::Mat& reference_valid) {
  if (bgr.empty() || bgr.type() != CV_8UC3 || reference.empty() || reference.type() != CV_8UC3)
    throw std::invalid_argument("colour calibration: both images must be 8-bit BGR");
  if (bgr.size() != reference.size())
    throw std::invalid_argument("colour calibration: the image (" + sizeText(bgr) +
                                ") must be registered onto the reference's pixels (" + sizeText(reference) + ")");
  const cv::Mat both = validArea(bgr, valid) & validArea(reference, reference_valid);
  ColourCalibration out;
  out.overlap_px = cv::countNonZero(both);
  if (out.overlap_px < kMinCalibrationOverlapPx)
    throw std::invalid_argument("colour calibration: the images cover " + std::to_string(out.overlap_px) +
                                " pixels in common, under " + std::to_string(kMinCalibrationOverlapPx) +
                                " (is the image registered onto the reference?)");
  const auto source = histograms(bgr, both), target = histograms(reference, both);
  for (int k = 0; k < 3; ++k) out.curve[k] = matchingCurve(source[k], target[k], out.overlap_px);
  return out;
}

namespace {

std::array<uint8_t, 256> curveOf(const YAML::Node& node, const std::string& path, const char* name) {
  if (!node || !node.IsSequence() || node.size() != 256)
    throw std::invalid_argument(path + ": curves." + name + " must be a list of 256 levels");
  std::array<uint8_t, 256> curve{};
  for (size_t v = 0; v < 256; ++v) {
    int level = -1;
    try {
      level = node[v].as<int>();
    } catch (const YAML::Exception&) {
    }
    if (level < 0 || level > 255)
      throw std::invalid_argument(path + ": curves." + name + "[" + std::to_string(v) + "] must be a level 0-255");
    if (v > 0 && level < curve[v - 1])
      throw std::invalid_argument(path + ": curves." + name + " must not decrease (at level " + std::to_string(v) +
                                  ")");
    curve[v] = static_cast<uint8_t>(level);
  }
  return curve;
}

}  // namespace

ColourCalibration loadColourCalibration(const std::string& path) {
  const YAML::Node doc = loadYamlFile(path, "colour calibration");
  if (!doc.IsMap() || !doc["format"] || !doc["format"].IsScalar() ||
      doc["format"].Scalar() != "canopy_mcl/colour_calibration")
    throw std::invalid_argument(path + ": not a colour calibration (format: canopy_mcl/colour_calibration)");
  const YAML::Node curves = doc["curves"];
  ColourCalibration out;
  const char* names[3] = {"blue", "green", "red"};
  for (int k = 0; k < 3; ++k) out.curve[k] = curveOf(curves ? curves[names[k]] : YAML::Node(), path, names[k]);
  return out;
}

cv::Mat applyColourCalibration(const cv::Mat& bgr, const ColourCalibration& calibration, const cv::Mat& valid) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw std::invalid_argument("colour calibration: the image must be 8-bit BGR");
  cv::Mat lut(1, 256, CV_8UC3);
  for (int v = 0; v < 256; ++v)
    for (int k = 0; k < 3; ++k) lut.at<cv::Vec3b>(0, v)[k] = calibration.curve[k][v];
  cv::Mat out;
  cv::LUT(bgr, lut, out);
  if (!valid.empty()) bgr.copyTo(out, valid == 0);
  return out;
}

}  // namespace canopy_mcl
