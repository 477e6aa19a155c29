// amcl's recovery (augmented MCL, Probabilistic Robotics table 8.3): random particles while the
// short-term average of the measurement fit falls below the long-term one. Four changes from
// amcl, each because amcl's rule failed a test here:
//  - the averages are of the per-beam fit, so a headland (few canopies in view) is not a lost
//    robot, and independent of the particle count, which KLD changes every update;
//  - they start once the filter has first settled (recovery_start_std): started during the
//    global search, the slow average stays pinned to the search's low fit for ~1/alpha_slow
//    updates and a kidnapping goes unnoticed;
//  - they are not reset after an injection: amcl's reset stopped injection after the first, tiny
//    one, and a kidnapped robot stayed lost;
//  - injection needs a drop of more than recovery_min_drop: another aisle's canopies may fit a
//    little worse than the last one's, which is not a lost robot.
#pragma once

#include "canopy_mcl/localizer_params.h"

namespace canopy_mcl {

class Recovery {
 public:
  explicit Recovery(const LocalizerParams& p)
      : alpha_slow_(p.recovery_alpha_slow), alpha_fast_(p.recovery_alpha_fast),
        start_std_(p.recovery_start_std), min_drop_(p.recovery_min_drop) {}

  // A new start (global localization, a given pose): the averages wait for the filter to settle.
  void reset() { w_slow_ = w_fast_ = 0, started_ = false; }
  bool started() const { return started_; }
  // Starts the averages when the particles' position spread (m) shows the filter has settled.
  void startIfSettled(double position_spread) { started_ = started_ || position_spread < start_std_; }
  // One update's fit: the expected per-beam likelihood under the particles' prior weights.
  void observe(double fit);
  // w_diff: the share of random particles the next resampling draws (0 when disabled or not
  // started).
  double randomShare() const;

  double slow() const { return w_slow_; }
  double fast() const { return w_fast_; }

 private:
  double alpha_slow_, alpha_fast_, start_std_, min_drop_;
  double w_slow_ = 0, w_fast_ = 0;
  bool started_ = false;
};

}  // namespace canopy_mcl
