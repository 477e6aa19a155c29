// The scan-seeded global search's steps (Localizer::seedFromScan), kept apart from the filter:
// which candidates go on, and the local climb that puts each on the place it stands for.
//
// Why a climb: a candidate drawn uniformly lies up to half a KLD bin (0.25 m, 5 degrees) from the
// nearest place the scan fits, and there amcl's weight (1 + sum p^3) is barely above that of a
// pose where it fits nowhere. Drawn by that weight, 20000 particles from a million candidates
// went mostly to mediocre poses, and in most failed full-heading starts none stood where the
// robot was (docs/localization.md). Climbed, the candidates near the truth reach its full fit
// before the places compete.
//
// Why coarse to fine: on a large map with every heading the candidates are capped
// (kMaxGlobalCandidatesFactor), and the nearest to the truth lies a metre and ten degrees from
// it, where sigma_hit's weight says nothing. Which candidates were climbed then depended on how
// the scan's few beams fell on the rows: a robot facing down its aisle found itself less often
// than one facing across (docs/localization.md). The candidates are weighed, and the climb starts,
// with a sigma that grows with their spacing; each level of the climb halves it to sigma_hit.
#pragma once

#include <mrpt/math/TPose2D.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <vector>

#include "canopy_mcl/likelihood_field.h"

namespace canopy_mcl::global_search {

// Particles per climbed candidate: max_particles / kParticlesPerPlace candidates are climbed.
// Fewer candidates miss the truth's basin; more leave each too few particles to hold it.
constexpr size_t kParticlesPerPlace = 4;
// The climb's steps: half a KLD bin, halved kLevels - 1 times (to 1/32 of a bin: 16 mm, 0.3 deg
// at amcl's bins), at most kStepsPerLevel moves at each.
constexpr int kLevels = 5;
constexpr int kStepsPerLevel = 8;
// During the search (until the filter first settles) a scan with this many times the reach of
// the scan last seeded from (reach: the sum of its valid beams' ranges) seeds half the particles
// again. A start at a headland sees a few canopies, and a start in a gap under a crown sees only
// that crown, every beam a few centimetres long: a search seeded from either may never hold the
// truth. Counting beams missed the second (all of laser_max_beams hit, so no later scan had 1.3
// times as many). Reach misses the opposite start, a few beams that reach far before many
// short ones; seeding again on either gain costs CPU and dilutes what the search has gathered.
constexpr double kReseedGain = 1.3;

// A thinned search's first settle is checked against a fresh search of the scan (at most
// kSettleChecks times in a search: a scan can fit a place elsewhere better than the robot's, and
// the search must end). Places closer than kSamePlaceXy (m) and kSamePlacePhi (rad) to the settled
// one are taken for it: a settled cluster spreads over up to recovery_start_std, and a climb
// ends up to its first step away from the peak it climbs.
constexpr int kSettleChecks = 3;
constexpr double kSamePlaceXy = 1.0;
constexpr double kSamePlacePhi = 0.3;

// A remembered start pose (StartPose::kRemembered) is checked the same way on its first
// kStartPoseChecks scans, and refused when at least kStartPoseRefusals of them fit a place
// elsewhere better: one scan can fit another place a little better than the robot's (alike rows),
// a robot carried elsewhere does so scan after scan.
constexpr int kStartPoseChecks = 3;
constexpr int kStartPoseRefusals = 2;

// The sigma (m) of the climb's levels. Capped, the candidates are `thinning` times fewer than
// global_candidates_per_bin asks, and their spacing in position and heading grows by its cube
// root; so does the first level's sigma, from sigma_hit (where the candidates are as dense as
// asked, the fine weight alone). It halves at each level, never below sigma_hit.
inline std::vector<double> levelSigmas(double thinning, double sigma_hit) {
  std::vector<double> sigmas(kLevels);
  double sigma = sigma_hit * std::cbrt(std::max(1.0, thinning));
  for (int level = 0; level < kLevels; ++level, sigma *= 0.5) sigmas[level] = std::max(sigma, sigma_hit);
  return sigmas;
}

// One scan's beams prepared for each level of the climb (levelSigmas): sigma_hit's, and one set
// for each coarser sigma.
class LevelBeams {
 public:
  LevelBeams(const LikelihoodField& field, const ScanBeams& beams, double thinning) {
    const double sigma_hit = field.params().sigma_hit;
    prepared_.push_back(field.prepare(beams));
    std::vector<double> sigmas = levelSigmas(thinning, sigma_hit);
    for (int level = 0; level < kLevels; ++level) {
      if (sigmas[level] == sigma_hit) index_[level] = 0;
      else if (level > 0 && sigmas[level] == sigmas[level - 1]) index_[level] = index_[level - 1];
      else index_[level] = static_cast<int>(prepared_.size()), prepared_.push_back(field.prepare(beams, sigmas[level]));
    }
  }
  const PreparedBeams& fine() const { return prepared_[0]; }
  const PreparedBeams& level(int level) const { return prepared_[index_[level]]; }
  // Whether `level` weighs as the one before it (then a weight carries over).
  bool asBefore(int level) const { return level > 0 && index_[level] == index_[level - 1]; }

 private:
  std::vector<PreparedBeams> prepared_;
  int index_[kLevels] = {};
};

// A scan's reach (m): the sum of its valid beams' ranges.
inline double reach(const ScanBeams& beams) {
  return std::accumulate(beams.range.begin(), beams.range.end(), 0.0);
}

// Indices of the k heaviest of `w` (k <= w.size()), ties to the lower index: the same on every
// run.
inline std::vector<size_t> heaviest(const std::vector<double>& w, size_t k) {
  std::vector<size_t> order(w.size());
  std::iota(order.begin(), order.end(), size_t{0});
  const auto heavier = [&](size_t a, size_t b) { return w[a] > w[b] || (w[a] == w[b] && a < b); };
  std::nth_element(order.begin(), order.begin() + k, order.end(), heavier);
  order.resize(k);
  std::sort(order.begin(), order.end());
  return order;
}

// Coordinate ascent of `pose` on the scan's weight, starting from `weight` (its weight on
// level 0): at each level the best of the six moves by +-step along x, y and heading while one
// is heavier, then the steps halve and the next level's beams (levelSigmas) weigh. `allowed(x, y)`
// says where a pose may go (free space). Returns the weight reached on the last level's beams.
template <class Allowed>
double climb(const LikelihoodField& field, const LevelBeams& levels, mrpt::math::TPose2D& pose, double weight,
             double step_xy, double step_phi, const Allowed& allowed) {
  for (int level = 0; level < kLevels; ++level, step_xy *= 0.5, step_phi *= 0.5) {
    const PreparedBeams& beams = levels.level(level);
    if (level > 0 && !levels.asBefore(level)) weight = field.weight(pose, beams);
    for (int step = 0; step < kStepsPerLevel; ++step) {
      const mrpt::math::TPose2D moves[6] = {
          {pose.x + step_xy, pose.y, pose.phi}, {pose.x - step_xy, pose.y, pose.phi},
          {pose.x, pose.y + step_xy, pose.phi}, {pose.x, pose.y - step_xy, pose.phi},
          {pose.x, pose.y, pose.phi + step_phi}, {pose.x, pose.y, pose.phi - step_phi}};
      int best = -1;
      for (int m = 0; m < 6; ++m) {
        if (!allowed(moves[m].x, moves[m].y)) continue;
        const double w = field.weight(moves[m], beams);
        if (w > weight) weight = w, best = m;
      }
      if (best < 0) break;
      pose = moves[best];
    }
  }
  return weight;
}

}  // namespace canopy_mcl::global_search
