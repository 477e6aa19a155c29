// Odometry motion model: ROS amcl's omnidirectional model with the "omni-corrected" semantics
// (standard deviations are square roots of the alpha-weighted sums). Written here because
// MRPT 2.5.8's mmThrun collapses the particle filter (reference section 2).
#pragma once

#include <mrpt/math/TPose2D.h>

#include <cmath>
#include <random>

#include "canopy_mcl/float_math.h"
#include "canopy_mcl/ziggurat.h"

namespace canopy_mcl {

struct OmniMotionParams {
  // amcl odom_alpha1..5. Defaults: the paper's (0.05, 0.05, 0.10, 0.05, 0.03).
  double alpha1 = 0.05;  // translation and strafe noise from rotation
  double alpha2 = 0.05;  // rotation noise from translation
  double alpha3 = 0.10;  // translation noise from translation
  double alpha4 = 0.05;  // rotation noise from rotation
  double alpha5 = 0.03;  // strafe noise from translation
};

// Throws std::invalid_argument on a negative or non-finite alpha.
void validate(const OmniMotionParams& p);

// Smallest signed difference a - b, in (-pi, pi].
double angleDiff(double a, double b);

class OmniMotionModel {
 public:
  explicit OmniMotionModel(const OmniMotionParams& params = {});

  // The increment between two odometry poses (odom frame), once per update.
  void setIncrement(const mrpt::math::TPose2D& odom_before, const mrpt::math::TPose2D& odom_now);

  // Moves one particle by the increment with sampled noise (three standard normal draws from
  // `rng`, a 64-bit generator).
  template <class Rng>
  void sample(mrpt::math::TPose2D& particle, Rng& rng) const;
  // The same, with s and c the sine and cosine of stepHeading(particle.phi), computed for many
  // particles at once (float_math.h's sinCos: the same values as sample's own).
  template <class Rng>
  void sample(mrpt::math::TPose2D& particle, Rng& rng, float s, float c) const;
  // The heading of a particle's step: its own plus the increment's bearing.
  float stepHeading(double phi) const { return static_cast<float>(bearing_ + phi); }

  const OmniMotionParams& params() const { return params_; }

 private:
  OmniMotionParams params_;
  double trans_ = 0, rot_ = 0, bearing_ = 0;  // increment: length, rotation, heading offset
  double trans_sd_ = 0, rot_sd_ = 0, strafe_sd_ = 0;
  StandardNormal n01_;  // the ziggurat: three draws per particle and update
};

template <class Rng>
void OmniMotionModel::sample(mrpt::math::TPose2D& p, Rng& rng) const {
  // float sine and cosine: several times faster, and their 1e-7 error moves a 0.2 m step by 20 nm
  float s, c;
  sinCos(stepHeading(p.phi), s, c);
  sample(p, rng, s, c);
}

template <class Rng>
void OmniMotionModel::sample(mrpt::math::TPose2D& p, Rng& rng, float sf, float cf) const {
  const double c = cf, s = sf;
  const double trans = trans_ + trans_sd_ * n01_(rng);
  const double rot = rot_ + rot_sd_ * n01_(rng);
  const double strafe = strafe_sd_ * n01_(rng);
  p.x += trans * c + strafe * s;
  p.y += trans * s - strafe * c;
  p.phi += rot;  // rot is small: one wrap step suffices
  if (p.phi > M_PI) p.phi -= 2 * M_PI;
  else if (p.phi <= -M_PI) p.phi += 2 * M_PI;
}

}  // namespace canopy_mcl
