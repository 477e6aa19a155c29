// One map from two flights: a later flight's image put in the map image's colours before its
// canopies are extracted.
//
// Another flight's light (exposure, white balance, the camera's tone curve) moves every colour
// rule of the extraction: the vegetation index's threshold and, most of all, the soil-hue rule,
// which a warmer light turns on over soil-coloured crowns. Each channel's distribution over the
// ground both images cover is matched to the map image's (histogram matching: one monotonic
// curve per channel), so both images are read by the same rules. What the light cannot explain
// (a tree felled, grass mown) stays: a curve per channel cannot move one place and not another.
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <string>

namespace canopy_mcl {

struct ColourCalibration {
  std::array<std::array<uint8_t, 256>, 3> curve{};  // per channel (B, G, R): level -> level
  int overlap_px = 0;                               // the pixels the curves were fitted on
};

// Fewer pixels than this in common leave the curves to noise.
inline constexpr int kMinCalibrationOverlapPx = 10000;

// The curves that put `bgr` in the colours of `reference` (both CV_8UC3, the same size: the
// image registered onto the reference's pixels). `valid`, `reference_valid` (optional, CV_8UC1,
// non-zero = covered): the pixels each really covers; the no-data fill is found in any case
// (valid_area.h). Throws std::invalid_argument naming the problem on images of another type or
// size, or an overlap under kMinCalibrationOverlapPx.
ColourCalibration calibrateColours(const cv::Mat& bgr, const cv::Mat& valid, const cv::Mat& reference,
                                   const cv::Mat& reference_valid);

// A calibration as the file a user makes once from a registered pair (extract_canopies --reference
// --calibration-out) for the live path (VirtualScanNodelet ~colour_calibration): YAML with
// `format: canopy_mcl/colour_calibration` and `curves: {blue, green, red}`, 256 levels each.
// Throws FileError (unreadable) or std::invalid_argument (not such a file, a curve of another
// length or outside 0-255, or not monotonic), the message naming the file and the problem.
ColourCalibration loadColourCalibration(const std::string& path);

// `bgr` through the curves; outside `valid` (when given) it is left as it is: fill, not imagery.
cv::Mat applyColourCalibration(const cv::Mat& bgr, const ColourCalibration& calibration,
                               const cv::Mat& valid = cv::Mat());

}  // namespace canopy_mcl
