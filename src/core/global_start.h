// The scan-seeded global start (LocalizerParams::global_candidates_per_bin) and its state: the global start's
// importance sampling, where the scan's likelihood is the proposal's weight, so that the particles start where
// the scan fits and a pose near the truth is among the candidates even when max_particles uniform poses would leave
// none within the likelihood's reach (amcl's full-heading failure). On the first scan after a global localization,
// candidates uniform over the free space are weighed with it and the heaviest climbed to the place each stands for
// (global_search.h); the particles gather around those places. Until the filter first settles, a scan that reaches
// kReseedGain farther seeds half of them again, and so does a thinned search that settles where a fresh search of
// the scan finds a better place (at most kSettleChecks times). A remembered start pose is checked the same way on
// its first scans (kStartPoseChecks).
#pragma once

#include <mrpt/math/TPose2D.h>
#include <pcg_random.hpp>

#include <cstddef>
#include <optional>
#include <vector>

#include "canopy_mcl/likelihood_field.h"
#include "canopy_mcl/localizer.h"
#include "canopy_mcl/localizer_params.h"
#include "free_space.h"
#include "global_search.h"

namespace canopy_mcl {

class GlobalStart {
 public:
  // Candidates and climbs on `field`, drawn over `free` from `rng`.
  GlobalStart(const LikelihoodField& field, const FreeSpace& free, const LocalizerParams& p, pcg64& rng)
      : field_(field), free_(free), params_(p), rng_(rng) {}

  // A global localization: the search waits for its first scan (none with global_candidates_per_bin 0: amcl's
  // start, the uniform particles alone).
  void start();
  // A start pose instead: no search; a remembered one (StartPose::kRemembered) is checked on its first scans.
  void startAt(StartPose kind);
  // The filter has settled and recovery started: the search is over.
  void end() { searching_ = false; }
  bool pending() const { return pending_; }  // the first scan is awaited
  bool checkingStartPose() const { return check_start_pose_; }

  // When this scan seeds the search, how many of the current particles the seeding keeps (drawn by weight): none at
  // the search's first scan, half when the search sees kReseedGain farther than where it was last seeded.
  std::optional<size_t> seedDue(const ScanBeams& beams) const;
  // `count` poses around the places this scan's climbed candidates reach (into `out`); returns the candidates'
  // mean per-beam fit.
  double seed(const ScanBeams& beams, size_t count, std::vector<mrpt::math::TPose2D>& out);
  // Whether the search's settling (`settled`) is to be checked against a fresh search of the scan: a thinned search
  // checked fewer than kSettleChecks times; counts the check.
  bool settleCheckDue(bool settled);
  // A thinned search can settle on a place next to a row like the robot's: the scan fits there nearly as well, and
  // the place nearer the truth was never among the climbed candidates. Whether a fresh search of the scan finds a
  // place elsewhere than `settled` that fits it better, each climbed to its best fit on sigma_hit's weight.
  bool betterPlaceElsewhere(const ScanBeams& beams, mrpt::math::TPose2D settled);
  // A remembered start pose's check (the settle check's question, asked of `pose`) at one of its first scans:
  // whether it is refused, a global search then to start. A robot switched off and carried elsewhere, or
  // parameters left on the server by an earlier launch, leave a pose the filter would otherwise hold on to (its
  // recovery starts only once it settles, and it settles there).
  bool startPoseRefused(const ScanBeams& beams, const mrpt::math::TPose2D& pose);

  double candidatesWanted() const;  // global_candidates_per_bin's count, before the caps
  size_t candidates() const;        // between max_particles and kMaxGlobalCandidatesFactor times that
  double thinning() const;          // wanted / drawn candidates: > 1 when capped

 private:
  // Candidates weighed with the scan, the `places` heaviest climbed to the place each stands for; their mean
  // per-beam fit into `fit` when given.
  std::vector<mrpt::math::TPose2D> climbedPlaces(const ScanBeams& beams, size_t places, double* fit);
  // global_search::climb in free space with the KLD bins' steps; returns the weight reached.
  double climb(const global_search::LevelBeams& levels, mrpt::math::TPose2D& pose, double weight) const;

  const LikelihoodField& field_;
  const FreeSpace& free_;
  LocalizerParams params_;
  pcg64& rng_;
  bool pending_ = false;           // global localization waits for its first scan
  bool searching_ = false;         // a seeded global search, until the filter first settles
  double seeded_reach_ = 0;        // reach (m) of the scan the search was last seeded from
  int settle_checks_ = 0;          // the settle checks of this search
  bool check_start_pose_ = false;  // a remembered start pose, until its scans have checked it
  int start_pose_checks_ = 0, start_pose_contradictions_ = 0;  // its checks, and those that refused it
};

}  // namespace canopy_mcl
