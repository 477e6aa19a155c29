#include "canopy_mcl/valid_area.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

namespace canopy_mcl {

namespace {

bool extreme(const cv::Vec3b& c) {
  return (c[0] >= 250 && c[1] >= 250 && c[2] >= 250) || (c[0] <= 5 && c[1] <= 5 && c[2] <= 5);
}

bool borderHasExtremes(const cv::Mat& bgr) {
  for (int x = 0; x < bgr.cols; ++x)
    if (extreme(bgr.at<cv::Vec3b>(0, x)) || extreme(bgr.at<cv::Vec3b>(bgr.rows - 1, x))) return true;
  for (int y = 0; y < bgr.rows; ++y)
    if (extreme(bgr.at<cv::Vec3b>(y, 0)) || extreme(bgr.at<cv::Vec3b>(y, bgr.cols - 1))) return true;
  return false;
}

constexpr int kFlatTolerance = 3;  // a flat fill's pixels differ by at most this per channel
constexpr double kTexturedShare = 0.2;  // imagery: at least this share of pixels textured (texturedShare)

int colourDistance(const cv::Vec3b& a, const cv::Vec3b& b) {
  return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
}

constexpr double kFillModalShare = 0.5;  // no-data: at least this share within 1 of its modal colour

// Whether `colours` are one colour, give or take speckles: at least kFillModalShare of them
// within 1 per channel of their modal colour. Fill is one colour (with JPEG's speckles, or a
// warp's blended rows); a smooth shadow, above all in imagery resampled to a finer scale,
// stays within kFlatTolerance of its neighbours but spreads over many colours. The colours are
// one flood's, within 2 * kFlatTolerance of its seed's colour `centre` per channel (its
// FIXED_RANGE), so the box counted around `centre` holds every one of them.
bool oneColour(const std::vector<cv::Vec3b>& colours, const cv::Vec3b& centre) {
  constexpr int kSide = 4 * kFlatTolerance + 1;
  std::vector<int> count(kSide * kSide * kSide, 0);
  for (const cv::Vec3b& c : colours) {
    int i = 0;
    for (int ch = 0; ch < 3; ++ch) i = i * kSide + std::clamp(c[ch] - centre[ch] + 2 * kFlatTolerance, 0, kSide - 1);
    ++count[i];
  }
  const int mode = static_cast<int>(std::max_element(count.begin(), count.end()) - count.begin());
  const int offset[3] = {mode / (kSide * kSide), mode / kSide % kSide, mode % kSide};
  int near = 0;  // the 3 x 3 x 3 bins around the mode
  for (int b = std::max(0, offset[0] - 1); b <= std::min(kSide - 1, offset[0] + 1); ++b)
    for (int g = std::max(0, offset[1] - 1); g <= std::min(kSide - 1, offset[1] + 1); ++g)
      for (int r = std::max(0, offset[2] - 1); r <= std::min(kSide - 1, offset[2] + 1); ++r)
        near += count[(b * kSide + g) * kSide + r];
  return !colours.empty() && near >= kFillModalShare * static_cast<double>(colours.size());
}

// A flat colour along the border and where its runs start (to flood its fill from).
struct FlatColour {
  cv::Vec3b colour;
  std::vector<cv::Point> seeds;
};

// The colours of flat fill along the border: runs of at least min_run border pixels (walked
// around the image) each within kFlatTolerance of the run's first. Ground, even bare soil, has
// texture that breaks such runs within a few pixels.
std::vector<FlatColour> flatBorderColours(const cv::Mat& bgr, int min_run) {
  std::vector<cv::Point> ring;
  for (int x = 0; x < bgr.cols; ++x) ring.emplace_back(x, 0);
  for (int y = 1; y < bgr.rows; ++y) ring.emplace_back(bgr.cols - 1, y);
  for (int x = bgr.cols - 2; x >= 0 && bgr.rows > 1; --x) ring.emplace_back(x, bgr.rows - 1);
  for (int y = bgr.rows - 2; y > 0 && bgr.cols > 1; --y) ring.emplace_back(0, y);
  std::vector<FlatColour> colours;
  size_t start = 0;
  for (size_t i = 1; i <= ring.size(); ++i) {
    const cv::Vec3b first = bgr.at<cv::Vec3b>(ring[start]);
    if (i < ring.size() && colourDistance(bgr.at<cv::Vec3b>(ring[i]), first) <= kFlatTolerance) continue;
    if (static_cast<int>(i - start) >= min_run) {
      auto known = std::find_if(colours.begin(), colours.end(), [&](const FlatColour& c) {
        return colourDistance(c.colour, first) <= kFlatTolerance;
      });
      if (known == colours.end()) known = colours.insert(colours.end(), FlatColour{first, {}});
      known->seeds.push_back(ring[start]);
    }
    start = i;
  }
  return colours;
}

// The share of pixels that differ from their right-hand neighbour by more than the flat fill's
// tolerance, among those that `where` marks: imagery is textured, a drawn background is not.
double texturedShare(const cv::Mat& bgr, const cv::Mat& where) {
  size_t count = 0, textured = 0;
  for (int y = 0; y < bgr.rows; y += 2) {
    const cv::Vec3b* c = bgr.ptr<cv::Vec3b>(y);
    const uint8_t* m = where.ptr<uint8_t>(y);
    for (int x = 0; x + 1 < bgr.cols; x += 2)
      if (m[x]) ++count, textured += colourDistance(c[x], c[x + 1]) > kFlatTolerance;
  }
  return count ? static_cast<double>(textured) / static_cast<double>(count) : 0.0;
}

// Components of `candidate` that touch the image border and cover at least min_area pixels.
cv::Mat borderRegions(const cv::Mat& candidate, double min_area) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(candidate, labels, stats, centroids, 8, CV_32S);
  std::vector<uint8_t> fill(n, 0);
  for (int i = 1; i < n; ++i) {
    const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    const bool touches = x == 0 || y == 0 || x + w == candidate.cols || y + h == candidate.rows;
    if (touches && stats.at<int>(i, cv::CC_STAT_AREA) >= min_area) fill[i] = 255;
  }
  cv::Mat out(candidate.size(), CV_8UC1);
  for (int y = 0; y < out.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < out.cols; ++x) o[x] = fill[l[x]];
  }
  return out;
}

// The colours of one flood (mask value `value` in floodFill's mask, one pixel larger than the
// image on each side) within its bounding box, every second row and column.
std::vector<cv::Vec3b> floodColours(const cv::Mat& bgr, const cv::Mat& flooded, const cv::Rect& box, int value) {
  std::vector<cv::Vec3b> colours;
  for (int y = box.y; y < box.y + box.height; y += 2) {
    const cv::Vec3b* c = bgr.ptr<cv::Vec3b>(y);
    const uint8_t* m = flooded.ptr<uint8_t>(y + 1) + 1;
    for (int x = box.x; x < box.x + box.width; x += 2)
      if (m[x] == value) colours.push_back(c[x]);
  }
  return colours;
}

// No-data fill flooded from a flat colour's border runs: the pixels within 2 * kFlatTolerance
// per channel of a seed's colour and connected to it, in floods of at least min_area pixels
// that are of one colour (oneColour, each flood on its own: a true fill must not carry a
// smooth shadow that its tolerance reaches from another run). A flood costs the area it
// covers, not a labelling of the whole image (a scan window of the live stream is searched
// every frame).
cv::Mat floodedFrom(const cv::Mat& bgr, const std::vector<cv::Point>& seeds, double min_area) {
  cv::Mat flooded = cv::Mat::zeros(bgr.rows + 2, bgr.cols + 2, CV_8UC1);  // floodFill's border
  cv::Mat image = bgr;  // floodFill's signature; MASK_ONLY leaves the image as it is
  std::vector<uint8_t> keep(256, 0);
  int value = 0;
  for (const cv::Point& seed : seeds) {
    if (flooded.at<uint8_t>(seed.y + 1, seed.x + 1) || value == 255) continue;
    ++value;
    cv::Rect box;
    const int area = cv::floodFill(image, flooded, seed, cv::Scalar(), &box, cv::Scalar::all(2 * kFlatTolerance),
                                   cv::Scalar::all(2 * kFlatTolerance),
                                   8 | cv::FLOODFILL_FIXED_RANGE | cv::FLOODFILL_MASK_ONLY | (value << 8));
    if (area < min_area) continue;
    const cv::Rect even(cv::Point(box.x & ~1, box.y & ~1), box.br());  // the whole image's sampling grid
    keep[value] = oneColour(floodColours(bgr, flooded, even, value), bgr.at<cv::Vec3b>(seed)) ? 255 : 0;
  }
  cv::Mat fill;
  cv::LUT(flooded(cv::Rect(1, 1, bgr.cols, bgr.rows)), keep, fill);
  return fill;
}

}  // namespace

cv::Mat findValidArea(const cv::Mat& bgr) {
  if (bgr.empty()) return cv::Mat(bgr.size(), CV_8UC1, cv::Scalar(255));
  // No-data fill touches the border: an image whose border shows none has none (the usual case,
  // and a scan of the border instead of the whole image).
  const int perimeter = 2 * (bgr.rows + bgr.cols);
  const std::vector<FlatColour> flat_colours = flatBorderColours(bgr, std::max(16, perimeter / 100));
  const bool extremes = borderHasExtremes(bgr);
  if (!extremes && flat_colours.empty()) return cv::Mat(bgr.size(), CV_8UC1, cv::Scalar(255));
  cv::Mat nodata = cv::Mat::zeros(bgr.size(), CV_8UC1);
  const double min_area = 0.005 * static_cast<double>(bgr.total());
  if (extremes) {
    cv::Mat white, black;
    cv::inRange(bgr, cv::Scalar(250, 250, 250), cv::Scalar(255, 255, 255), white);
    cv::inRange(bgr, cv::Scalar(0, 0, 0), cv::Scalar(5, 5, 5), black);
    nodata = borderRegions(white | black, min_area);
  }
  // Fill of any other flat colour: a GIS export's grey, or white that a colour correction of
  // the whole raster turned beige (its thresholds then took the fill for soil and every pixel
  // inside for vegetation). Kept only where the image inside is textured: a drawn background
  // of one colour is ground.
  for (const FlatColour& flat : flat_colours) {
    const cv::Mat fill = floodedFrom(bgr, flat.seeds, min_area);  // whole: another colour's share may cut it up
    if (cv::countNonZero(fill) && texturedShare(bgr, ~(nodata | fill)) >= kTexturedShare) nodata |= fill;
  }
  return ~nodata;
}

cv::Mat validArea(const cv::Mat& bgr, const cv::Mat& known) {
  cv::Mat valid = findValidArea(bgr);
  if (known.empty()) return valid;
  if (known.type() != CV_8UC1 || known.size() != bgr.size())
    throw std::invalid_argument("valid-area mask must be 8-bit, single-channel and " +
                                std::to_string(bgr.cols) + " x " + std::to_string(bgr.rows) +
                                " like the image, got " + std::to_string(known.cols) + " x " +
                                std::to_string(known.rows) + " of OpenCV type " + std::to_string(known.type()));
  valid.setTo(0, known == 0);
  return valid;
}

void checkMaskArguments(const std::string& who, const cv::Mat& mask, const cv::Mat& valid, double metres_per_pixel) {
  if (mask.empty() || mask.type() != CV_8UC1)
    throw std::invalid_argument(who + ": expected a non-empty 8-bit mask (CV_8UC1)");
  if (!valid.empty() && (valid.type() != CV_8UC1 || valid.size() != mask.size()))
    throw std::invalid_argument(who + ": the valid-area mask must be CV_8UC1 and the mask's size");
  if (!std::isfinite(metres_per_pixel) || !(metres_per_pixel > 0))
    throw std::invalid_argument(who + ": metres per pixel must be positive, got " + std::to_string(metres_per_pixel));
}

}  // namespace canopy_mcl
