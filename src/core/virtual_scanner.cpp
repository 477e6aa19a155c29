#include "canopy_mcl/virtual_scanner.h"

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

VirtualScan VirtualScanner::cast(const cv::Mat& mask, cv::Point2d origin, double mpp, const cv::Mat& valid,
                                 double heading, const BeamPlanes* planes) const {
  if (mask.empty() || mask.type() != CV_8UC1)
    throw std::invalid_argument("VirtualScanner::scan: expected a non-empty 8-bit mask (CV_8UC1)");
  if (!valid.empty() && (valid.type() != CV_8UC1 || valid.size() != mask.size()))
    throw std::invalid_argument("VirtualScanner::scan: the valid-area mask must be CV_8UC1 and the mask's size");
  if (!std::isfinite(mpp) || !(mpp > 0))
    throw std::invalid_argument("VirtualScanner::scan: metres per pixel must be positive, got " +
                                std::to_string(mpp));
  const int w = mask.cols, h = mask.rows;
  if (!std::isfinite(origin.x) || !std::isfinite(origin.y) || origin.x < -0.5 ||
      origin.y < -0.5 || origin.x >= w - 0.5 || origin.y >= h - 0.5)
    throw std::invalid_argument("VirtualScanner::scan: origin (" + std::to_string(origin.x) +
                                ", " + std::to_string(origin.y) + ") is outside the " +
                                std::to_string(w) + " x " + std::to_string(h) + " image");
  if (!std::isfinite(heading))
    throw std::invalid_argument("VirtualScanner::scan: the robot's heading is not finite");

  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  VirtualScan out = invalidScan();

  // Nearest pixel, with the bounds checked on the coordinates (pixel centres at integers).
  const double x_hi = w - 0.5, y_hi = h - 0.5;
  // Outside the valid area (no-data) is as outside the image.
  const bool check_valid = !valid.empty();
  auto at = [&](double x, double y, bool& inside) -> bool {
    inside = x >= -0.5 && y >= -0.5 && x < x_hi && y < y_hi;
    if (!inside) return false;
    const int row = static_cast<int>(y + 0.5), col = static_cast<int>(x + 0.5);
    if (check_valid && !valid.ptr<uint8_t>(row)[col]) {
      inside = false;
      return false;
    }
    return mask.ptr<uint8_t>(row)[col] != 0;
  };
  bool inside;
  if (at(origin.x, origin.y, inside)) {
    out.origin_in_canopy = true;
    return out;
  }
  if (!inside) return out;  // the vehicle stands on no-data: nothing seen

  const double r0 = params_.range_min / mpp, r1 = params_.range_max / mpp;
  const int n = params_.coarse_samples;
  const double step = (r1 - r0) / (n - 1);
  const double fine = params_.fine_step_px;
  // The beams' image directions: the robot's frame turned by its heading (heading 0: exactly
  // the tables, x * 1 + y * 0).
  const double ch = std::cos(heading), sh = std::sin(heading);
  for (int b = 0; b < params_.beams; ++b) {
    // The beam's own plane, shown on the mask's scaled by k about the nadir (1: the mask's plane).
    const double k = planes ? planes->scale[b] : 1.0;
    const cv::Point2d o = planes ? planes->nadir_px + (origin - planes->nadir_px) * k : origin;
    const double c = (cos_[b] * ch + sin_[b] * sh) * k, s = (sin_[b] * ch - cos_[b] * sh) * k;
    float range = inf;
    // on its plane the vehicle stands under a crown's edge, or its start is off the mask
    if (planes && (at(o.x, o.y, inside) || !inside)) continue;  // NaN
    double prev = -1;  // last coarse radius that was free
    for (int i = 0; i < n; ++i) {
      const double r = r0 + i * step;
      const bool hit = at(o.x + r * c, o.y + r * s, inside);
      if (!inside) {
        range = nan;
        break;
      }
      if (hit) {
        // The first canopy pixel between the last free coarse radius and this hit: walk in
        // 1 px steps, then halve the last interval down to the fine step.
        double lo = prev < 0 ? r0 : prev, hi = r;
        if (prev >= 0) {
          for (double q = lo + 1.0; q < hi; q += 1.0) {
            if (at(o.x + q * c, o.y + q * s, inside)) {
              hi = q;
              break;
            }
            lo = q;
          }
          while (hi - lo > fine) {
            const double mid = 0.5 * (lo + hi);
            if (at(o.x + mid * c, o.y + mid * s, inside)) hi = mid;
            else lo = mid;
          }
        }
        range = static_cast<float>(hi * mpp);
        break;
      }
      prev = r;
    }
    out.ranges[b] = range;
    if (std::isfinite(range)) ++out.valid_beams;
  }
  return out;
}

}  // namespace canopy_mcl
