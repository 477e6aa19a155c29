// Monte Carlo localization on a canopy map: MRPT's particle filter (CMonteCarloLocalization2D
// with CParticleFilter, KLD adaptive sample size) driven the way ROS amcl drives its own.
//
// Per update: one of amcl's motion models moves the particles (ours: MRPT 2.5.8's mmThrun is
// broken), then MRPT's filter weights them with the selected laser model and, every
// resample_interval updates, resamples with KLD sampling (pfStandardProposal, multinomial, with a
// zero-noise action so that MRPT adds nothing to our motion). amcl's recovery (random particles
// while the weights' fast average falls below the slow one) is mixed into the resampling, with
// four changes from amcl, each because amcl's rule failed a test here (see LocalizerParams):
// the averages are of the per-beam likelihood (independent of the particle count and of how
// many beams see a canopy); they start once the filter has settled (recovery_start_std); they
// are not reset after an injection (amcl's reset stopped injection after the first, tiny one: a
// kidnapped robot stayed lost); and injection needs a drop of more than recovery_min_drop.
// Global localization draws particles uniformly over free cells with a bounded heading (the
// paper's change to amcl: +-0.087 rad); the first scan then seeds them from more candidates
// (global_candidates_per_bin), each climbed to the place it stands for, and until the filter
// first settles a scan that sees more canopy seeds half of them again (global_search.h).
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

namespace global_search {
class LevelBeams;
}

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
  struct Filter;
  // The update's steps. move: amcl's motion model (the first odometry only sets the reference).
  void move(const mrpt::math::TPose2D& odom);
  // weigh: MRPT's filter weights the particles with our laser model (with MRPT's KLD step it
  // resamples first); returns the fit for recovery.
  double weigh(const Scan& scan, const ScanBeams& beams, bool mrpt_kld);
  // The scan-seeded global start (global_candidates_per_bin): candidates weighed with the scan,
  // the `places` heaviest climbed to the place each stands for; their mean per-beam fit into
  // `fit` when given.
  std::vector<mrpt::math::TPose2D> climbedPlaces(const ScanBeams& beams, size_t places, double* fit);
  // global_search::climb in free space with the KLD bins' steps; returns the weight reached.
  double climb(const global_search::LevelBeams& levels, mrpt::math::TPose2D& pose, double weight) const;
  // `count` poses around the climbed places (into `out`); returns the candidates' fit.
  double seededPoses(const ScanBeams& beams, size_t count, std::vector<mrpt::math::TPose2D>& out);
  // Recovery's start once the filter settles; a seeded search that settled where a fresh search
  // of the scan finds a better place (betterPlaceElsewhere) is seeded again instead.
  void endSearchIfSettled(const ScanBeams& beams, UpdateReport& report);
  bool betterPlaceElsewhere(const ScanBeams& beams);
  // A remembered start pose's check at one of its first scans (StartPose::kRemembered,
  // global_search::kStartPoseChecks); returns whether it was refused, the global search then
  // waiting for this scan.
  bool refuseStartPose(const ScanBeams& beams);
  // The search's particles: `kept` drawn by weight from the current set (0 at the start; half
  // when a scan sees more canopy), the rest seeded poses.
  double seedFromScan(const ScanBeams& beams, size_t kept);
  bool isFree(double x, double y) const;  // a map point on a free cell
  bool freeCell(uint64_t k) const { return free_bits_[k / 64] >> (k % 64) & 1; }  // row-major index
  double globalCandidatesWanted() const;  // global_candidates_per_bin's count, before the caps
  size_t globalCandidates() const;
  double thinning() const;  // wanted / drawn candidates: > 1 when capped
  // amcl's beam skipping (LikelihoodFieldParams::do_beamskip): removes from `beams` those that
  // too little of the particles' weight agrees with; returns how many.
  int skipBeams(ScanBeams& beams) const;
  // Recovery's random particles (MRPT's KLD step) or draws (ours), w_diff of them.
  int addRecoveryParticles(double w_diff);
  int resampleKld(double w_diff);
  // amcl's test for selective resampling: the effective sample size below half the particles.
  bool weightsDegenerate() const;
  // The spread that says the filter has settled (recovery's start rule), m.
  double settledSpread() const;
  // The whole set's position standard deviation, sqrt(var x + var y), m.
  double positionSpread() const;
  // Weighted mean and covariance of the given particles (all when `members` is null); `w` the
  // linear weights (largest 1).
  PoseEstimate moments(const std::vector<double>& w, const std::vector<size_t>* members) const;
  // Their weighted mean alone (moments' own), and their summed weight into `total`.
  mrpt::math::TPose2D weightedMean(const std::vector<double>& w, const std::vector<size_t>* members,
                                   double& total) const;
  // A pose uniform over the free cells, heading within the initial heading's range, from `rng`
  // (rng_ or a FreeCellDraws over it: the same draws).
  template <class Rng>
  mrpt::math::TPose2D randomFreePose(Rng& rng) const;
  mrpt::math::TPose2D randomFreePose() { return randomFreePose(rng_); }
  class FreeCellDraws;

  LocalizerParams params_;
  std::unique_ptr<Filter> filter_;
  std::unique_ptr<LikelihoodField> field_;
  MotionModel motion_;
  std::vector<uint64_t> free_bits_;  // one bit per cell, row-major (y up): 1 = free
  size_t free_cells_ = 0;
  bool seed_pending_ = false;        // global localization waits for its first scan
  bool publish_pending_ = true;      // the first update after a start publishes (UpdateReport::publish)
  bool searching_ = false;           // a seeded global search, until the filter first settles
  bool check_start_pose_ = false;    // a remembered start pose, until its scans have checked it
  int start_pose_checks_ = 0, start_pose_contradictions_ = 0;  // its checks, and those that refused it
  double seeded_reach_ = 0;          // reach (m) of the scan the search was last seeded from
  int settle_checks_ = 0;            // betterPlaceElsewhere's checks in this search
  CanopyMap map_info_;               // size, resolution, origin (image dropped)
  bool have_odom_ = false;
  mrpt::math::TPose2D last_odom_;
  int updates_ = 0, skipped_scans_ = 0;
  Recovery recovery_{params_};
  struct ResampleScratch {  // kept between updates: no allocation per update
    std::vector<double> weights, prior;
    double prior_total = 0;  // the sum of `prior`
    AliasSampler sampler;
    KldBins bins;
    std::vector<mrpt::math::TPose2D> drawn;
  } resample_;
  struct EstimateScratch {  // estimate()'s and positionSpread()'s, kept to avoid allocations
    explicit EstimateScratch(const LocalizerParams& p) : clusterer(p.kld_bin_xy, p.kld_bin_phi) {}
    ParticleClusterer clusterer;
    std::vector<mrpt::math::TPose2D> poses;
    std::vector<double> weights;
    std::vector<size_t> members, core_members;  // of the estimate's cluster and core
  };
  mutable std::unique_ptr<EstimateScratch> estimate_;
  // Draws made in order: resampling, random poses. PCG: a lost filter draws ~40000 numbers per
  // resampling, and a Mersenne Twister's state refills were a tenth of its random poses' cost.
  pcg64 rng_;
  std::vector<pcg64> motion_rngs_;    // the motion model's, one per particle block (stream = block)
};

}  // namespace canopy_mcl
