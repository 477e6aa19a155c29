// The pose estimate of a particle set: the mean of its heaviest dense core of particles (particle_clusters.h), with
// the covariance about that mean and the weight share of the amcl cluster around it (PoseEstimate).
#pragma once

#include <mrpt/math/TPose2D.h>

#include <cstddef>
#include <vector>

#include "canopy_mcl/localizer.h"
#include "canopy_mcl/particle_clusters.h"
#include "particle_weights.h"

namespace canopy_mcl {

class PoseEstimator {
 public:
  // Clusters in KLD bins of this size (m, rad).
  PoseEstimator(double bin_xy, double bin_phi) : clusterer_(bin_xy, bin_phi) {}

  PoseEstimate estimate(const Particles& ps) const;
  // The whole set's position standard deviation, sqrt(var x + var y), m.
  double positionSpread(const Particles& ps) const;

 private:
  // Weighted mean and covariance of the given particles (all when `members` is null); `w` the
  // linear weights (largest 1).
  PoseEstimate moments(const std::vector<double>& w, const std::vector<size_t>* members) const;
  // Their weighted mean alone (moments' own), and their summed weight into `total`.
  mrpt::math::TPose2D weightedMean(const std::vector<double>& w, const std::vector<size_t>* members,
                                   double& total) const;

  // Scratch kept between estimates: no allocation per estimate.
  mutable ParticleClusterer clusterer_;
  mutable std::vector<mrpt::math::TPose2D> poses_;
  mutable std::vector<double> weights_;
  mutable std::vector<size_t> members_, core_members_;  // of the estimate's cluster and core
};

}  // namespace canopy_mcl
