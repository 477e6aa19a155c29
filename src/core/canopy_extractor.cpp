#include "canopy_mcl/canopy_extractor.h"

#include "canopy_mcl/crown_segmentation.h"
#include "canopy_mcl/extractor_params.h"
#include "canopy_mcl/valid_area.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace canopy_mcl {

ExtractionMode parseExtractionMode(const std::string& name) {
  if (name == "paper") return ExtractionMode::kPaper;
  if (name == "auto") return ExtractionMode::kAuto;
  throw std::invalid_argument("unknown canopy extraction mode '" + name +
                              "' (expected 'paper' or 'auto')");
}

const char* toString(ExtractionMode mode) {
  return mode == ExtractionMode::kPaper ? "paper" : "auto";
}

SoilHueRule parseSoilHueRule(const std::string& name) {
  if (name == "auto") return SoilHueRule::kAuto;
  if (name == "on") return SoilHueRule::kOn;
  if (name == "off") return SoilHueRule::kOff;
  throw std::invalid_argument("unknown soil-hue rule '" + name + "' (expected 'auto', 'on' or 'off')");
}

const char* toString(SoilHueRule rule) {
  return rule == SoilHueRule::kOn ? "on" : rule == SoilHueRule::kOff ? "off" : "auto";
}

namespace {

void requireFinite(double value, const char* name, bool positive) {
  if (!std::isfinite(value) || (positive && !(value > 0.0)) || (!positive && value < 0.0))
    throw std::invalid_argument(std::string("extractCanopies: ") + name + " must be " +
                                (positive ? "positive" : "non-negative") + " and finite, got " +
                                std::to_string(value));
}

void validate(const cv::Mat& bgr, double metres_per_pixel, const CanopyExtractorParams& p) {
  if (bgr.empty()) throw std::invalid_argument("extractCanopies: empty image");
  if (bgr.type() != CV_8UC3)
    throw std::invalid_argument(
        "extractCanopies: expected an 8-bit BGR image (CV_8UC3), got OpenCV type " +
        std::to_string(bgr.type()));
  requireFinite(metres_per_pixel, "metres per pixel", true);
  requireFinite(p.min_canopy_area_m2, "min_canopy_area_m2", false);
  try {
    checkExtractorParams(p);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("extractCanopies: ") + e.what());
  }
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(p.band.lower[i]) || !std::isfinite(p.band.upper[i]))
      throw std::invalid_argument("extractCanopies: HSV band bounds must be finite numbers");
}

std::vector<std::vector<cv::Point>> outerContours(const cv::Mat& mask, std::vector<double>& areas) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  areas.resize(contours.size());
  for (size_t i = 0; i < contours.size(); ++i) areas[i] = cv::contourArea(contours[i]);
  return contours;
}

// Splits touching crowns in `mask` (in place). Seeds: the maxima of the distance to the
// background that are at least 0.4 typical radii deep and one typical radius apart (maxima
// closer than half a radius are one seed). Every canopy pixel then belongs to its nearest seed
// (a Voronoi split inside the canopies, which cuts touching crowns across their neck), and the
// borders between two seeds' pixels become background, 2 px wide so that 8-connected contours
// do not leak across.
void separateTouching(cv::Mat& mask, double typical_radius_px) {
  if (typical_radius_px < 2) return;
  cv::Mat dist, dilated;
  cv::distanceTransform(mask, dist, cv::DIST_L2, 5);
  const int k = 2 * static_cast<int>(std::lround(0.8 * typical_radius_px)) + 1;
  cv::dilate(dist, dilated, cv::getStructuringElement(cv::MORPH_ELLIPSE, {k, k}));
  cv::Mat peaks = (dist >= dilated - 1e-3f) & (dist > 0.4 * typical_radius_px);
  const int m = 2 * static_cast<int>(std::lround(0.25 * typical_radius_px)) + 1;
  cv::dilate(peaks, peaks, cv::getStructuringElement(cv::MORPH_ELLIPSE, {m, m}));
  peaks &= mask;
  cv::Mat not_seed, seed_dist, nearest;
  cv::bitwise_not(peaks, not_seed);
  cv::distanceTransform(not_seed, seed_dist, nearest, cv::DIST_L2, cv::DIST_MASK_5,
                        cv::DIST_LABEL_CCOMP);
  cv::Mat cut = cv::Mat::zeros(mask.size(), CV_8UC1);
  for (int y = 0; y + 1 < mask.rows; ++y) {
    const uint8_t* m0 = mask.ptr<uint8_t>(y);
    const uint8_t* m1 = mask.ptr<uint8_t>(y + 1);
    const int* l0 = nearest.ptr<int>(y);
    const int* l1 = nearest.ptr<int>(y + 1);
    uint8_t* c = cut.ptr<uint8_t>(y);
    for (int x = 0; x + 1 < mask.cols; ++x) {
      if (!m0[x]) continue;
      if ((m0[x + 1] && l0[x + 1] != l0[x]) || (m1[x] && l1[x] != l0[x])) c[x] = 255;
    }
  }
  cv::dilate(cut, cut, cv::getStructuringElement(cv::MORPH_RECT, {2, 2}));
  mask.setTo(0, cut);
}


// A working-resolution valid area at the image's size (the given mask's own pixels where there
// is one). Pixels beyond the last whole block take the block next to them.
cv::Mat fullSize(const cv::Mat& small, cv::Size size, const cv::Mat& known) {
  cv::Mat full;
  if (small.size() == size) {
    full = small.clone();
  } else {
    const int fx = std::max(1, size.width / small.cols), fy = std::max(1, size.height / small.rows);
    cv::resize(small, full, {small.cols * fx, small.rows * fy}, 0, 0, cv::INTER_NEAREST);
    cv::copyMakeBorder(full, full, 0, size.height - full.rows, 0, size.width - full.cols, cv::BORDER_REPLICATE);
  }
  if (!known.empty()) full.setTo(0, known == 0);
  return full;
}

// Contours of a working-resolution mask, at the image's resolution (pixel centres map to pixel
// centres): the outer ones, or with `hierarchy` the outer ones and their holes.
// With `labels`, `label_of` receives the label under each contour's first point (a pixel of
// the region it outlines).
std::vector<std::vector<cv::Point>> scaledContours(const cv::Mat& mask, double scale,
                                                   std::vector<cv::Vec4i>* hierarchy = nullptr,
                                                   const cv::Mat* labels = nullptr,
                                                   std::vector<int32_t>* label_of = nullptr) {
  std::vector<std::vector<cv::Point>> contours;
  if (hierarchy)
    cv::findContours(mask, contours, *hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);
  else
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  if (labels && label_of) {
    label_of->clear();
    for (const auto& c : contours) label_of->push_back(c.empty() ? 0 : labels->at<int32_t>(c[0]));
  }
  if (scale == 1.0) return contours;
  const double k = 1.0 / scale;
  for (auto& c : contours)
    for (cv::Point& q : c) {
      const cv::Point2d p = centreAligned(q, k, k);
      q = {static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))};
    }
  return contours;
}

// Auto mode: trees found at the working resolution, outlined at the image's own.
void extractAuto(const cv::Mat& bgr, const cv::Mat& known_valid, double metres_per_pixel,
                 const CanopyExtractorParams& params, CanopyExtraction& out) {
  // The valid area once, at the image's own pixels: resampling to the working resolution
  // smooths the texture that tells a flat fill of any colour from imagery (valid_area.h).
  // An image valid throughout keeps no mask: nothing is then tested per pixel.
  cv::Mat valid = validArea(bgr, known_valid);
  if (cv::countNonZero(valid) == static_cast<int>(valid.total())) valid.release();
  const CrownSegmentation crowns = segmentCrowns(bgr, valid, metres_per_pixel, params);
  out.valid_area_m2 = cv::countNonZero(crowns.valid) * metres_per_pixel * metres_per_pixel /
                      (crowns.scale * crowns.scale);
  out.valid = fullSize(crowns.valid, bgr.size(), valid);
  out.vegetation_threshold = crowns.threshold;
  out.crown_radius_m = crowns.crown_radius_m;
  out.soil_hue_used = crowns.soil_hue_used;
  out.min_area_used_m2 = crowns.min_area_m2;
  // Trees are 8-separated, so each outer contour is one tree.
  std::vector<int32_t> tree_of;
  std::vector<std::vector<cv::Point>> contours =
      scaledContours(crowns.labels > 0, crowns.scale, nullptr, &crowns.labels, &tree_of);
  const double px_area = metres_per_pixel * metres_per_pixel;
  const double k = 1.0 / crowns.scale;
  for (size_t i = 0; i < contours.size(); ++i) {
    auto& c = contours[i];
    const cv::Moments m = cv::moments(c);
    if (m.m00 <= 0) continue;
    DetectedCanopy canopy;
    canopy.area_m2 = m.m00 * px_area;
    canopy.centroid_px = {m.m10 / m.m00, m.m01 / m.m00};
    const int32_t t = tree_of[i];
    const bool placed = t > 0 && static_cast<size_t>(t) < crowns.positions.size() && crowns.positions[t].x >= 0;
    canopy.position_px = placed ? centreAligned(crowns.positions[t], k, k) : canopy.centroid_px;
    canopy.contour = std::move(c);
    out.canopies.push_back(std::move(canopy));
  }
  // The canopy area with its holes (the ground between crowns that encircle it).
  std::vector<cv::Vec4i> hierarchy;
  const auto area = scaledContours(crowns.canopy, crowns.scale, &hierarchy);
  cv::drawContours(out.mask, area, -1, cv::Scalar(255), cv::FILLED, cv::LINE_8, hierarchy);
}

// The published Algorithm 1 (and its optional crown split).
void extractPaper(const cv::Mat& bgr, const cv::Mat& known_valid, double metres_per_pixel,
                  const CanopyExtractorParams& params, CanopyExtraction& out) {

  cv::Mat hsv, candidates;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, params.band.lower, params.band.upper, candidates);
  if (!known_valid.empty()) candidates.setTo(0, known_valid == 0);
  const double px_area = metres_per_pixel * metres_per_pixel;
  const double min_area_px = params.min_canopy_area_m2 / px_area;
  out.min_area_used_m2 = params.min_canopy_area_m2;
  // The original filled every contour above the threshold (RETR_LIST), holes included; a hole
  // lies inside its outer contour, so filling the outer contours alone gives the same mask and
  // one contour per canopy.
  std::vector<double> areas;
  std::vector<std::vector<cv::Point>> contours = outerContours(candidates, areas);
  if (params.separate_touching) {
    // Typical crown: the median of the canopies kept so far.
    std::vector<double> kept_areas;
    for (double a : areas)
      if (a > min_area_px) kept_areas.push_back(a);
    if (!kept_areas.empty()) {
      std::nth_element(kept_areas.begin(), kept_areas.begin() + kept_areas.size() / 2,
                       kept_areas.end());
      cv::Mat filled = cv::Mat::zeros(bgr.size(), CV_8UC1);
      for (size_t i = 0; i < contours.size(); ++i)
        if (areas[i] > min_area_px)
          cv::drawContours(filled, contours, static_cast<int>(i), cv::Scalar(255), cv::FILLED);
      separateTouching(filled, std::sqrt(kept_areas[kept_areas.size() / 2] / M_PI));
      contours = outerContours(filled, areas);
    }
  }

  std::vector<std::vector<cv::Point>> kept;
  for (size_t i = 0; i < contours.size(); ++i) {
    if (areas[i] <= min_area_px) continue;
    const cv::Moments m = cv::moments(contours[i]);
    DetectedCanopy canopy;
    canopy.area_m2 = areas[i] * px_area;
    canopy.centroid_px = {m.m10 / m.m00, m.m01 / m.m00};
    canopy.position_px = canopy.centroid_px;
    canopy.contour = contours[i];
    out.canopies.push_back(std::move(canopy));
    kept.push_back(std::move(contours[i]));
  }
  cv::drawContours(out.mask, kept, -1, cv::Scalar(255), cv::FILLED);
}

}  // namespace

CanopyExtraction extractCanopies(const cv::Mat& bgr, double metres_per_pixel,
                                 const CanopyExtractorParams& params, const cv::Mat& known_valid) {
  validate(bgr, metres_per_pixel, params);
  if (!known_valid.empty() && (known_valid.type() != CV_8UC1 || known_valid.size() != bgr.size()))
    throw std::invalid_argument("extractCanopies: the valid-area mask must be 8-bit, single-channel and " +
                                std::to_string(bgr.cols) + " x " + std::to_string(bgr.rows) +
                                " like the image, got " + std::to_string(known_valid.cols) + " x " +
                                std::to_string(known_valid.rows) + " of OpenCV type " +
                                std::to_string(known_valid.type()));
  CanopyExtraction out;
  out.mask = cv::Mat::zeros(bgr.size(), CV_8UC1);
  if (params.mode == ExtractionMode::kAuto) {
    extractAuto(bgr, known_valid, metres_per_pixel, params, out);
  } else {
    // The band holds no no-data fill (white and black have no saturation): the valid area is
    // only measured here (at the working resolution: an area, not an outline).
    const int factor = workingFactor(metres_per_pixel, params.working_resolution_m);
    cv::Mat small, known;
    downsampleBlocks(bgr, known_valid, factor, cv::INTER_NEAREST, small, known);
    const cv::Mat small_valid = validArea(small, known);
    out.valid_area_m2 = cv::countNonZero(small_valid) * metres_per_pixel * metres_per_pixel * factor * factor;
    out.valid = fullSize(small_valid, bgr.size(), known_valid);
    extractPaper(bgr, known_valid, metres_per_pixel, params, out);
  }
  // One component per tree: the crowns filled (cut apart, they do not touch). In paper mode the
  // mask is already that: its outer contours filled.
  if (params.mode == ExtractionMode::kPaper) {
    out.trees = out.mask.clone();
  } else {
    out.trees = cv::Mat::zeros(bgr.size(), CV_8UC1);
    std::vector<std::vector<cv::Point>> outlines;
    for (const DetectedCanopy& c : out.canopies) outlines.push_back(c.contour);
    cv::drawContours(out.trees, outlines, -1, cv::Scalar(255), cv::FILLED);
  }
  return out;
}

cv::Rect scanWindow(cv::Size frame, cv::Point2d origin_px, double reach_px, int grid) {
  if (!(reach_px >= 0) || !std::isfinite(origin_px.x) || !std::isfinite(origin_px.y) || grid < 1) return {};
  const int r = static_cast<int>(std::ceil(reach_px));
  const int u = static_cast<int>(std::floor(origin_px.x + 0.5)), v = static_cast<int>(std::floor(origin_px.y + 0.5));
  if (u < 0 || v < 0 || u >= frame.width || v >= frame.height) return {};
  auto down = [grid](int a) { return std::max(0, a / grid * grid); };  // a >= 0 after max
  auto up = [grid](int a, int limit) { return std::min(limit, (a + grid - 1) / grid * grid); };
  const int x0 = down(std::max(0, u - r)), y0 = down(std::max(0, v - r));
  const int x1 = up(u + r + 1, frame.width), y1 = up(v + r + 1, frame.height);
  return {x0, y0, x1 - x0, y1 - y0};
}

CanopyExtraction extractCanopiesAround(const cv::Mat& bgr, cv::Point2d origin_px, double reach_px,
                                       double metres_per_pixel, const CanopyExtractorParams& params) {
  validate(bgr, metres_per_pixel, params);
  if (!(reach_px > 0) || !std::isfinite(reach_px))
    throw std::invalid_argument("extractCanopiesAround: the scan's reach must be a positive number of pixels, got " +
                                std::to_string(reach_px));
  // On the working resolution's block grid: the window's blocks are the whole frame's, and so
  // are the outlines drawn from them.
  const int grid = params.mode == ExtractionMode::kAuto ? workingFactor(metres_per_pixel, params.working_resolution_m) : 1;
  const cv::Rect w = scanWindow(bgr.size(), origin_px, reach_px, grid);
  // The window's extraction, its images placed in the frame's and its outlines moved there.
  const auto inFrame = [&](const cv::Mat& window_image) {
    cv::Mat frame = cv::Mat::zeros(bgr.size(), CV_8UC1);
    if (!window_image.empty()) window_image.copyTo(frame(w));
    return frame;
  };
  CanopyExtraction out;
  if (!w.empty()) out = extractCanopies(bgr(w), metres_per_pixel, params);  // else: outside the frame
  out.mask = inFrame(out.mask), out.trees = inFrame(out.trees), out.valid = inFrame(out.valid);
  for (DetectedCanopy& c : out.canopies) {
    for (cv::Point& p : c.contour) p += w.tl();
    c.centroid_px += cv::Point2d(w.tl());
  }
  return out;
}

}  // namespace canopy_mcl
