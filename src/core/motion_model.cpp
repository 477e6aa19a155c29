#include "canopy_mcl/motion_model.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace canopy_mcl {

// validate(OmniMotionParams): localizer_params.cpp, from the parameter table.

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

OmniMotionModel::OmniMotionModel(const OmniMotionParams& params) : params_(params) {
  validate(params_);
}

void OmniMotionModel::setIncrement(const mrpt::math::TPose2D& before,
                                   const mrpt::math::TPose2D& now) {
  const double dx = now.x - before.x, dy = now.y - before.y;
  trans_ = std::hypot(dx, dy);
  rot_ = angleDiff(now.phi, before.phi);
  // Direction of travel relative to the odometry heading; each particle adds its own heading.
  bearing_ = trans_ > 0 ? angleDiff(std::atan2(dy, dx), before.phi) : 0.0;
  const auto& a = params_;
  trans_sd_ = std::sqrt(a.alpha3 * trans_ * trans_ + a.alpha1 * rot_ * rot_);
  rot_sd_ = std::sqrt(a.alpha4 * rot_ * rot_ + a.alpha2 * trans_ * trans_);
  strafe_sd_ = std::sqrt(a.alpha1 * rot_ * rot_ + a.alpha5 * trans_ * trans_);
}

}  // namespace canopy_mcl
