// Monte Carlo localization on a canopy map, driven the way ROS amcl drives its filter.
//
// Per update, as composed steps (src/core), the alternatives chosen once at construction: one of
// amcl's motion models moves the particles (ours: MRPT 2.5.8's mmThrun is broken); the sensor
// model (laser_model_type: amcl's likelihood field, or MRPT's as the reference) weighs them; the
// weights are normalised; and every resample_interval updates the resampler (kld_resampler:
// amcl's KLD resampling after the weighting, or MRPT's KLD step before it, the reference) draws
// a new set. The particles live in MRPT's filter (CMonteCarloLocalization2D), whose own update
// step (CParticleFilter::executeOn, pfStandardProposal, with a zero-noise action so that MRPT adds
// nothing to our motion) runs the reference paths. amcl's recovery (random particles
// while the weights' fast average falls below the slow one) is mixed into the resampling, with
// four changes from amcl, each because amcl's rule failed a test here (see LocalizerParams):
// the averages are of the per-beam likelihood (independent of the particle count and of how
// many beams see a canopy); they start once the filter has settled (recovery_start_std); they
// are not reset after an injection (amcl's reset stopped injection after the first, tiny one: a
// kidnapped robot stayed lost); and injection needs a drop of more than recovery_min_drop.
// Global localization draws particles uniformly over free cells with a bounded heading (the
// paper's change to amcl: +-0.087 rad); the first scan then seeds them from more candidates
// (global_candidates_per_bin), each climbed to the place it stands for, and until the filter
// first settles a scan that sees more canopy seeds half of them again (global_start.h).
//
// MRPT's filter draws from MRPT's global random generator: one Localizer per process (or
// thread-confined use) for reproducible runs; `seed` seeds it and ours (the motion model's PCG
// streams, one per block of particles, and one generator for resampling and random poses).
// `threads` parallelises the motion model and the weighing over those blocks: any count gives
// the same run.
#pragma once

#include <Eigen/Core>
#include <pcg_random.hpp>
#include <mrpt/math/TPose2D.h>

#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/kld_sampling.h"
#include "canopy_mcl/likelihood_field.h"
#include "canopy_mcl/localizer_params.h"
#include "canopy_mcl/motion_model.h"
#include "canopy_mcl/particle_clusters.h"
#include "canopy_mcl/recovery.h"

namespace canopy_mcl {

class FreeSpace;
class GlobalStart;
class MrptFilter;
class PoseEstimator;
class Resampler;
class SensorModel;
struct PriorWeights;

struct Scan {
  std::vector<float> ranges;         // m; NaN/inf/>= range_max are no return
  float angle_min = 0, angle_increment = 0, range_max = 0;
  float range_min = 0;               // m; readings below it are no return
  // The sensor's pose in the robot's frame (base_link -> the scan's frame, as amcl looks it up):
  // beam angles are in the sensor's frame, the particles are the robot's poses.
  mrpt::math::TPose2D mounting{0, 0, 0};
};

// A single hypothesis, for a robot's "trust the pose while converged": the heaviest cluster
// holds at least kConvergedWeight of the weight and its position std is at most
// kConvergedStd. A cluster is counted in `clusters` from kClusterMinWeight of the weight.
constexpr double kConvergedWeight = 0.9;
constexpr double kConvergedStd = 0.5;        // m, sqrt(var x + var y) of the heaviest cluster
constexpr double kClusterMinWeight = 0.05;

struct PoseEstimate {
  mrpt::math::TPose2D mean;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // x, y, yaw
  int particles = 0;
  double effective_sample_size = 0;  // particles' ESS (count, not fraction)
  double cluster_weight = 0;  // the heaviest cluster's share of the weight (1: one hypothesis)
  int clusters = 0;           // clusters holding at least kClusterMinWeight of the weight
  bool converged = false;     // see kConvergedWeight, kConvergedStd
};

struct UpdateReport {
  bool updated = false;      // motion (and, unless skipped, measurement) applied
  bool resampled = false;
  // amcl's publication rule: a new estimate is due after an update that resampled, and after the
  // first update following a start (global localization, restart, initial pose: amcl's
  // force_publication). Also after a motion-only update (scan_skipped: the vehicle hidden), which
  // never resamples here, while amcl would have weighed, resampled and published on its cadence:
  // a hidden stretch of an orchard row is 10 s or more. Between them the last estimate holds,
  // composed with the odometry. The estimate clusters every particle, a lost filter's costliest
  // step, so callers that publish (the nodelet, the offline runner) call estimate() only when
  // this is set.
  bool publish = false;
  bool seeded = false;       // the global search drew particles from this scan (its start or a reseed)
  bool start_pose_refused = false;  // a remembered start pose that this scan fits worse than a
                                    // place elsewhere: a global search started from the scan
  bool scan_skipped = false; // every beam invalid (vehicle hidden): motion update only
  int valid_beams = 0;       // beams the laser model used
  int skipped_beams = 0;     // valid beams left out by beam skipping (do_beamskip)
  int random_particles = 0;  // recovery particles added before this update's resampling
  double w_slow = 0, w_fast = 0;  // recovery's running likelihood averages after the update
  double fit = 0;            // this update's expected per-beam fit under the prior weights
  double seconds = 0;        // time spent in the update
};

// What a start pose is: given by a person (initialpose: kept whatever the scans say, as amcl
// does), or remembered (initial_pose_* parameters, perhaps saved by an earlier run of a robot
// that has moved since): the first scans check a remembered pose, and where a place elsewhere
// fits those scans better, a global search starts instead.
enum class StartPose { kGiven, kRemembered };

class Localizer {
 public:
  // Throws std::invalid_argument on bad parameters or a map without free cells or outlines.
  Localizer(const CanopyMap& map, const LocalizerParams& params = {});
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  // Kidnapped-robot start: particles uniform over free cells, heading in the configured range.
  void globalLocalization();
  // A new run on the same map, as if constructed with this seed (global localization, no
  // odometry reference), without rebuilding the likelihood field and free-cell list.
  void restart(uint64_t seed);
  // Particles drawn around a pose (initialpose, or a remembered one: StartPose). Throws
  // std::invalid_argument for a pose outside the map or a covariance that is not finite and
  // positive semi-definite; the state is kept. A spread wider than the map (position std above
  // its half-diagonal, heading std above pi) is narrowed to it: returns whether it was.
  bool setPose(const mrpt::math::TPose2D& mean, const Eigen::Matrix3d& covariance,
               StartPose kind = StartPose::kGiven);

  // One odometry pose (odom frame) and the scan taken there. The filter updates when the
  // odometry moved more than update_min_d / update_min_a since the last update (or `force`,
  // amcl's request_nomotion_update). Throws std::invalid_argument on NaN/inf odometry or an
  // empty scan, keeping the state.
  UpdateReport update(const mrpt::math::TPose2D& odom, const Scan& scan, bool force = false);
  // Whether update() at this odometry would update the filter (amcl's update policy), so that
  // callers can skip producing a scan that would be ignored.
  bool wouldUpdate(const mrpt::math::TPose2D& odom) const;

  // Forget the odometry reference (a bag looped, odometry restarted): the next update only sets
  // it. The particles are kept.
  void resetOdometry() { have_odom_ = false; }

  // The mean of the heaviest dense core of particles (particle_clusters.h), with the covariance
  // (about that mean) and the weight share of the amcl cluster around it. Once converged, that
  // cluster without its lightest fringe bins; during a global search the place where the
  // particles gather, where amcl's clusters sprawl over half the map. particles and effective_sample_size are of
  // the whole set.
  PoseEstimate estimate() const;
  std::vector<mrpt::math::TPose2D> particles() const;
  // The particles' weights, normalised to sum 1, in the order of particles().
  std::vector<double> weights() const;
  int skippedScans() const { return skipped_scans_; }
  int updates() const { return updates_; }
  const LocalizerParams& params() const { return params_; }

 private:
  // The update's steps, in order. checkInputs: throws on bad odometry or a bad scan, before any change.
  static void checkInputs(const mrpt::math::TPose2D& odom, const Scan& scan);
  // move: amcl's motion model (the first odometry only sets the reference).
  void move(const mrpt::math::TPose2D& odom);
  // usedBeams: the scan's beams the laser model uses (laser_max_beams, the ranges), after a remembered start pose's
  // check, with the prior weights taken and beam skipping applied.
  ScanBeams usedBeams(const Scan& scan, UpdateReport& report);
  // seed: the global start's step, when this scan seeds it, keeping `kept` particles (GlobalStart).
  void seed(const ScanBeams& beams, size_t kept, UpdateReport& report);
  // measure: weighting, normalisation, the search's end, recovery's averages, resampling (Resampler).
  void measure(const Scan& scan, const ScanBeams& beams, UpdateReport& report);

  // The search's particles: `kept` drawn by weight from the current set (0 at the start; half when a scan sees
  // more canopy), the rest seeded poses; returns the candidates' fit.
  double seedFromScan(const ScanBeams& beams, size_t kept);
  // Recovery's start once the filter settles; a seeded search that settled where a fresh search of the scan finds a
  // better place (GlobalStart::betterPlaceElsewhere) is seeded again instead.
  void endSearchIfSettled(const ScanBeams& beams, UpdateReport& report);
  // A remembered start pose's check at this scan: whether it was refused, a global search then waiting for it.
  bool refuseStartPose(const ScanBeams& beams);
  // The resampling's share of random draws: recovery's, and until the filter first settles at least
  // search_random_share.
  double randomShare() const;
  // The spread that says the filter has settled (recovery's start rule), m.
  double settledSpread() const;

  LocalizerParams params_;
  std::unique_ptr<LikelihoodField> field_;
  std::unique_ptr<FreeSpace> free_space_;
  // The update's units, the alternatives chosen here once (laser_model, resampler).
  std::unique_ptr<MrptFilter> filter_;         // the particles, in MRPT's filter (its update step: the reference)
  std::unique_ptr<SensorModel> sensor_;
  std::unique_ptr<Resampler> resampler_;       // with recovery's random particles
  std::unique_ptr<GlobalStart> global_start_;  // the scan-seeded global search
  std::unique_ptr<PoseEstimator> estimator_;
  MotionModel motion_;
  Recovery recovery_{params_};
  std::unique_ptr<PriorWeights> prior_;  // the weights this scan updates (linear, the largest 1)
  bool publish_pending_ = true;      // the first update after a start publishes (UpdateReport::publish)
  bool have_odom_ = false;
  mrpt::math::TPose2D last_odom_;
  int updates_ = 0, skipped_scans_ = 0;
  // Draws made in order: resampling, random poses. PCG: a lost filter draws ~40000 numbers per
  // resampling, and a Mersenne Twister's state refills were a tenth of its random poses' cost.
  pcg64 rng_;
  std::vector<pcg64> motion_rngs_;    // the motion model's, one per particle block (stream = block)
};

}  // namespace canopy_mcl
