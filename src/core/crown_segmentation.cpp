#include "canopy_mcl/crown_segmentation.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/edge_filter.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "canopy_mcl/seeded_watershed.h"

namespace canopy_mcl {
namespace {

int oddPixels(double metres, double metres_per_pixel) {
  const int px = static_cast<int>(std::lround(metres / metres_per_pixel));
  return px <= 1 ? 1 : (px | 1);
}

// Opening with a square: separable, so much faster than a disc, and the same to within a pixel
// at these sizes.
void openInPlace(cv::Mat& mask, int diameter_px) {
  if (diameter_px <= 1) return;
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_RECT, {diameter_px, diameter_px}));
}

// Otsu's threshold of a float image over the pixels where `where` is set: 256 bins between the
// 0.5th and 99.5th percentiles there (outliers, e.g. specular glints, would otherwise squeeze
// the classes into a few bins), values beyond them counted in the end bins.
double otsuThreshold(const cv::Mat& values, const cv::Mat& where) {
  std::vector<float> sample;  // every stride-th valid pixel: percentiles to well under a bin
  const size_t stride = std::max<size_t>(1, values.total() / 200000);
  size_t count = 0;
  for (int y = 0; y < values.rows; ++y) {
    const float* v = values.ptr<float>(y);
    const uint8_t* m = where.ptr<uint8_t>(y);
    for (int x = 0; x < values.cols; ++x)
      if (m[x] && count++ % stride == 0) sample.push_back(v[x]);
  }
  if (sample.empty()) return 0.0;
  const size_t a = sample.size() / 200, b = sample.size() - 1 - sample.size() / 200;
  std::nth_element(sample.begin(), sample.begin() + a, sample.end());
  const double lo = sample[a];
  std::nth_element(sample.begin(), sample.begin() + b, sample.end());
  const double hi = sample[b];
  if (!(hi > lo)) return lo;
  std::vector<double> hist(256, 0.0);
  const double k = 255.0 / (hi - lo);
  for (int y = 0; y < values.rows; ++y) {
    const float* v = values.ptr<float>(y);
    const uint8_t* m = where.ptr<uint8_t>(y);
    for (int x = 0; x < values.cols; ++x)
      if (m[x]) hist[std::clamp(static_cast<int>((v[x] - lo) * k), 0, 255)] += 1.0;
  }
  double total = 0, sum = 0;
  for (int i = 0; i < 256; ++i) total += hist[i], sum += i * hist[i];
  double w0 = 0, sum0 = 0, best = -1;
  int threshold = 0;
  for (int t = 0; t < 256; ++t) {
    w0 += hist[t];
    sum0 += t * hist[t];
    const double w1 = total - w0;
    if (w0 == 0 || w1 == 0) continue;
    const double m0 = sum0 / w0, m1 = (sum - sum0) / w1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) best = between, threshold = t;
  }
  return lo + (threshold + 1) / k;  // pixels above the threshold bin are the upper class
}

// Percentile q (0-1) of a vector (reordered).
double percentile(std::vector<float>& v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// The typical crown radius (px): a high percentile of the distance transform's local maxima,
// i.e. of the half-widths of the foreground's blobs and ridges. Small maxima (speckle, crown
// edges) are many; the percentile reads the crowns.
double typicalRadius(const cv::Mat& fg, double percentile_q, cv::Mat& dist) {
  cv::Mat grown;
  cv::distanceTransform(fg, dist, cv::DIST_L2, 5);
  cv::dilate(dist, grown, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
  std::vector<float> maxima;
  for (int y = 0; y < dist.rows; ++y) {
    const float* d = dist.ptr<float>(y);
    const float* g = grown.ptr<float>(y);
    for (int x = 0; x < dist.cols; ++x)
      if (d[x] > 2.0f && d[x] >= g[x]) maxima.push_back(d[x]);
  }
  return percentile(maxima, percentile_q);
}

// Which trees show a shade of their own: a crown seen from above has shaded leaves and gaps,
// as dark as the crowns' typical pixel, while a patch of grass or pale weeds that the index
// took for vegetation is evenly lit. A tree is shaded when its darkest tenth (luminance) lies
// below `fraction` of the way from the trees' median luminance to the ground's. Only where the
// ground is the brighter (bare soil, dry grass); elsewhere every tree counts as shaded.
// area[i]: label i's pixel count.
std::vector<uint8_t> ownShade(const cv::Mat& bgr, const cv::Mat& labels, const cv::Mat& valid,
                              const std::vector<int>& area, double fraction) {
  const size_t n = area.size() - 1;
  std::vector<uint8_t> shaded(n + 1, 1);
  if (fraction <= 0 || n == 0) return shaded;
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  std::array<double, 256> tree_hist{}, ground_hist{};
  for (int y = 0; y < labels.rows; ++y) {
    const int32_t* l = labels.ptr<int32_t>(y);
    const uint8_t* g = grey.ptr<uint8_t>(y);
    const uint8_t* v = valid.ptr<uint8_t>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (l[x]) ++tree_hist[g[x]];
      else if (v[x]) ++ground_hist[g[x]];
  }
  auto median = [](const std::array<double, 256>& h) {
    const double half = 0.5 * std::accumulate(h.begin(), h.end(), 0.0);
    double seen = 0;
    for (int i = 0; i < 256; ++i)
      if ((seen += h[i]) > half) return i;
    return -1;  // empty
  };
  const int tree_level = median(tree_hist), ground_level = median(ground_hist);
  if (tree_level < 0 || !(ground_level > tree_level)) return shaded;
  const double darkest = tree_level + fraction * (ground_level - tree_level);
  // The darkest tenth is below `darkest` when more than a tenth of the pixels are.
  std::vector<int> dark(n + 1, 0);
  for (int y = 0; y < labels.rows; ++y) {
    const int32_t* l = labels.ptr<int32_t>(y);
    const uint8_t* g = grey.ptr<uint8_t>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (l[x] && g[x] < darkest) ++dark[l[x]];
  }
  for (size_t i = 1; i <= n; ++i) shaded[i] = dark[i] > area[i] / 10;
  return shaded;
}

}  // namespace

int workingFactor(double metres_per_pixel, double working_resolution_m) {
  return std::max(1, static_cast<int>(std::lround(working_resolution_m / metres_per_pixel)));
}

void downsampleBlocks(const cv::Mat& bgr, const cv::Mat& known, int factor, int interpolation,
                      cv::Mat& small_bgr, cv::Mat& small_known) {
  small_bgr = bgr;
  small_known = known;
  if (factor <= 1) return;
  const cv::Size size(std::max(1, bgr.cols / factor), std::max(1, bgr.rows / factor));
  const cv::Rect blocks(0, 0, std::min(bgr.cols, size.width * factor), std::min(bgr.rows, size.height * factor));
  cv::resize(bgr(blocks), small_bgr, size, 0, 0, interpolation);  // integer factors keep INTER_AREA fast
  if (!known.empty()) cv::resize(known(blocks), small_known, size, 0, 0, cv::INTER_NEAREST);
}

void smooth(const cv::Mat& src, cv::Mat& dst, double sigma) {
  if (sigma < 3.0) {
    cv::GaussianBlur(src, dst, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
    return;
  }
  // Three box passes: m of odd width wl and 3 - m of wl + 2, their variances (w^2 - 1) / 12
  // adding up to sigma^2 (Kovesi, "Fast almost-Gaussian filtering", 2010).
  const double ideal = std::sqrt(4.0 * sigma * sigma + 1.0);
  int wl = static_cast<int>(std::floor(ideal));
  if (wl % 2 == 0) --wl;
  const int wu = wl + 2;
  const int m = static_cast<int>(std::lround((12.0 * sigma * sigma - 3.0 * wl * wl - 12.0 * wl - 9.0) / (-4.0 * wl - 4.0)));
  src.copyTo(dst);
  for (int pass = 0; pass < 3; ++pass) {
    const int w = pass < m ? wl : wu;
    cv::blur(dst, dst, {w, w}, {-1, -1}, cv::BORDER_REFLECT);
  }
}

namespace {

// The valid area at the working scale, and what the blurs need of it.
struct ValidArea {
  cv::Mat mask;     // CV_8UC1, 255 = valid
  bool all;         // every pixel valid: the blurs need no normalising
  cv::Mat weights;  // CV_32F, the mask as 0 or 1
};

// A blur over the valid pixels only (normalised convolution): the no-data outside a parcel
// neither darkens nor brightens the crowns along its edge.
cv::Mat blurWithin(const cv::Mat& v, double sigma, const ValidArea& valid) {
  cv::Mat num, den;
  if (valid.all) {
    smooth(v, num, sigma);
    return num;
  }
  smooth(v.mul(valid.weights), num, sigma);
  smooth(valid.weights, den, sigma);
  return cv::Mat(num / cv::max(den, 1e-6f));
}

// Vegetation index: chlorophyll absorbs red, so green - k * red is high on crowns, lit or in
// their own shade, and low on soil of any colour. Blurred a little (leaf texture, JPEG noise),
// inside the valid area only.
cv::Mat vegetationIndex(const cv::Mat& img, double red_weight, double blur_px, const ValidArea& valid) {
  cv::Mat vegetation(img.size(), CV_32FC1);
  const float k = static_cast<float>(red_weight);
  for (int y = 0; y < img.rows; ++y) {
    const uint8_t* c = img.ptr<uint8_t>(y);
    float* v = vegetation.ptr<float>(y);
    for (int x = 0; x < img.cols; ++x) v[x] = static_cast<float>(c[3 * x + 1]) - k * static_cast<float>(c[3 * x + 2]);
  }
  return blurWithin(vegetation, blur_px, valid);
}

// The median saturation of the valid area (every other pixel of every other row): whether the
// image is colourful enough for hue to say anything.
double medianSaturation(const cv::Mat& hsv, const cv::Mat& valid) {
  std::vector<float> sat;
  for (int y = 0; y < hsv.rows; y += 2) {
    const uint8_t* h = hsv.ptr<uint8_t>(y);
    const uint8_t* m = valid.ptr<uint8_t>(y);
    for (int x = 0; x < hsv.cols; x += 2)
      if (m[x]) sat.push_back(h[3 * x + 1]);
  }
  return percentile(sat, 0.5);
}

// Where the hue says "not vegetation" with confidence (saturated, outside the paper's green
// band): a shadow on soil keeps the soil's hue, while the index, being darker there, ranks it
// nearer vegetation. Hue says something only in a colourful image: where the ground itself is
// grey or beige (most orthophotos), a crown's hue moves with the white balance and the rule is
// off (nothing set). Records the median saturation and the rule's use in out.
cv::Mat notVegetationHue(const cv::Mat& img, const cv::Mat& valid, const CanopyExtractorParams& p,
                         CrownSegmentation& out) {
  cv::Mat hsv, green_hue, other_hue;
  cv::cvtColor(img, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(p.soil_hue_max, 0, 0), cv::Scalar(p.band.upper[0], 255, 255), green_hue);
  cv::inRange(hsv, cv::Scalar(0, p.hue_min_saturation, p.hue_min_value), cv::Scalar(255, 255, 255), other_hue);
  other_hue &= ~green_hue;
  out.median_saturation = medianSaturation(hsv, valid);
  out.soil_hue_used = p.soil_hue == SoilHueRule::kAuto ? out.median_saturation >= p.hue_colourful_saturation
                                                       : p.soil_hue == SoilHueRule::kOn;
  if (!out.soil_hue_used) other_hue.setTo(0);
  return other_hue;
}

// Foreground: the index above the threshold in the valid area, except where the hue rules it
// out; opened, so that specks and threads narrower than a crown's twigs are not trees.
cv::Mat foreground(const cv::Mat& vegetation, double threshold, const cv::Mat& valid, const cv::Mat& other_hue,
                   int opening_px) {
  cv::Mat fg = (vegetation > threshold) & valid & ~other_hue;
  openInPlace(fg, opening_px);
  return fg;
}

// A difference of Gaussians of the negated index (sigma and 1.6 sigma): lowest at the centres
// of blobs of vegetation about sigma wide.
cv::Mat vegetationDog(const cv::Mat& vegetation, double sigma, const ValidArea& valid) {
  if (sigma < 8.0) return blurWithin(-vegetation, sigma, valid) - blurWithin(-vegetation, 1.6 * sigma, valid);
  // Both blurs are wider than a pixel pair: computed at half resolution (pyrDown's own
  // blur, sigma ~1 px, taken off), a quarter of the pixels, then brought back.
  cv::Mat half, half_valid, a, b, na, nb, dog;
  cv::pyrDown(-vegetation.mul(valid.weights), half);
  const double s1 = std::sqrt(sigma * sigma - 1.0) / 2, s2 = std::sqrt(2.56 * sigma * sigma - 1.0) / 2;
  smooth(half, a, s1);
  smooth(half, b, s2);
  if (!valid.all) {
    cv::pyrDown(valid.weights, half_valid);
    smooth(half_valid, na, s1);
    smooth(half_valid, nb, s2);
    a /= cv::max(na, 1e-6f);
    b /= cv::max(nb, 1e-6f);
  }
  cv::resize(a - b, dog, vegetation.size(), 0, 0, cv::INTER_LINEAR);
  return dog;
}

// Relief: a difference of Gaussians at the crown scale, lowest at the centres of crown-sized
// blobs of vegetation (a crown is one blob even when its texture has several minima, and two
// touching crowns are two), minus the distance to the background (a neck between touching
// crowns, where the index may have only a shoulder). dist (px) is smoothed in place.
cv::Mat crownRelief(const cv::Mat& vegetation, const cv::Mat& fg, cv::Mat& dist, double radius,
                    const CanopyExtractorParams& p, const ValidArea& valid) {
  const cv::Mat relief = vegetationDog(vegetation, std::max(0.5, p.seed_blur * radius), valid);
  cv::Scalar mean, sd;
  cv::meanStdDev(relief, mean, sd, fg);
  smooth(dist, dist, std::max(0.5, 0.25 * radius));
  return relief / std::max(sd[0], 1e-6) - p.shape_weight / radius * dist;
}

// A region of foreground on its own holds a tree, however small beside the typical crown (a
// young tree planted among old ones, within one separation of an old one's deeper minimum):
// where a region has no seed, its lowest relief is one.
void seedEveryRegion(const cv::Mat& relief, const cv::Mat& fg, cv::Mat& seeds) {
  cv::Mat regions;
  const int n = cv::connectedComponents(fg, regions, 8, CV_32S);
  std::vector<uint8_t> seeded(n, 0);
  std::vector<float> lowest(n, std::numeric_limits<float>::max());
  std::vector<cv::Point> at(n, cv::Point(-1, -1));
  for (int y = 0; y < fg.rows; ++y) {
    const int32_t* r = regions.ptr<int32_t>(y);
    const uint8_t* s = seeds.ptr<uint8_t>(y);
    const float* v = relief.ptr<float>(y);
    for (int x = 0; x < fg.cols; ++x) {
      if (!r[x]) continue;
      seeded[r[x]] |= s[x] != 0;
      if (v[x] < lowest[r[x]]) lowest[r[x]] = v[x], at[r[x]] = {x, y};
    }
  }
  for (int i = 1; i < n; ++i)
    if (!seeded[i] && at[i].x >= 0) seeds.at<uint8_t>(at[i]) = 255;
}

// Seeds: the relief's minima in the foreground, at most one within separation_px, and one in
// every region without; labelled (8-connected).
cv::Mat seedLabels(const cv::Mat& relief, const cv::Mat& fg, double separation_px) {
  cv::Mat lowest, seed_labels;
  const int k = 2 * static_cast<int>(std::lround(separation_px)) + 1;
  cv::erode(relief, lowest, cv::getStructuringElement(cv::MORPH_RECT, {k, k}));
  cv::Mat seeds = (relief <= lowest) & fg;
  seedEveryRegion(relief, fg, seeds);
  cv::connectedComponents(seeds, seed_labels, 8, CV_32S);
  return seed_labels;
}

// Weak minima (a wisp of grass, a bump on a crown's edge) are not trees: a seed must reach
// depth_fraction of the median seed's depth below the relief's median over the foreground.
// The seeds kept are renumbered 1.. in place.
void dropShallowSeeds(const cv::Mat& relief, const cv::Mat& fg, double depth_fraction, cv::Mat& seed_labels) {
  std::vector<float> depth_at;
  double max_seed;
  cv::minMaxLoc(seed_labels, nullptr, &max_seed);
  std::vector<float> lowest_of(static_cast<size_t>(max_seed) + 1, std::numeric_limits<float>::max());
  for (int y = 0; y < relief.rows; ++y) {
    const int32_t* l = seed_labels.ptr<int32_t>(y);
    const float* r = relief.ptr<float>(y);
    for (int x = 0; x < relief.cols; ++x)
      if (l[x]) lowest_of[l[x]] = std::min(lowest_of[l[x]], r[x]);
  }
  std::vector<float> fg_relief;
  for (int y = 0; y < relief.rows; y += 2) {
    const uint8_t* f = fg.ptr<uint8_t>(y);
    const float* r = relief.ptr<float>(y);
    for (int x = 0; x < relief.cols; x += 2)
      if (f[x]) fg_relief.push_back(r[x]);
  }
  const double level = percentile(fg_relief, 0.5);
  for (size_t i = 1; i < lowest_of.size(); ++i) depth_at.push_back(static_cast<float>(level - lowest_of[i]));
  std::vector<float> sorted = depth_at;
  const double median_depth = percentile(sorted, 0.5);
  std::vector<int32_t> keep(lowest_of.size(), 0);
  int next = 0;
  for (size_t i = 1; i < lowest_of.size(); ++i)
    if (depth_at[i - 1] >= depth_fraction * median_depth) keep[i] = ++next;
  for (int y = 0; y < seed_labels.rows; ++y) {
    int32_t* l = seed_labels.ptr<int32_t>(y);
    for (int x = 0; x < seed_labels.cols; ++x) l[x] = keep[l[x]];
  }
}

// Where each tree stands: the centroid of its crown grown as far as reach_px, lobes and all
// (the counted crown stops at crown_reach, where the shadow or grass beside it would pull its
// centroid; that cut is lopsided wherever the seed is off the crown's centre). A centroid needs
// no fine outline: the crowns are grown over every other pixel of every other row, a quarter of
// the pixels. Per seed label: sum x, sum y, pixels (working pixels).
std::vector<cv::Point3d> grownSums(const cv::Mat& relief, const cv::Mat& fg, const cv::Mat& seed_labels,
                                   double reach_px) {
  const cv::Size half((relief.cols + 1) / 2, (relief.rows + 1) / 2);
  cv::Mat relief_half(half, CV_32FC1), fg_half(half, CV_8UC1), seeds_half = cv::Mat::zeros(half, CV_32SC1);
  for (int y = 0; y < half.height; ++y) {
    const float* r = relief.ptr<float>(2 * y);
    const uint8_t* f = fg.ptr<uint8_t>(2 * y);
    float* rh = relief_half.ptr<float>(y);
    uint8_t* fh = fg_half.ptr<uint8_t>(y);
    for (int x = 0; x < half.width; ++x) rh[x] = r[2 * x], fh[x] = f[2 * x];
  }
  double max_seed;
  cv::minMaxLoc(seed_labels, nullptr, &max_seed);
  for (int y = 0; y < seed_labels.rows; ++y) {
    const int32_t* sd = seed_labels.ptr<int32_t>(y);
    for (int x = 0; x < seed_labels.cols; ++x)
      if (sd[x] && fg_half.at<uint8_t>(y / 2, x / 2)) seeds_half.at<int32_t>(y / 2, x / 2) = sd[x];
  }
  const cv::Mat grown = seededWatershed(relief_half, seeds_half, fg_half, reach_px);
  std::vector<cv::Point3d> sums(static_cast<size_t>(max_seed) + 1, cv::Point3d(0, 0, 0));
  for (int y = 0; y < grown.rows; ++y) {
    const int32_t* g = grown.ptr<int32_t>(y);
    for (int x = 0; x < grown.cols; ++x)
      if (g[x]) sums[g[x]] += cv::Point3d(2 * x, 2 * y, 1);
  }
  return sums;
}

// Per label 1..n: its pixel count and whether it touches the valid area's edge or the frame.
struct LabelAreas {
  std::vector<int> area;
  std::vector<uint8_t> at_edge;
};

LabelAreas labelAreas(const cv::Mat& labels, const cv::Mat& valid, int n) {
  LabelAreas out{std::vector<int>(n + 1, 0), std::vector<uint8_t>(n + 1, 0)};
  cv::Mat edge;
  cv::dilate(valid == 0, edge, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  // the image's frame cuts crowns as the valid area's edge does
  edge.row(0).setTo(255), edge.row(edge.rows - 1).setTo(255);
  edge.col(0).setTo(255), edge.col(edge.cols - 1).setTo(255);
  for (int y = 0; y < labels.rows; ++y) {
    const int32_t* l = labels.ptr<int32_t>(y);
    const uint8_t* e = edge.ptr<uint8_t>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (l[x]) ++out.area[l[x]], out.at_edge[l[x]] |= e[x];
  }
  return out;
}

// Per watershed label: its number among the counted trees (0 = not counted) and whether it is
// canopy.
struct CrownSelection {
  std::vector<int32_t> renumber;
  std::vector<uint8_t> canopy_of;
};

// Fragments under min_area_fraction of the median crown (and under noise_area_m2) are noise.
// A crown that the valid area's edge cuts to under border_fraction of the median is the next
// parcel's tree: not counted, but canopy the robot sees, so it stays in the canopy area (a
// hedge along a parcel's edge is what the map has there). Sets out's crowns, positions and
// min_area_m2.
CrownSelection selectCrowns(const cv::Mat& img, const cv::Mat& labels, const cv::Mat& valid,
                            const std::vector<cv::Point3d>& grown_sums, double mpp, const CanopyExtractorParams& p,
                            CrownSegmentation& out) {
  double max_label;
  cv::minMaxLoc(labels, nullptr, &max_label);
  const int n = static_cast<int>(max_label);
  const LabelAreas stats = labelAreas(labels, valid, n);
  const std::vector<int>& area = stats.area;
  std::vector<float> areas;
  for (int i = 1; i <= n; ++i)
    if (area[i]) areas.push_back(static_cast<float>(area[i]));
  const double median = percentile(areas, 0.5);
  const double min_area = std::max(p.noise_area_m2 / (mpp * mpp), p.min_area_fraction * median);
  out.min_area_m2 = min_area * mpp * mpp;
  const std::vector<uint8_t> shaded = ownShade(img, labels, valid, area, p.shade_fraction);
  CrownSelection sel{std::vector<int32_t>(n + 1, 0), std::vector<uint8_t>(n + 1, 0)};
  out.positions.assign(1, cv::Point2d(0, 0));
  for (int i = 1; i <= n; ++i) {
    if (!area[i] || area[i] < min_area || !shaded[i]) continue;
    sel.canopy_of[i] = area[i] >= p.canopy_area_fraction * median;
    if (!(stats.at_edge[i] && area[i] < p.border_fraction * median)) {
      sel.renumber[i] = ++out.crowns;
      const cv::Point3d g = static_cast<size_t>(i) < grown_sums.size() ? grown_sums[i] : cv::Point3d(0, 0, 0);
      out.positions.push_back(g.z > 0 ? cv::Point2d(g.x / g.z, g.y / g.z) : cv::Point2d(-1, -1));
    }
  }
  return sel;
}

// Canopy area: the foreground's regions that hold a crown, whole, into canopy (255); labels
// renumbered in place to the counted trees.
void canopyRegions(const cv::Mat& fg, const CrownSelection& sel, cv::Mat& labels, cv::Mat& canopy) {
  cv::Mat regions;
  const int m = cv::connectedComponents(fg, regions, 8, CV_32S);
  std::vector<uint8_t> holds(m, 0);
  for (int y = 0; y < labels.rows; ++y) {
    int32_t* l = labels.ptr<int32_t>(y);
    const int32_t* r = regions.ptr<int32_t>(y);
    for (int x = 0; x < labels.cols; ++x) {
      if (sel.canopy_of[l[x]]) holds[r[x]] = 255;
      l[x] = sel.renumber[l[x]];
    }
  }
  holds[0] = 0;
  for (int y = 0; y < labels.rows; ++y) {
    const int32_t* r = regions.ptr<int32_t>(y);
    uint8_t* c = canopy.ptr<uint8_t>(y);
    for (int x = 0; x < labels.cols; ++x) c[x] = holds[r[x]];
  }
}

// Gaps in the foliage filled: holes (4-connected) smaller than max_hole_px that do not touch
// the image's border; the ground between crowns, larger, is kept.
void fillHoles(cv::Mat& canopy, double max_hole_px) {
  cv::Mat holes, hole_stats, hole_centroids;
  const int nh = cv::connectedComponentsWithStats(~canopy, holes, hole_stats, hole_centroids, 4, CV_32S);
  std::vector<uint8_t> fill(nh, 0);
  for (int i = 1; i < nh; ++i) {
    const int x = hole_stats.at<int>(i, cv::CC_STAT_LEFT), y = hole_stats.at<int>(i, cv::CC_STAT_TOP);
    const int w = hole_stats.at<int>(i, cv::CC_STAT_WIDTH), h = hole_stats.at<int>(i, cv::CC_STAT_HEIGHT);
    const bool border = x == 0 || y == 0 || x + w == holes.cols || y + h == holes.rows;
    fill[i] = !border && hole_stats.at<int>(i, cv::CC_STAT_AREA) < max_hole_px ? 255 : 0;
  }
  for (int y = 0; y < holes.rows; ++y) {
    const int32_t* hl = holes.ptr<int32_t>(y);
    uint8_t* c = canopy.ptr<uint8_t>(y);
    for (int x = 0; x < holes.cols; ++x) c[x] |= fill[hl[x]];
  }
}

// The segmentation itself, on an image at (about) the working resolution, mpp metres a pixel.
CrownSegmentation segmentAtWorkingScale(const cv::Mat& img, const cv::Mat& known, double mpp,
                                        const CanopyExtractorParams& p) {
  CrownSegmentation out;
  // The valid area as the caller found it at the image's own pixels (not found again here: at
  // the working resolution a drawn background's averaged edges looked like imagery around flat fill).
  cv::Mat valid = out.valid = known.empty() ? cv::Mat(img.size(), CV_8UC1, cv::Scalar(255)) : cv::Mat(known != 0);
  out.labels = cv::Mat::zeros(img.size(), CV_32SC1);
  out.canopy = cv::Mat::zeros(img.size(), CV_8UC1);
  const int valid_px = cv::countNonZero(valid);
  if (valid_px == 0) return out;
  ValidArea area{valid, valid_px == static_cast<int>(valid.total()), cv::Mat()};
  valid.convertTo(area.weights, CV_32F, 1.0 / 255.0);

  const cv::Mat vegetation = vegetationIndex(img, p.vegetation_red_weight, std::max(1.0, p.blur_m / mpp), area);
  const cv::Mat other_hue = notVegetationHue(img, valid, p, out);
  out.threshold = otsuThreshold(vegetation, valid);
  const cv::Mat fg = foreground(vegetation, out.threshold, valid, other_hue, oddPixels(p.opening_m, mpp));
  cv::Mat dist;  // to the background, px
  const double radius = typicalRadius(fg, p.radius_percentile, dist);
  out.crown_radius_m = radius * mpp;
  if (radius < 1.0) return out;

  cv::Mat relief = crownRelief(vegetation, fg, dist, radius, p, area);
  // Outside the valid area nothing is known, and the blurs' extrapolation there must not
  // outbid the minimum of a crown cut by the parcel's edge (it hid nearly every such crown, whatever
  // border_fraction said).
  if (!area.all) relief.setTo(std::numeric_limits<float>::max(), valid == 0);
  cv::Mat seed_labels = seedLabels(relief, fg, p.seed_separation * radius);
  if (p.seed_depth_fraction > 0) dropShallowSeeds(relief, fg, p.seed_depth_fraction, seed_labels);

  // Trees grow from the seeds over the relief, within crown_reach radii of a seed: farther
  // foreground is what the index cannot tell from crown (dark soil, shadows in the crowns'
  // colour), which would pull a tree's outline and centre away.
  cv::Mat labels = seededWatershed(relief, seed_labels, fg, p.crown_reach * radius);
  cutBetweenLabels(labels);
  const std::vector<cv::Point3d> grown_sums = grownSums(relief, fg, seed_labels, 0.5 * p.position_reach * radius);

  const CrownSelection selection = selectCrowns(img, labels, valid, grown_sums, mpp, p, out);
  canopyRegions(fg, selection, labels, out.canopy);
  out.labels = labels;
  fillHoles(out.canopy, 0.25 * M_PI * radius * radius);  // under a quarter of a typical crown
  out.canopy &= valid;
  return out;
}

// JPEG stores colour at half the luminance's resolution, in blocks, quantized coarsest, and the
// vegetation index is mostly colour: at coarse pixels those blocks would draw the crowns'
// outlines. Each chroma channel is refitted to the luminance, whose edges JPEG keeps (a guided
// filter); the luminance itself is left as it is.
cv::Mat guideChromaByLuminance(const cv::Mat& bgr, int radius_px, double eps) {
  cv::Mat ycrcb, channels[3];
  cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
  ycrcb.convertTo(ycrcb, CV_32F);
  cv::split(ycrcb, channels);
  cv::Mat chroma, guided;
  cv::merge(&channels[1], 2, chroma);
  cv::ximgproc::guidedFilter(channels[0], chroma, guided, radius_px, eps);
  cv::Mat parts[2];
  cv::split(guided, parts);
  channels[1] = parts[0], channels[2] = parts[1];
  cv::merge(channels, 3, ycrcb);
  cv::Mat out;
  ycrcb.convertTo(out, CV_8U);
  cv::cvtColor(out, out, cv::COLOR_YCrCb2BGR);
  return out;
}

// Finer images average JPEG's blocks away on their way to the working resolution.
constexpr int kChromaGuideMaxFactor = 2;

cv::Mat withGuidedChroma(const cv::Mat& bgr, int factor, const CanopyExtractorParams& p) {
  const int radius = static_cast<int>(std::lround(p.chroma_guide_px));
  if (radius < 1 || factor > kChromaGuideMaxFactor) return bgr;
  return guideChromaByLuminance(bgr, radius, p.chroma_guide_eps);
}

}  // namespace

CrownSegmentation segmentCrowns(const cv::Mat& bgr, const cv::Mat& known_valid, double metres_per_pixel,
                                const CanopyExtractorParams& p) {
  // Work at about working_resolution_m whatever the image's scale. Finer pixels add cost, not
  // trees: whole blocks are averaged. Coarser pixels (0.2-0.3 m orthophotos) leave the blurs, the
  // opening and the seeds' spacing one to three pixels wide, rounded: the image is brought up
  // to the working resolution (bilinear) and the trees taken back down to its pixels, so that a
  // parcel scores alike at any of the orthophotos' scales.
  if (!(metres_per_pixel > p.working_resolution_m)) {
    const int factor = workingFactor(metres_per_pixel, p.working_resolution_m);
    cv::Mat img, known;
    downsampleBlocks(withGuidedChroma(bgr, factor, p), known_valid, factor, cv::INTER_AREA, img, known);
    CrownSegmentation out = segmentAtWorkingScale(img, known, metres_per_pixel * factor, p);
    out.scale = 1.0 / factor;
    return out;
  }
  // Bounded: a coarser image shows a crown a few pixels wide, which finer pixels do not sharpen,
  // and a wrong --resolution would otherwise ask for gigabytes.
  constexpr double kMaxUpsampling = 2.5;
  const double up = std::min(metres_per_pixel / p.working_resolution_m, kMaxUpsampling);
  const cv::Size fine(static_cast<int>(std::lround(bgr.cols * up)), static_cast<int>(std::lround(bgr.rows * up)));
  cv::Mat img, known;
  cv::resize(withGuidedChroma(bgr, 1, p), img, fine, 0, 0, cv::INTER_LINEAR);
  if (!known_valid.empty()) cv::resize(known_valid, known, fine, 0, 0, cv::INTER_NEAREST);
  CrownSegmentation out = segmentAtWorkingScale(img, known, metres_per_pixel * bgr.cols / fine.width, p);
  // Back to the image's pixels, where trees that were a pixel apart may touch: cut again.
  auto down = [&](cv::Mat& m) {
    cv::Mat small;
    cv::resize(m, small, bgr.size(), 0, 0, cv::INTER_NEAREST);
    m = small;
  };
  down(out.labels);
  down(out.canopy);
  down(out.valid);
  const double kx = static_cast<double>(bgr.cols) / fine.width, ky = static_cast<double>(bgr.rows) / fine.height;
  for (size_t i = 1; i < out.positions.size(); ++i)
    out.positions[i] = centreAligned(out.positions[i], kx, ky);
  if (!known_valid.empty()) out.valid.setTo(0, known_valid == 0);
  out.labels.setTo(0, out.valid == 0);
  out.canopy &= out.valid;
  cutBetweenLabels(out.labels);
  out.scale = 1.0;
  return out;
}

}  // namespace canopy_mcl
