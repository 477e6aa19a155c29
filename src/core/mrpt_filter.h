// The particle set, kept in MRPT's Monte Carlo localization filter (CMonteCarloLocalization2D) so that MRPT's own
// update step (CParticleFilter::executeOn: pfStandardProposal with its KLD step) can run on it: the reference backend
// (LocalizerParams::resampler kMrpt, laser_model kMrptLikelihoodField) that the filter's own steps reproduce. The
// step weighs each particle with the measurement it is given (ParticleMeasurement).
#pragma once

#include <mrpt/bayes/CParticleFilter.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/poses/CPose3D.h>
#include <mrpt/slam/CMonteCarloLocalization2D.h>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/localizer_params.h"

namespace canopy_mcl {

class MrptFilter;

// One particle's measurement in MRPT's update step: the log-likelihood of `sf` at `x` (the particle's pose as MRPT
// hands it), and the particle's per-beam fit, for recovery, into `fit`.
class ParticleMeasurement {
 public:
  virtual ~ParticleMeasurement() = default;
  virtual double logLikelihood(const MrptFilter& filter, size_t i, const mrpt::obs::CSensoryFrame& sf,
                               const mrpt::poses::CPose3D& x, double& fit) const = 0;
};

// MRPT's global generator as new from `seed` (MRPT's KLD step draws from it). randomize(seed) alone keeps the spare
// value its std::normal_distribution caches: the KLD step draws one Gaussian per particle (from the zero-noise
// action), so after a run with an odd count the next run's uniform draws shifted by one and a seeded run depended on
// the run before it in the process.
void seedMrptGenerator(uint64_t seed);

class MrptFilter : public mrpt::slam::CMonteCarloLocalization2D {
 public:
  // The map as MRPT's occupancy grid (outlines occupied, interiors unknown); KLD sampling with the parameters' bins,
  // error, quantile and particle counts.
  MrptFilter(const CanopyMap& map, const LocalizerParams& p);

  // MRPT's update step with `model` as its measurement of `sf`: with `resample`, first its KLD step (a zero increment
  // without noise: the motion model has moved the particles), then log_w += log-likelihood * powFactor for every
  // particle, then MRPT's normalisation. Returns each particle's fit, by its index in the set after the step.
  const std::vector<double>& step(const ParticleMeasurement& model, const mrpt::obs::CSensoryFrame& sf, bool resample);

  // MRPT's own laser model (the grid's likelihoodOptions) at `x`: its log-likelihood of `sf`.
  double mrptLogLikelihood(size_t i, const mrpt::obs::CSensoryFrame& sf, const mrpt::poses::CPose3D& x) const;
  mrpt::maps::COccupancyGridMap2D& grid() { return *grid_; }
  double powFactor() const { return pf_.m_options.powFactor; }

 private:
  // The hook MRPT's update step calls per particle: the step's measurement, its fit recorded by index.
  double PF_SLAM_computeObservationLikelihoodForParticle(const mrpt::bayes::CParticleFilter::TParticleFilterOptions& o,
                                                         size_t i, const mrpt::obs::CSensoryFrame& sf,
                                                         const mrpt::poses::CPose3D& x) const override;

  // The step under way: its measurement, and where the hook puts each particle's fit (MRPT's hook returns only the
  // log-likelihood). Set for the one executeOn call.
  struct Step {
    const ParticleMeasurement& model;
    std::vector<double>& fits;
  };
  const Step* step_ = nullptr;
  std::vector<double> fits_;
  size_t max_particles_ = 0;
  mrpt::maps::COccupancyGridMap2D::Ptr grid_;
  mrpt::bayes::CParticleFilter pf_;
  mrpt::obs::CActionCollection zero_action_;
};

}  // namespace canopy_mcl
