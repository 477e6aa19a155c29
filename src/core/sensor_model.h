// The measurement model: how well a scan fits each particle, as a log-likelihood for its weight and a per-beam fit
// for recovery. Two, chosen once from LocalizerParams::laser_model: ours (amcl's likelihood field on the canopy map,
// LikelihoodField, weighed in chunks of particles), and MRPT's lmLikelihoodField_Thrun on its occupancy grid, the
// reference. Either weighs the whole set (weigh) or, inside MRPT's update step, one particle at a time
// (ParticleMeasurement).
#pragma once

#include <mrpt/obs/CSensoryFrame.h>

#include <memory>
#include <vector>

#include "canopy_mcl/likelihood_field.h"
#include "canopy_mcl/localizer.h"
#include "canopy_mcl/localizer_params.h"
#include "mrpt_filter.h"
#include "particle_weights.h"

namespace canopy_mcl {

class SensorModel : public ParticleMeasurement {
 public:
  // amcl's beam skipping, where the model has it (ours, with do_beamskip): removes from `beams` those that too
  // little of the particles' `prior` weight agrees with; returns how many.
  virtual int skipBeams(ScanBeams& beams, const Particles& ps, const std::vector<double>& prior) const = 0;
  // Makes the model ready for this scan (`beams` its beams in use), before weigh() or MRPT's step.
  virtual void prepare(const Scan& scan, const ScanBeams& beams) = 0;
  // Adds each particle's log-likelihood (times MRPT's powFactor) to its log weight, and returns the fit: the
  // per-beam likelihood expected under the prior weights. The weights are left for normaliseLogWeights (MRPT's
  // step has normalised them already).
  virtual double weigh(const PriorWeights& prior) = 0;
  // The observation MRPT's update step hands to logLikelihood: MRPT's scan, or an empty one for ours.
  virtual mrpt::obs::CSensoryFrame frame() const = 0;
};

// The model laser_model names, on `field` (ours) or on the filter's grid (MRPT's); `filter` holds the particles.
std::unique_ptr<SensorModel> makeSensorModel(const LocalizerParams& p, const LikelihoodField& field,
                                             MrptFilter& filter);

}  // namespace canopy_mcl
