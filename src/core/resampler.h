// KLD-adaptive resampling (Fox 2003), with recovery's random particles: two, chosen once from
// LocalizerParams::resampler.
//  - amcl's order (kAmcl): the update weighs, and then resamples as amcl's pf_update_resample: multinomial draws
//    from the weights, each replaced by a random free pose with probability `random_share`, until the count
//    reaches the KLD bound for the bins (x, y, heading) the draws occupy; with selective_resampling only when the
//    weights have degenerated.
//  - MRPT's KLD step (kMrpt), the reference: on an update due to resample, random particles holding `random_share`
//    of the weight join the set, and MRPT's update step resamples it (KLD) and then weighs the new set.
#pragma once

#include <pcg_random.hpp>

#include <memory>

#include "canopy_mcl/localizer_params.h"
#include "free_space.h"
#include "mrpt_filter.h"
#include "particle_weights.h"
#include "sensor_model.h"

namespace canopy_mcl {

class Resampler {
 public:
  virtual ~Resampler() = default;
  // The update's weighting with `sensor` (prepared for the scan) on an update `due` to resample or not: MRPT's
  // KLD step resamples here, before it weighs. Returns the fit (SensorModel::weigh).
  virtual double weigh(bool due, double random_share, SensorModel& sensor, const PriorWeights& prior) = 0;
  // Whether an update `due` to resample does, once weighed (selective_resampling: only degenerate weights).
  virtual bool resamples(bool due) = 0;
  // The resampling after the weighting (amcl's order), `random_share` of the draws random free poses; nothing
  // where weigh() resampled.
  virtual void resampleAfterWeighing(double random_share) = 0;
  // The random particles of this update's resampling.
  int randomParticles() const { return random_particles_; }

 protected:
  int random_particles_ = 0;
};

// The resampler LocalizerParams::resampler names, on the filter's particles; random poses from `free` with `rng`.
std::unique_ptr<Resampler> makeResampler(const LocalizerParams& p, MrptFilter& filter, const FreeSpace& free,
                                         pcg64& rng);

}  // namespace canopy_mcl
