// Virtual canopy scan (paper Algorithm 2): ranges the localizer matches against the map.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "canopy_mcl/scan_heading.h"
#include "canopy_mcl/virtual_scanner.h"

using namespace canopy_mcl;

namespace {

struct Disc {
  double x, y, r;  // pixels
};

// Pixels whose centres lie inside a disc: the mask an exact extraction would give.
cv::Mat discMask(int w, int h, const std::vector<Disc>& discs) {
  cv::Mat m = cv::Mat::zeros(h, w, CV_8UC1);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      for (const Disc& d : discs)
        if (std::hypot(u - d.x, v - d.y) <= d.r) m.at<uint8_t>(v, u) = 255;
  return m;
}

struct Hit {
  double t = INFINITY;  // px along the ray to the first disc boundary
  double cos_incidence = 1.0;  // between the ray and the boundary's normal
};

// First disc boundary from o along image direction (dx, dy).
Hit analytic(cv::Point2d o, double dx, double dy, const std::vector<Disc>& discs) {
  Hit best;
  for (const Disc& d : discs) {
    const double fx = o.x - d.x, fy = o.y - d.y;
    const double b = fx * dx + fy * dy, c = fx * fx + fy * fy - d.r * d.r;
    const double disc = b * b - c;
    if (disc < 0) continue;
    const double t = -b - std::sqrt(disc);
    if (t >= 0 && t < best.t) {
      best.t = t;
      best.cos_incidence = std::sqrt(disc) / d.r;
    }
  }
  return best;
}

// Distance (px) from a point to the nearest disc boundary.
double boundaryDistance(cv::Point2d p, const std::vector<Disc>& discs) {
  double best = INFINITY;
  for (const Disc& d : discs) best = std::min(best, std::abs(std::hypot(p.x - d.x, p.y - d.y) - d.r));
  return best;
}

}  // namespace

// Every beam's hit lies within one pixel of the true disc boundary; where the ray meets the
// boundary at less than 60 degrees of incidence, the range itself is within one pixel of the
// analytic range too. (Near grazing incidence a sub-pixel offset of the boundary moves the hit
// far along the ray, for any raster, so there the geometric test is the meaningful one.)
TEST(VirtualScanner, EveryBeamMatchesTheAnalyticDistanceWithinOnePixel) {
  const std::vector<Disc> discs = {{300, 200, 60}, {150, 120, 45}, {420, 330, 70}, {180, 330, 35}};
  const cv::Mat mask = discMask(600, 450, discs);
  const double mpp = 0.026;
  const VirtualScanner scanner;  // paper defaults: 360 beams, 3..250 px
  const cv::Point2d origin(260.3, 310.7);
  const VirtualScan s = scanner.scan(mask, origin, mpp);
  ASSERT_EQ(s.ranges.size(), 360u);
  int hits = 0, frontal = 0;
  for (int i = 0; i < 360; ++i) {
    const double a = scanner.angle(i), dx = std::cos(a), dy = -std::sin(a);
    const Hit expected = analytic(origin, dx, dy, discs);
    const double range_px = s.ranges[i] / mpp;
    // where the ray leaves the 600 x 450 image (pixel edges at -0.5 and size - 0.5)
    const double exit_x = dx > 0 ? (599.5 - origin.x) / dx : (-0.5 - origin.x) / dx;
    const double exit_y = dy > 0 ? (449.5 - origin.y) / dy : (-0.5 - origin.y) / dy;
    const double exit = std::min(exit_x, exit_y);
    if (expected.t > 250.0 || expected.t > exit) {
      if (exit < 249.0 && exit < expected.t - 1.0) {
        EXPECT_TRUE(std::isnan(s.ranges[i])) << "beam " << i << " leaves the image";
      } else if (exit > 251.0 && expected.t > 251.0) {
        EXPECT_TRUE(std::isinf(s.ranges[i])) << "beam " << i << " hits nothing";
      }
      continue;
    }
    ++hits;
    ASSERT_TRUE(std::isfinite(s.ranges[i])) << "beam " << i << " expected " << expected.t;
    const cv::Point2d hit(origin.x + range_px * dx, origin.y + range_px * dy);
    EXPECT_LE(boundaryDistance(hit, discs), 1.0) << "beam " << i << " at " << a << " rad";
    if (expected.cos_incidence > 0.5) {
      ++frontal;
      EXPECT_NEAR(range_px, expected.t, 1.0) << "beam " << i << " at " << a << " rad";
    }
  }
  EXPECT_GT(hits, 150);
  EXPECT_GT(frontal, 0.8 * hits);
  EXPECT_EQ(s.valid_beams, hits);
}

TEST(VirtualScanner, BeamsAreSymmetricAndCounterClockwiseInAYUpFrame) {
  const VirtualScanner scanner;
  const VirtualScan s = scanner.scan(cv::Mat::zeros(600, 600, CV_8UC1), {300, 300}, 0.026);
  EXPECT_FLOAT_EQ(s.angle_min, -s.angle_max);
  EXPECT_NEAR(s.angle_increment * 360, 2 * M_PI, 1e-5);
  EXPECT_NEAR(s.angle_max - s.angle_min, 2 * M_PI - s.angle_increment, 1e-5);
  // a canopy straight "north" (up in the image) is hit by the beam at +pi/2
  cv::Mat mask = cv::Mat::zeros(600, 600, CV_8UC1);
  cv::rectangle(mask, {290, 100}, {310, 200}, 255, cv::FILLED);  // 100 px above the origin
  const VirtualScan north = scanner.scan(mask, {300, 300}, 0.01);
  double sum = 0, nearest = INFINITY;
  int n = 0;
  for (int i = 0; i < 360; ++i)
    if (std::isfinite(north.ranges[i])) sum += scanner.angle(i), ++n, nearest = std::min<double>(nearest, north.ranges[i]);
  ASSERT_GT(n, 0);
  EXPECT_NEAR(sum / n, M_PI / 2, 0.01) << "the hits are centred on +pi/2";
  EXPECT_NEAR(nearest, 1.0, 0.02);
}

// A robot facing "north" (heading pi/2 in the image's y-up frame) sees the canopy north of it
// straight ahead (beam angle 0), and one east of it on its right (-pi/2), as its own lidar would;
// heading 0 gives the image's axes exactly.
TEST(VirtualScanner, BeamsAreInTheRobotsFrameTurnedByItsHeading) {
  const VirtualScanner scanner;
  cv::Mat mask = cv::Mat::zeros(600, 600, CV_8UC1);
  cv::rectangle(mask, {290, 100}, {310, 200}, 255, cv::FILLED);  // 1 m north of the origin
  cv::rectangle(mask, {450, 295}, {470, 305}, 255, cv::FILLED);  // 1.5 m east
  auto meanAngleNear = [&](const VirtualScan& s, double range) {
    double sum_s = 0, sum_c = 0;
    for (int i = 0; i < 360; ++i)
      if (std::abs(s.ranges[i] - range) < 0.1) sum_s += std::sin(scanner.angle(i)), sum_c += std::cos(scanner.angle(i));
    return std::atan2(sum_s, sum_c);
  };
  const VirtualScan facing_north = scanner.scan(mask, {300, 300}, 0.01, cv::Mat(), M_PI / 2);
  EXPECT_NEAR(meanAngleNear(facing_north, 1.0), 0.0, 0.01);
  EXPECT_NEAR(meanAngleNear(facing_north, 1.5), -M_PI / 2, 0.01);
  const VirtualScan facing_west = scanner.scan(mask, {300, 300}, 0.01, cv::Mat(), M_PI + 2 * M_PI);
  EXPECT_NEAR(meanAngleNear(facing_west, 1.0), -M_PI / 2, 0.01);
  const VirtualScan axes = scanner.scan(mask, {300, 300}, 0.01), zero = scanner.scan(mask, {300, 300}, 0.01, cv::Mat(), 0.0);
  for (int i = 0; i < 360; ++i) {
    if (!std::isnan(axes.ranges[i])) {
      EXPECT_EQ(axes.ranges[i], zero.ranges[i]);
    }
  }
  EXPECT_NEAR(meanAngleNear(axes, 1.5), 0.0, 0.01);
  EXPECT_THROW(scanner.scan(mask, {300, 300}, 0.01, cv::Mat(), NAN), std::invalid_argument);
}

TEST(VirtualScanner, NoHitIsInfinityLeavingTheImageIsNaN) {
  const VirtualScanner scanner;
  const cv::Mat empty = cv::Mat::zeros(100, 1000, CV_8UC1);
  const VirtualScan s = scanner.scan(empty, {500, 50}, 0.026);  // 6.5 m = 250 px
  int inf = 0, nan = 0;
  for (float r : s.ranges) inf += std::isinf(r), nan += std::isnan(r);
  EXPECT_GT(inf, 0) << "beams along the long axis stay inside: no hit";
  EXPECT_GT(nan, 0) << "beams across the short axis leave the image";
  EXPECT_EQ(inf + nan, 360);
  EXPECT_EQ(s.valid_beams, 0);
}

TEST(VirtualScanner, OriginUnderACanopyGivesAnAllNaNScan) {
  const cv::Mat mask = discMask(200, 200, {{100, 100, 30}});
  const VirtualScan s = VirtualScanner().scan(mask, {100, 100}, 0.026);
  EXPECT_TRUE(s.origin_in_canopy);
  for (float r : s.ranges) EXPECT_TRUE(std::isnan(r));
  EXPECT_EQ(s.valid_beams, 0);
}

// A vehicle in a one-pixel gap of a crown, or on a crown's edge, is half under it: hidden.
TEST(VirtualScanner, AVehicleTouchingACrownIsHiddenOnePixelAwayItIsSeen) {
  cv::Mat mask = discMask(200, 200, {{100, 100, 30}});
  mask.at<uint8_t>(100, 100) = 0;  // a gap in the crown
  EXPECT_TRUE(VirtualScanner().scan(mask, {100, 100}, 0.2).origin_in_canopy);
  const cv::Mat crown = discMask(200, 200, {{100, 100, 30}});
  EXPECT_TRUE(VirtualScanner().scan(crown, {131, 100}, 0.2).origin_in_canopy) << "beside the edge";
  const VirtualScan seen = VirtualScanner().scan(crown, {132, 100}, 0.2);
  EXPECT_FALSE(seen.origin_in_canopy) << "a free pixel between it and the edge";
  EXPECT_GT(seen.valid_beams, 0);
}

TEST(VirtualScanner, RejectsBadInput) {
  const cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
  const VirtualScanner scanner;
  EXPECT_THROW(scanner.scan(mask, {-3, 50}, 0.026), std::invalid_argument);
  EXPECT_THROW(scanner.scan(mask, {50, 100}, 0.026), std::invalid_argument);
  EXPECT_THROW(scanner.scan(mask, {NAN, 50}, 0.026), std::invalid_argument);
  EXPECT_THROW(scanner.scan(mask, {50, 50}, 0.0), std::invalid_argument);
  EXPECT_THROW(scanner.scan(cv::Mat(), {50, 50}, 0.026), std::invalid_argument);
  EXPECT_THROW(scanner.scan(cv::Mat::zeros(10, 10, CV_32F), {5, 5}, 0.026), std::invalid_argument);
  VirtualScanParams bad;
  bad.beams = 0;
  EXPECT_THROW(VirtualScanner{bad}, std::invalid_argument);
  bad = {};
  bad.range_max = NAN;
  EXPECT_THROW(VirtualScanner{bad}, std::invalid_argument);
  bad = {};
  bad.range_min = 7.0;  // above range_max
  EXPECT_THROW(VirtualScanner{bad}, std::invalid_argument);
}

// Which heading turns the scan into the robot's frame: the marker's when it points forward; its
// axis only with a recent heading to tell front from back; else the compasses (tf); with none of
// them, no heading (no scan in a frame that may be wrong); image_axes: always 0.
TEST(VirtualScanner, ABeamOnItsOwnPlaneMeasuresThatPlaneFromTheMasksScaledView) {
  // Crowns on a beam's plane, and the mask of another plane that shows them scaled by k about
  // the nadir (the camera's centre above it): scanning that mask with the beam's scale gives the
  // ranges on the beam's plane, and its start moves along with the scaling.
  const double mpp = 0.026, k = 1.15;
  const cv::Point2d nadir(300, 450), origin(400, 350);  // the masks hold every beam's path
  const std::vector<Disc> on_plane = {{500, 350, 40}, {400, 240, 35}, {300, 400, 30}};
  std::vector<Disc> scaled;
  for (const Disc& d : on_plane) scaled.push_back({nadir.x + (d.x - nadir.x) * k, nadir.y + (d.y - nadir.y) * k, d.r * k});
  const VirtualScanner scanner;
  const VirtualScan truth = scanner.scan(discMask(800, 700, on_plane), origin, mpp);
  BeamPlanes planes{nadir, std::vector<double>(scanner.params().beams, k)};
  const VirtualScan seen = scanner.scan(discMask(800, 700, scaled), origin, mpp, cv::Mat(), 0.0, planes);
  // Beams grazing a crown may find its sliver at another radius, or not at all, on the other
  // raster: a few; the rest within a pixel.
  std::vector<double> off;
  int missed = 0;
  for (size_t i = 0; i < truth.ranges.size(); ++i) {
    if (!std::isfinite(truth.ranges[i])) continue;
    if (std::isfinite(seen.ranges[i])) off.push_back(std::abs(seen.ranges[i] - truth.ranges[i]));
    else ++missed;
  }
  ASSERT_GT(off.size(), 60u);
  EXPECT_LE(missed, 3);
  const auto far = std::count_if(off.begin(), off.end(), [&](double d) { return d > 1.5 * mpp; });
  EXPECT_LE(far, static_cast<long>(off.size() / 20));
  std::nth_element(off.begin(), off.begin() + off.size() / 2, off.end());
  EXPECT_LT(off[off.size() / 2], 0.5 * mpp);
  // scale 1 everywhere is the plain scan; a scale per beam that is missing is refused
  planes.scale.assign(scanner.params().beams, 1.0);
  EXPECT_EQ(scanner.scan(discMask(800, 700, on_plane), origin, mpp, cv::Mat(), 0.0, planes).ranges, truth.ranges);
  planes.scale.pop_back();
  EXPECT_THROW(scanner.scan(discMask(800, 700, on_plane), origin, mpp, cv::Mat(), 0.0, planes), std::invalid_argument);
}

TEST(ScanHeading, EachSourceInItsTurnAndNothingWhenNoneIsAvailable) {
  ScanHeading automatic(HeadingSource::kAuto, 1.0);
  HeadingInputs in;
  EXPECT_FALSE(automatic.resolve(0.0, in).has_value());        // nothing: no heading
  in.marker_axis = 0.2;
  EXPECT_FALSE(automatic.resolve(0.1, in).has_value());        // an axis alone: front unknown
  in.tf = 0.25 + M_PI;
  auto r = automatic.resolve(0.2, in);
  ASSERT_TRUE(r);
  EXPECT_STREQ(r->source, "tf");
  EXPECT_NEAR(r->heading, 0.25 - M_PI, 1e-12);                 // wrapped
  in.tf.reset();
  r = automatic.resolve(0.3, in);                              // the axis, turned by the last heading
  ASSERT_TRUE(r);
  EXPECT_STREQ(r->source, "marker axis");
  EXPECT_NEAR(r->heading, 0.2 - M_PI, 1e-12);
  in.marker_heading = 1.0;
  in.tf = 2.0;
  r = automatic.resolve(0.4, in);                              // a pointing marker comes first
  ASSERT_TRUE(r);
  EXPECT_STREQ(r->source, "marker");
  EXPECT_NEAR(r->heading, 1.0, 1e-12);
  in = HeadingInputs{};
  in.marker_axis = 0.2;
  EXPECT_FALSE(automatic.resolve(1.5, in).has_value());        // the last heading is too old
  EXPECT_FALSE(automatic.resolve(0.2, in).has_value());        // time went back: forgotten

  ScanHeading tf_only(HeadingSource::kTf);
  HeadingInputs marker_only;
  marker_only.marker_heading = 1.0;
  EXPECT_FALSE(tf_only.resolve(0, marker_only).has_value());
  ScanHeading marker(HeadingSource::kMarker);
  HeadingInputs compass;
  compass.tf = 1.0;
  EXPECT_FALSE(marker.resolve(0, compass).has_value());
  ScanHeading axes(HeadingSource::kImageAxes);
  EXPECT_EQ(axes.resolve(0, compass)->heading, 0.0);
  EXPECT_EQ(parseHeadingSource("image_axes"), HeadingSource::kImageAxes);
  EXPECT_THROW(parseHeadingSource("compass"), std::invalid_argument);
}
