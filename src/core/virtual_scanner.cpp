#include "canopy_mcl/virtual_scanner.h"

#include "canopy_mcl/valid_area.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace canopy_mcl {

VirtualScanner::VirtualScanner(const VirtualScanParams& p) : params_(p) {
  if (p.beams < 1) throw std::invalid_argument("VirtualScanner: beams must be >= 1, got " +
                                               std::to_string(p.beams));
  if (!std::isfinite(p.range_min) || !std::isfinite(p.range_max) || p.range_min < 0 ||
      !(p.range_max > p.range_min))
    throw std::invalid_argument("VirtualScanner: need 0 <= range_min < range_max, finite; got " +
                                std::to_string(p.range_min) + ", " + std::to_string(p.range_max));
  if (p.coarse_samples < 2)
    throw std::invalid_argument("VirtualScanner: coarse_samples must be >= 2");
  if (!std::isfinite(p.fine_step_px) || !(p.fine_step_px > 0))
    throw std::invalid_argument("VirtualScanner: fine_step_px must be positive");
  increment_ = 2.0 * M_PI / p.beams;
  angle_min_ = -M_PI + increment_ / 2.0;  // symmetric: angle_max = -angle_min
  cos_.resize(p.beams);
  sin_.resize(p.beams);
  for (int i = 0; i < p.beams; ++i) {
    cos_[i] = std::cos(angle(i));
    sin_[i] = -std::sin(angle(i));  // image rows grow downwards
  }
}

VirtualScan VirtualScanner::invalidScan() const {
  VirtualScan out;
  out.angle_increment = static_cast<float>(increment_);
  out.angle_min = static_cast<float>(angle_min_);
  out.angle_max = static_cast<float>(-angle_min_);
  out.range_min = static_cast<float>(params_.range_min);
  out.range_max = static_cast<float>(params_.range_max);
  out.ranges.assign(params_.beams, std::numeric_limits<float>::quiet_NaN());
  return out;
}

VirtualScan VirtualScanner::scan(const cv::Mat& mask, cv::Point2d origin, double mpp,
                                 const cv::Mat& valid, double heading) const {
  return cast(mask, origin, mpp, valid, heading, nullptr);
}

VirtualScan VirtualScanner::scan(const cv::Mat& mask, cv::Point2d origin, double mpp, const cv::Mat& valid,
                                 double heading, const BeamPlanes& planes) const {
  if (planes.scale.size() != static_cast<size_t>(params_.beams))
    throw std::invalid_argument("VirtualScanner::scan: " + std::to_string(planes.scale.size()) +
                                " plane scales for " + std::to_string(params_.beams) + " beams");
  for (const double k : planes.scale)
    if (!std::isfinite(k) || !(k > 0))
      throw std::invalid_argument("VirtualScanner::scan: a beam's plane scale must be positive and finite");
  if (!std::isfinite(planes.nadir_px.x) || !std::isfinite(planes.nadir_px.y))
    throw std::invalid_argument("VirtualScanner::scan: the nadir is not finite");
  return cast(mask, origin, mpp, valid, heading, &planes);
}

namespace {

// The arguments' checks, before anything is cast.
void checkCastInputs(const cv::Mat& mask, cv::Point2d origin, double mpp, const cv::Mat& valid, double heading) {
  checkMaskArguments("VirtualScanner::scan", mask, valid, mpp);
  const int w = mask.cols, h = mask.rows;
  if (!std::isfinite(origin.x) || !std::isfinite(origin.y) || origin.x < -0.5 ||
      origin.y < -0.5 || origin.x >= w - 0.5 || origin.y >= h - 0.5)
    throw std::invalid_argument("VirtualScanner::scan: origin (" + std::to_string(origin.x) +
                                ", " + std::to_string(origin.y) + ") is outside the " +
                                std::to_string(w) + " x " + std::to_string(h) + " image");
  if (!std::isfinite(heading))
    throw std::invalid_argument("VirtualScanner::scan: the robot's heading is not finite");
}

// The mask read at the nearest pixel, with the bounds checked on the coordinates (pixel centres
// at integers). Outside the valid area (no-data) is as outside the image.
class MaskProbe {
 public:
  MaskProbe(const cv::Mat& mask, const cv::Mat& valid)
      : mask_(mask), valid_(valid), x_hi_(mask.cols - 0.5), y_hi_(mask.rows - 0.5), check_valid_(!valid.empty()) {}

  // Whether (x, y) is canopy; inside: whether it is on the image's valid area.
  bool at(double x, double y, bool& inside) const {
    inside = x >= -0.5 && y >= -0.5 && x < x_hi_ && y < y_hi_;
    if (!inside) return false;
    const int row = static_cast<int>(y + 0.5), col = static_cast<int>(x + 0.5);
    if (check_valid_ && !valid_.ptr<uint8_t>(row)[col]) {
      inside = false;
      return false;
    }
    return mask_.ptr<uint8_t>(row)[col] != 0;
  }

 private:
  const cv::Mat& mask_;
  const cv::Mat& valid_;
  const double x_hi_, y_hi_;
  const bool check_valid_;
};

// A beam on the image: from o, (c, s) px a pixel of range.
struct BeamRay {
  cv::Point2d o;
  double c, s;
};

// How a beam is sampled (px): n coarse radii from r0, step apart; a hit refined to fine.
struct BeamSampling {
  double r0, step;
  int n;
  double fine;
};

// The first canopy pixel between the last free coarse radius lo and the hit hi: walk in 1 px
// steps, then halve the last interval down to the fine step.
double refineHit(const MaskProbe& probe, const BeamRay& ray, double lo, double hi, double fine) {
  bool inside;
  for (double q = lo + 1.0; q < hi; q += 1.0) {
    if (probe.at(ray.o.x + q * ray.c, ray.o.y + q * ray.s, inside)) {
      hi = q;
      break;
    }
    lo = q;
  }
  while (hi - lo > fine) {
    const double mid = 0.5 * (lo + hi);
    if (probe.at(ray.o.x + mid * ray.c, ray.o.y + mid * ray.s, inside)) hi = mid;
    else lo = mid;
  }
  return hi;
}

// A beam's range (m): to its first canopy pixel, +inf when the coarse samples find none, NaN
// when the beam leaves the image or the valid area first (what lies beyond is unknown).
float beamRange(const MaskProbe& probe, const BeamRay& ray, const BeamSampling& sampling, double mpp) {
  bool inside;
  double prev = -1;  // last coarse radius that was free
  for (int i = 0; i < sampling.n; ++i) {
    const double r = sampling.r0 + i * sampling.step;
    const bool hit = probe.at(ray.o.x + r * ray.c, ray.o.y + r * ray.s, inside);
    if (!inside) return std::numeric_limits<float>::quiet_NaN();
    if (hit) {
      const double hi = prev < 0 ? r : refineHit(probe, ray, prev, r, sampling.fine);
      return static_cast<float>(hi * mpp);
    }
    prev = r;
  }
  return std::numeric_limits<float>::infinity();
}

// Whether the vehicle's pixel touches a canopy pixel (4-neighbours). A crown's edge in a mask is
// uncertain by a pixel, and more so from another flight: a vehicle there is half under the crown,
// and its scan would start inside it.
bool besideCanopy(const cv::Mat& mask, cv::Point2d p) {
  const int x = static_cast<int>(p.x + 0.5), y = static_cast<int>(p.y + 0.5);
  const auto canopy = [&](int c, int r) {
    return c >= 0 && r >= 0 && c < mask.cols && r < mask.rows && mask.ptr<uint8_t>(r)[c] != 0;
  };
  return canopy(x - 1, y) || canopy(x + 1, y) || canopy(x, y - 1) || canopy(x, y + 1);
}

}  // namespace

VirtualScan VirtualScanner::cast(const cv::Mat& mask, cv::Point2d origin, double mpp, const cv::Mat& valid,
                                 double heading, const BeamPlanes* planes) const {
  checkCastInputs(mask, origin, mpp, valid, heading);
  VirtualScan out = invalidScan();
  const MaskProbe probe(mask, valid);
  bool inside;
  if (probe.at(origin.x, origin.y, inside) || besideCanopy(mask, origin)) {
    out.origin_in_canopy = true;
    return out;
  }
  if (!inside) return out;  // the vehicle stands on no-data: nothing seen

  const double r0 = params_.range_min / mpp, r1 = params_.range_max / mpp;
  const int n = params_.coarse_samples;
  const BeamSampling sampling{r0, (r1 - r0) / (n - 1), n, params_.fine_step_px};
  // The beams' image directions: the robot's frame turned by its heading (heading 0: exactly
  // the tables, x * 1 + y * 0).
  const double ch = std::cos(heading), sh = std::sin(heading);
  for (int b = 0; b < params_.beams; ++b) {
    // The beam's own plane, shown on the mask's scaled by k about the nadir (1: the mask's plane).
    const double k = planes ? planes->scale[b] : 1.0;
    const cv::Point2d o = planes ? planes->nadir_px + (origin - planes->nadir_px) * k : origin;
    const BeamRay ray{o, (cos_[b] * ch + sin_[b] * sh) * k, (sin_[b] * ch - cos_[b] * sh) * k};
    // on its plane the vehicle stands under a crown's edge, or its start is off the mask
    if (planes && (probe.at(o.x, o.y, inside) || !inside)) continue;  // NaN
    const float range = beamRange(probe, ray, sampling, mpp);
    out.ranges[b] = range;
    if (std::isfinite(range)) ++out.valid_beams;
  }
  return out;
}

}  // namespace canopy_mcl
