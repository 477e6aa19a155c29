#include "canopy_mcl/motion_model.h"

#include <algorithm>
#include <cmath>

namespace canopy_mcl {

// validate(MotionParams): localizer_params.cpp, from the parameter table.

bool odometryJumped(const mrpt::math::TPose2D& before, const mrpt::math::TPose2D& now, double seconds,
                    double max_speed) {
  if (!(max_speed > 0)) return false;  // the check off
  return std::hypot(now.x - before.x, now.y - before.y) > max_speed * std::max(0.0, seconds) + 1.0;
}

double angleDiff(double a, double b) {
  double d = a - b;
  if (std::abs(d) <= 3 * M_PI) {  // the usual case (angles already wrapped): no division
    if (d > M_PI) d -= 2 * M_PI;
    else if (d <= -M_PI) d += 2 * M_PI;
    return d;
  }
  d = std::remainder(d, 2 * M_PI);
  if (d <= -M_PI) d += 2 * M_PI;
  return d;
}

MotionModel::MotionModel(const MotionParams& params) : params_(params) { validate(params_); }

double MotionModel::deviation(double sum) const {
  const bool corrected = params_.type == OdomModel::kDiffCorrected || params_.type == OdomModel::kOmniCorrected;
  return corrected ? std::sqrt(sum) : sum;
}

void MotionModel::setIncrement(const mrpt::math::TPose2D& before, const mrpt::math::TPose2D& now) {
  const double dx = now.x - before.x, dy = now.y - before.y;
  const auto& a = params_;
  trans_ = std::hypot(dx, dy);
  rot_ = angleDiff(now.phi, before.phi);
  if (diff()) {
    // As amcl: no bearing from two poses this close (a turn on the spot); backward and forward
    // motion get the same noise (the turns' distance from 0 or pi).
    rot1_ = trans_ < 0.01 ? 0.0 : angleDiff(std::atan2(dy, dx), before.phi);
    rot2_ = angleDiff(rot_, rot1_);
    const double r1 = std::min(std::abs(rot1_), std::abs(angleDiff(rot1_, M_PI)));
    const double r2 = std::min(std::abs(rot2_), std::abs(angleDiff(rot2_, M_PI)));
    rot1_sd_ = deviation(a.alpha1 * r1 * r1 + a.alpha2 * trans_ * trans_);
    trans_sd_ = deviation(a.alpha3 * trans_ * trans_ + a.alpha4 * r1 * r1 + a.alpha4 * r2 * r2);
    rot2_sd_ = deviation(a.alpha1 * r2 * r2 + a.alpha2 * trans_ * trans_);
    return;
  }
  // Direction of travel relative to the odometry heading; each particle adds its own heading.
  bearing_ = trans_ > 0 ? angleDiff(std::atan2(dy, dx), before.phi) : 0.0;
  trans_sd_ = deviation(a.alpha3 * trans_ * trans_ + a.alpha1 * rot_ * rot_);
  rot_sd_ = deviation(a.alpha4 * rot_ * rot_ + a.alpha2 * trans_ * trans_);
  strafe_sd_ = deviation(a.alpha1 * rot_ * rot_ + a.alpha5 * trans_ * trans_);
}

}  // namespace canopy_mcl
