#include "canopy_mcl/canopy_extractor.h"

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
  requireFinite(p.opening_m, "opening_m", false);
  requireFinite(p.blur_m, "blur_m", false);
  requireFinite(p.joined_fraction, "joined_fraction", true);
  requireFinite(p.joined_image_fraction, "joined_image_fraction", false);
  requireFinite(p.noise_area_m2, "noise_area_m2", false);
  requireFinite(p.min_area_fraction, "min_area_fraction", false);
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(p.band.lower[i]) || !std::isfinite(p.band.upper[i]))
      throw std::invalid_argument("extractCanopies: HSV band bounds must be finite numbers");
}

// Otsu's threshold over the pixels of `gray` where `valid` is set.
double otsuThreshold(const cv::Mat& gray, const cv::Mat& valid) {
  double hist[256] = {0};
  for (int y = 0; y < gray.rows; ++y) {
    const uint8_t* g = gray.ptr<uint8_t>(y);
    const uint8_t* v = valid.ptr<uint8_t>(y);
    for (int x = 0; x < gray.cols; ++x)
      if (v[x]) hist[g[x]] += 1.0;
  }
  double total = 0, sum = 0;
  for (int i = 0; i < 256; ++i) total += hist[i], sum += i * hist[i];
  double w0 = 0, sum0 = 0, best = -1, threshold = 0;
  for (int t = 0; t < 256; ++t) {
    w0 += hist[t];
    sum0 += t * hist[t];
    const double w1 = total - w0;
    if (w0 == 0 || w1 == 0) continue;
    const double m0 = sum0 / w0, m1 = (sum - sum0) / w1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) best = between, threshold = t;
  }
  return threshold;
}

int oddPixels(double metres, double metres_per_pixel) {
  const int px = static_cast<int>(std::lround(metres / metres_per_pixel));
  return px <= 1 ? 1 : (px | 1);
}

// Opening with a square: separable, so much faster than a disc on large images, and the same
// to within a pixel at these sizes.
void openInPlace(cv::Mat& mask, int diameter_px) {
  if (diameter_px <= 1) return;
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_RECT, {diameter_px, diameter_px}));
}

std::vector<std::vector<cv::Point>> outerContours(const cv::Mat& mask, std::vector<double>& areas) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  areas.resize(contours.size());
  for (size_t i = 0; i < contours.size(); ++i) areas[i] = cv::contourArea(contours[i]);
  return contours;
}

// True when the largest region holds most of the band's area and a good part of the image:
// the band has joined canopies and green ground into one region. Decided on the outer contours
// (areas include holes), which the band case needs anyway.
bool joinsEverything(const std::vector<double>& areas, size_t image_px,
                     const CanopyExtractorParams& p) {
  double total = 0, largest = 0;
  for (double a : areas) total += a, largest = std::max(largest, a);
  return total > 0 && largest > p.joined_fraction * total &&
         largest > p.joined_image_fraction * static_cast<double>(image_px);
}

// No-data areas: white or black regions that touch the border and are large (outside a parcel,
// the padding of a rotated raster). Dark shadows or bright roofs inside the image are not.
cv::Mat noDataMask(const cv::Mat& bgr) {
  cv::Mat white, black;
  cv::inRange(bgr, cv::Scalar(250, 250, 250), cv::Scalar(255, 255, 255), white);
  cv::inRange(bgr, cv::Scalar(0, 0, 0), cv::Scalar(5, 5, 5), black);
  cv::Mat extreme = white | black, labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(extreme, labels, stats, centroids, 8, CV_32S);
  std::vector<uint8_t> keep(n, 0);
  const double min_area = 0.005 * static_cast<double>(bgr.total());
  for (int i = 1; i < n; ++i) {
    const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    const bool touches = x == 0 || y == 0 || x + w == bgr.cols || y + h == bgr.rows;
    keep[i] = touches && stats.at<int>(i, cv::CC_STAT_AREA) >= min_area ? 255 : 0;
  }
  cv::Mat out(bgr.size(), CV_8UC1);
  for (int y = 0; y < out.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < out.cols; ++x) o[x] = keep[l[x]];
  }
  return out;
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

}  // namespace

CanopyExtraction extractCanopies(const cv::Mat& bgr, double metres_per_pixel,
                                 const CanopyExtractorParams& params) {
  validate(bgr, metres_per_pixel, params);
  CanopyExtraction out;

  cv::Mat hsv, candidates;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, params.band.lower, params.band.upper, candidates);

  const double px_area = metres_per_pixel * metres_per_pixel;
  double min_area_px = params.min_canopy_area_m2 / px_area;
  std::vector<double> areas;
  std::vector<std::vector<cv::Point>> contours;
  if (params.mode == ExtractionMode::kAuto) {
    const int open_px = oddPixels(params.opening_m, metres_per_pixel);
    openInPlace(candidates, open_px);
    contours = outerContours(candidates, areas);
    if (joinsEverything(areas, bgr.total(), params)) {
      cv::Mat gray, valid;
      cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
      cv::bitwise_not(noDataMask(bgr), valid);
      const double sigma = std::max(1.0, params.blur_m / metres_per_pixel);
      cv::GaussianBlur(gray, gray, cv::Size(), sigma);
      out.used_luminance = true;
      out.luminance_threshold = otsuThreshold(gray, valid);
      cv::threshold(gray, candidates, out.luminance_threshold, 255, cv::THRESH_BINARY_INV);
      candidates &= valid;
      openInPlace(candidates, open_px);
      contours = outerContours(candidates, areas);
    }
  } else {
    // The original filled every contour above the threshold (RETR_LIST), holes included; a
    // hole lies inside its outer contour, so filling the outer contours alone gives the same
    // mask and one contour per canopy.
    contours = outerContours(candidates, areas);
  }

  if (params.mode == ExtractionMode::kAuto) {
    std::vector<double> real;
    const double noise_px = params.noise_area_m2 / px_area;
    for (double a : areas)
      if (a > noise_px) real.push_back(a);
    min_area_px = noise_px;
    if (!real.empty()) {
      std::nth_element(real.begin(), real.begin() + real.size() / 2, real.end());
      min_area_px = std::max(noise_px, params.min_area_fraction * real[real.size() / 2]);
    }
  }
  out.min_area_used_m2 = min_area_px * px_area;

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

  out.mask = cv::Mat::zeros(bgr.size(), CV_8UC1);
  std::vector<std::vector<cv::Point>> kept;
  for (size_t i = 0; i < contours.size(); ++i) {
    if (areas[i] <= min_area_px) continue;
    const cv::Moments m = cv::moments(contours[i]);
    DetectedCanopy canopy;
    canopy.area_m2 = areas[i] * px_area;
    canopy.centroid_px = {m.m10 / m.m00, m.m01 / m.m00};
    canopy.contour = contours[i];
    out.canopies.push_back(std::move(canopy));
    kept.push_back(std::move(contours[i]));
  }
  cv::drawContours(out.mask, kept, -1, cv::Scalar(255), cv::FILLED);
  return out;
}

}  // namespace canopy_mcl
