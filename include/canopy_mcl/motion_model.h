// Odometry motion models: ROS amcl's four (odom_model_type), with amcl's meaning of alpha1-5 in
// each. Written here because MRPT 2.5.8's mmThrun collapses the particle filter (reference
// section 2).
//
// diff: a differential-drive robot's increment as rotate (rot1), drive straight (trans), rotate
// (rot2), each with Gaussian noise (Thrun, Probabilistic Robotics, sample_motion_model_odometry);
// omni: an omnidirectional robot's as a translation along the increment's bearing, a strafe
// across it and a rotation. The "-corrected" models take the alpha-weighted sums as variances
// (their square roots are the standard deviations); the plain ones, as amcl, take the sums
// themselves as standard deviations. amcl kept that for the YAMLs tuned against it, and so do we.
#pragma once

#include <mrpt/math/TPose2D.h>

#include <cmath>
#include <cstddef>
#include <random>

#include "canopy_mcl/float_math.h"
#include "canopy_mcl/ziggurat.h"

namespace canopy_mcl {

// amcl's odom_model_type values, in the parameter table's order of names.
enum class OdomModel { kDiff, kOmni, kDiffCorrected, kOmniCorrected };

struct MotionParams {
  // Defaults: the paper's omni-corrected model and alphas (0.05, 0.05, 0.10, 0.05, 0.03).
  OdomModel type = OdomModel::kOmniCorrected;  // odom_model_type
  // amcl odom_alpha1..5; their meaning depends on the model (amcl's code, not its wiki):
  //   diff:  alpha1 rotation noise from rotation, alpha2 rotation noise from translation,
  //          alpha3 translation noise from translation, alpha4 translation noise from rotation;
  //   omni:  alpha1 translation and strafe noise from rotation, alpha2 rotation noise from
  //          translation, alpha3 translation noise from translation, alpha4 rotation noise from
  //          rotation, alpha5 strafe noise from translation (diff ignores it).
  double alpha1 = 0.05;
  double alpha2 = 0.05;
  double alpha3 = 0.10;
  double alpha4 = 0.05;
  double alpha5 = 0.03;
};

// Throws std::invalid_argument on a negative or non-finite alpha or an unknown model.
void validate(const MotionParams& p);

// Smallest signed difference a - b, in (-pi, pi].
double angleDiff(double a, double b);

// Whether odometry moved farther between two readings `seconds` apart than a robot driving at
// `max_speed` m/s could (with a metre's slack): an encoder reset, a simulator restarted, a
// transform from another source. The filter would carry every particle along with it.
bool odometryJumped(const mrpt::math::TPose2D& before, const mrpt::math::TPose2D& now, double seconds,
                    double max_speed);

class MotionModel {
 public:
  explicit MotionModel(const MotionParams& params = {});

  // The increment between two odometry poses (odom frame), once per update.
  void setIncrement(const mrpt::math::TPose2D& odom_before, const mrpt::math::TPose2D& odom_now);

  // Moves one particle by the increment with sampled noise (three standard normal draws from
  // `rng`, a 64-bit generator).
  template <class Rng>
  void sample(mrpt::math::TPose2D& particle, Rng& rng) const;

  // The same for `count` particles from `first` (at most kChunk), `pose(*it)` each one's pose:
  // the step headings' sines and cosines are computed for all of them at once (float_math.h's
  // vector sinCos), with the same values and draws as sample() one by one.
  static constexpr size_t kChunk = 128;
  template <class It, class PoseOf, class Rng>
  void sampleChunk(It first, size_t count, PoseOf pose, Rng& rng) const;

  const MotionParams& params() const { return params_; }

 private:
  bool diff() const { return params_.type == OdomModel::kDiff || params_.type == OdomModel::kDiffCorrected; }
  // A standard deviation from an alpha-weighted sum: its root (corrected models) or itself.
  double deviation(double sum) const;
  // One particle's noisy increment: the heading its step is taken along (relative to the
  // particle's), the step's length, its strafe (omni) and the rotation.
  struct Draw {
    double along, trans, strafe, rot;
  };
  template <class Rng>
  Draw draw(Rng& rng) const;
  static void apply(mrpt::math::TPose2D& p, const Draw& d, float s, float c);

  MotionParams params_;
  // The increment: omni: length, rotation, bearing relative to the odometry heading; diff:
  // rot1, trans, rot2.
  double trans_ = 0, rot_ = 0, bearing_ = 0, rot1_ = 0, rot2_ = 0;
  double trans_sd_ = 0, rot_sd_ = 0, strafe_sd_ = 0, rot1_sd_ = 0, rot2_sd_ = 0;
  StandardNormal n01_;  // the ziggurat: three draws per particle and update
};

template <class Rng>
MotionModel::Draw MotionModel::draw(Rng& rng) const {
  if (diff()) {  // amcl's order of draws: rot1, trans, rot2
    Draw d;
    const double rot1 = rot1_ - rot1_sd_ * n01_(rng);
    d.trans = trans_ - trans_sd_ * n01_(rng);
    const double rot2 = rot2_ - rot2_sd_ * n01_(rng);
    d.along = rot1;
    d.strafe = 0;
    d.rot = rot1 + rot2;
    return d;
  }
  Draw d;
  d.along = bearing_;
  d.trans = trans_ + trans_sd_ * n01_(rng);
  d.rot = rot_ + rot_sd_ * n01_(rng);
  d.strafe = strafe_sd_ * n01_(rng);
  return d;
}

inline void MotionModel::apply(mrpt::math::TPose2D& p, const Draw& d, float sf, float cf) {
  const double c = cf, s = sf;
  p.x += d.trans * c + d.strafe * s;
  p.y += d.trans * s - d.strafe * c;
  p.phi += d.rot;  // |rot| < 3 pi (diff's two turns): at most two wrap steps
  while (p.phi > M_PI) p.phi -= 2 * M_PI;
  while (p.phi <= -M_PI) p.phi += 2 * M_PI;
}

template <class Rng>
void MotionModel::sample(mrpt::math::TPose2D& p, Rng& rng) const {
  // float sine and cosine: several times faster, and their 1e-7 error moves a 0.2 m step by 20 nm
  const Draw d = draw(rng);
  float s, c;
  sinCos(static_cast<float>(d.along + p.phi), s, c);
  apply(p, d, s, c);
}

template <class It, class PoseOf, class Rng>
void MotionModel::sampleChunk(It first, size_t count, PoseOf pose, Rng& rng) const {
  Draw d[kChunk];
  float heading[kChunk] = {}, s[kChunk], c[kChunk];  // zeroed: only count of them are set
  It it = first;
  for (size_t j = 0; j < count; ++j, ++it) {
    d[j] = draw(rng);
    heading[j] = static_cast<float>(d[j].along + pose(*it).phi);
  }
  sinCos(heading, s, c, static_cast<int>(count));
  it = first;
  for (size_t j = 0; j < count; ++j, ++it) apply(pose(*it), d[j], s[j], c[j]);
}

}  // namespace canopy_mcl
