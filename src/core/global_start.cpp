#include "global_start.h"

#include "canopy_mcl/motion_model.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace canopy_mcl {

using mrpt::math::TPose2D;

void GlobalStart::start() {
  pending_ = params_.global_candidates_per_bin > 0;
  searching_ = pending_;
  seeded_reach_ = 0;
  settle_checks_ = 0;
  check_start_pose_ = false;
}

void GlobalStart::startAt(StartPose kind) {
  pending_ = searching_ = false;
  check_start_pose_ = kind == StartPose::kRemembered;
  start_pose_checks_ = start_pose_contradictions_ = 0;
}

std::optional<size_t> GlobalStart::seedDue(const ScanBeams& beams) const {
  if (pending_) return size_t{0};
  if (searching_ && global_search::reach(beams) >= global_search::kReseedGain * seeded_reach_)
    return static_cast<size_t>(params_.max_particles / 2);
  return std::nullopt;
}

double GlobalStart::thinning() const { return candidatesWanted() / static_cast<double>(candidates()); }

double GlobalStart::candidatesWanted() const {
  const double res = free_.resolution(), bin = params_.kld_bin_xy;
  const double heading_bins =
      std::max(1.0, (params_.initial_heading_max - params_.initial_heading_min) / params_.kld_bin_phi);
  return params_.global_candidates_per_bin * free_.freeCells() * res * res / (bin * bin) * heading_bins;
}

size_t GlobalStart::candidates() const {
  const double most = static_cast<double>(kMaxGlobalCandidatesFactor) * params_.max_particles;
  return static_cast<size_t>(
      std::clamp(std::ceil(candidatesWanted()), static_cast<double>(params_.max_particles), most));
}

std::vector<TPose2D> GlobalStart::climbedPlaces(const ScanBeams& beams, size_t places, double* fit) {
  const size_t n = candidates();
  const global_search::LevelBeams levels(field_, beams, thinning());
  const bool coarse = &levels.level(0) != &levels.fine();  // capped: level 0 wider than sigma_hit
  std::vector<TPose2D> candidates(n);
  std::vector<double> w(n);
  double fit_sum = 0;
  FreeSpace::Draws draws(free_, rng_);
  for (size_t i = 0; i < n; ++i) {
    candidates[i] = free_.randomPose(draws);
    w[i] = field_.weight(candidates[i], levels.level(0));
    if (fit) fit_sum += (coarse ? field_.weight(candidates[i], levels.fine()) : w[i]) - 1.0;  // sigma_hit's
  }
  if (fit) *fit = fit_sum / (static_cast<double>(n) * std::max(1, beams.size()));
  places = std::clamp<size_t>(places, 1, n);
  const std::vector<size_t> top = global_search::heaviest(w, places);
  std::vector<TPose2D> climbed(places);
  for (size_t j = 0; j < places; ++j) {
    climbed[j] = candidates[top[j]];
    climb(levels, climbed[j], w[top[j]]);
  }
  return climbed;
}

double GlobalStart::climb(const global_search::LevelBeams& levels, TPose2D& pose, double weight) const {
  const double step_xy = 0.5 * params_.kld_bin_xy, step_phi = 0.5 * params_.kld_bin_phi;
  const auto on_free = [this](double x, double y) { return free_.isFree(x, y); };
  return global_search::climb(field_, levels, pose, weight, step_xy, step_phi, on_free);
}

// The climbed places share the particles equally: the places then compete on the next scans.
double GlobalStart::seed(const ScanBeams& beams, size_t count, std::vector<TPose2D>& out) {
  pending_ = false;
  double fit = 0;
  const std::vector<TPose2D> climbed = climbedPlaces(beams, count / global_search::kParticlesPerPlace, &fit);
  // Each place's particles spread over the climb's last step, which resolves no finer.
  const double last = std::ldexp(1.0, 1 - global_search::kLevels);
  const double step_xy = 0.5 * params_.kld_bin_xy, step_phi = 0.5 * params_.kld_bin_phi;
  std::normal_distribution<double> n01(0, 1);
  out.resize(count);
  for (size_t i = 0; i < count; ++i) {
    const TPose2D& c = climbed[i % climbed.size()];
    out[i] = TPose2D(c.x + last * step_xy * n01(rng_), c.y + last * step_xy * n01(rng_),
                     c.phi + last * step_phi * n01(rng_));
  }
  seeded_reach_ = global_search::reach(beams);
  return fit;
}

bool GlobalStart::settleCheckDue(bool settled) {
  if (!(settled && searching_ && thinning() > 1 && settle_checks_ < global_search::kSettleChecks)) return false;
  ++settle_checks_;
  return true;
}

bool GlobalStart::betterPlaceElsewhere(const ScanBeams& beams, TPose2D settled) {
  const global_search::LevelBeams fine(field_, beams, 1.0);
  const double settled_fit = climb(fine, settled, field_.weight(settled, fine.fine()));
  for (TPose2D place : climbedPlaces(beams, params_.max_particles / global_search::kParticlesPerPlace, nullptr)) {
    const bool same = std::hypot(place.x - settled.x, place.y - settled.y) < global_search::kSamePlaceXy &&
                      std::abs(angleDiff(place.phi, settled.phi)) < global_search::kSamePlacePhi;
    if (!same && field_.weight(place, fine.fine()) > settled_fit) return true;
  }
  return false;
}

bool GlobalStart::startPoseRefused(const ScanBeams& beams, const TPose2D& pose) {
  ++start_pose_checks_;
  start_pose_contradictions_ += betterPlaceElsewhere(beams, pose);
  if (start_pose_contradictions_ >= global_search::kStartPoseRefusals) return true;
  const int left = global_search::kStartPoseChecks - start_pose_checks_;
  if (start_pose_contradictions_ + left < global_search::kStartPoseRefusals) check_start_pose_ = false;  // kept
  return false;
}

}  // namespace canopy_mcl
