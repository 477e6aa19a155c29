#include "canopy_mcl/localizer.h"

#include "canopy_mcl/float_math.h"
#include "global_search.h"
#include "particle_blocks.h"

#include <Eigen/Cholesky>
#include <mrpt/bayes/CParticleFilter.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/poses/CPose2D.h>
#include <mrpt/poses/CPose3D.h>
#include <mrpt/math/wrap2pi.h>
#include <mrpt/random.h>
#include <mrpt/slam/CMonteCarloLocalization2D.h>

#include <array>
#include <chrono>
#include <algorithm>
#include <type_traits>
#include <cmath>
#include <stdexcept>
#include <string>

namespace canopy_mcl {

using mrpt::math::TPose2D;

// MRPT's filter with the measurement model swapped for ours (the override is honoured by every
// algorithm MRPT implements for this class).
struct Localizer::Filter : public mrpt::slam::CMonteCarloLocalization2D {
  const LikelihoodField* field = nullptr;
  const ScanBeams* beams = nullptr;
  PreparedBeams prepared;  // the beams of the scan being weighed, for field->weight
  bool use_mrpt_model = false;
  // The hook's second output, for recovery: each particle's per-beam fit (Localizer::weigh).
  mutable std::vector<double> fit;
  mrpt::maps::COccupancyGridMap2D::Ptr grid;
  mrpt::bayes::CParticleFilter pf;
  mrpt::obs::CActionCollection zero_action;

  Filter() : mrpt::slam::CMonteCarloLocalization2D(1) {}

  double PF_SLAM_computeObservationLikelihoodForParticle(
      const mrpt::bayes::CParticleFilter::TParticleFilterOptions& o, size_t i,
      const mrpt::obs::CSensoryFrame& sf, const mrpt::poses::CPose3D& x) const override {
    if (use_mrpt_model) {
      const double log_l =
          mrpt::slam::CMonteCarloLocalization2D::PF_SLAM_computeObservationLikelihoodForParticle(o, i, sf, x);
      // scale-free per-beam likelihood for the recovery averages
      if (i < fit.size()) fit[i] = std::exp(log_l / std::max(1, beams->size()));
      return log_l;
    }
    double particle_fit;
    const double log_l = logLikelihood(TPose2D(x.x(), x.y(), x.yaw()), particle_fit);
    if (i < fit.size()) fit[i] = particle_fit;
    return log_l;
  }

  // Our laser model's log-likelihood at `pose`, and its fit for recovery.
  double logLikelihood(const TPose2D& pose, double& particle_fit) const {
    const double p = field->weight(pose, prepared);
    // Recovery compares fit quality, so it records the mean per-beam term: a robot that sees few
    // canopies (a headland) fits as well as one that sees many, while a kidnapped one fits badly.
    particle_fit = (p - 1.0) / std::max(1, beams->size());
    return logPositive(static_cast<float>(p));  // p has a float's precision (a float sum)
  }
};

namespace {

// The one weight normalisation: linear weights exp(log_w - max log_w) (the largest is 1), into
// `w`, on `threads` threads; returns their sum (block by block, particle_blocks.h).
template <class Particles>
double linearWeights(const Particles& ps, std::vector<double>& w, int threads = 1) {
  const size_t blocks = particleBlocks(ps.size());
  std::vector<double> block(blocks), block_min(blocks);  // per block: the log weights' range, then the sum
  forEachBlock(ps.size(), threads, [&](size_t b, size_t begin, size_t end) {
    double m = -INFINITY, lo = INFINITY;
    for (auto it = ps.begin() + begin, stop = ps.begin() + end; it != stop; ++it)
      m = std::max(m, it->log_w), lo = std::min(lo, it->log_w);
    block[b] = m, block_min[b] = lo;
  });
  double max_log = -INFINITY, min_log = INFINITY;
  for (size_t b = 0; b < blocks; ++b) max_log = std::max(max_log, block[b]), min_log = std::min(min_log, block_min[b]);
  w.resize(ps.size());
  if (min_log == max_log && std::isfinite(max_log)) {
    // All equal (a resampled set, which the estimate and the next update's prior read): every
    // weight exp(0) = 1 exactly, and n ones sum to n exactly in any order, so no expf pass.
    std::fill(w.begin(), w.end(), 1.0);
    return static_cast<double>(ps.size());
  }
  forEachBlock(ps.size(), threads, [&](size_t b, size_t begin, size_t end) {
    auto it = ps.begin() + begin;
    double sum = 0;
    for (size_t i = begin; i < end; ++i, ++it) {
      // expf: a weight needs no more than a float's 7 digits, and it is faster than exp; below
      // e^-104 it is 0 (and its underflow path is slow)
      const double d = it->log_w - max_log;
      w[i] = d < -104 ? 0.0 : std::exp(static_cast<float>(d));
      sum += w[i];
    }
    block[b] = sum;
  });
  double total = 0;  // block by block: the same sum on any number of threads
  for (size_t b = 0; b < blocks; ++b) total += block[b];
  return total;
}

// MRPT's global generator as new from `seed`. randomize(seed) alone keeps the spare value its
// std::normal_distribution caches: MRPT's KLD step draws one Gaussian per particle (from the
// zero-noise action), so after a run with an odd count the next run's uniform draws shifted by
// one and a seeded run depended on the run before it in the process.
void seedMrptGenerator(uint64_t seed) {
  mrpt::random::getRandomGenerator() = mrpt::random::CRandomGenerator(static_cast<uint32_t>(seed));
}

mrpt::maps::COccupancyGridMap2D::Ptr toGrid(const CanopyMap& map) {
  auto grid = mrpt::maps::COccupancyGridMap2D::Create();
  const double w = map.width() * map.resolution, h = map.height() * map.resolution;
  grid->setSize(map.origin_x, map.origin_x + w, map.origin_y, map.origin_y + h,
                map.resolution, 1.0f);
  const int nx = std::min<int>(grid->getSizeX(), map.width());
  const int ny = std::min<int>(grid->getSizeY(), map.height());
  for (int row = 0; row < ny; ++row) {
    const uint8_t* p = map.image.ptr<uint8_t>(map.height() - 1 - row);
    for (int col = 0; col < nx; ++col)
      if (p[col] != kMapFree) grid->setCell(col, row, p[col] == kMapOutline ? 0.0f : 0.5f);
  }
  return grid;
}

}  // namespace

Localizer::Localizer(const CanopyMap& map, const LocalizerParams& params)
    : params_(params), motion_((validate(params), params.odom)), rng_(params.seed) {
  if (!std::isfinite(map.origin_x) || !std::isfinite(map.origin_y) || !std::isfinite(map.origin_yaw) ||
      !(map.resolution > 0) || !std::isfinite(map.resolution))
    throw std::invalid_argument("the map's origin and resolution must be finite (and the resolution positive)");
  field_ = std::make_unique<LikelihoodField>(map, params_.laser);  // throws without outlines
  estimate_ = std::make_unique<EstimateScratch>(params_);
  const size_t cells = static_cast<size_t>(map.width()) * map.height();
  free_bits_.assign((cells + 63) / 64, 0);
  size_t& free_cells = free_cells_;
  for (int row = 0; row < map.height(); ++row) {
    const uint8_t* p = map.image.ptr<uint8_t>(map.height() - 1 - row);
    for (int col = 0; col < map.width(); ++col)
      if (p[col] == kMapFree) {
        const size_t k = static_cast<size_t>(row) * map.width() + col;
        free_bits_[k / 64] |= uint64_t{1} << (k % 64);
        ++free_cells;
      }
  }
  if (free_cells == 0)
    throw std::invalid_argument("Localizer: the map has no free cell: nowhere for the robot");
  map_info_.resolution = map.resolution;
  map_info_.origin_x = map.origin_x;
  map_info_.origin_y = map.origin_y;
  map_info_.image = cv::Mat(map.height(), map.width(), CV_8UC1, cv::Scalar(0));  // size only

  seedMrptGenerator(params_.seed);
  filter_ = std::make_unique<Filter>();
  Filter& f = *filter_;
  f.grid = toGrid(map);
  f.field = field_.get();
  f.use_mrpt_model = params_.laser_model == LaserModel::kMrptLikelihoodField;
  f.options.metricMap = f.grid;
  auto& lo = f.grid->likelihoodOptions;
  lo.likelihoodMethod = mrpt::maps::COccupancyGridMap2D::lmLikelihoodField_Thrun;
  lo.LF_stdHit = static_cast<float>(params_.laser.sigma_hit);
  lo.LF_zHit = static_cast<float>(params_.laser.z_hit);
  lo.LF_zRandom = static_cast<float>(params_.laser.z_rand);
  lo.LF_maxCorrsDistance = static_cast<float>(params_.laser.max_dist);
  auto& kld = f.options.KLD_params;
  kld.KLD_binSize_XY = params_.kld_bin_xy;
  kld.KLD_binSize_PHI = params_.kld_bin_phi;
  kld.KLD_epsilon = params_.kld_err;
  // amcl uses kld_z as the standard normal quantile z itself (0.99 -> z = 0.99); MRPT takes the
  // tail probability delta of chi2inv(1 - delta): the same z is delta = 1 - Phi(kld_z).
  kld.KLD_delta = 0.5 * std::erfc(params_.kld_z / std::sqrt(2.0));
  kld.KLD_minSampleSize = params_.min_particles;
  kld.KLD_maxSampleSize = params_.max_particles;
  f.pf.m_options.PF_algorithm = mrpt::bayes::CParticleFilter::pfStandardProposal;
  f.pf.m_options.adaptiveSampleSize = true;
  f.pf.m_options.resamplingMethod = mrpt::bayes::CParticleFilter::prMultinomial;
  // A zero increment with zero noise: MRPT resamples (KLD) and adds nothing to our motion.
  mrpt::obs::CActionRobotMovement2D::TMotionModelOptions none;
  none.modelSelection = mrpt::obs::CActionRobotMovement2D::mmGaussian;
  none.gaussianModel = {0, 0, 0, 0, 0, 0};
  mrpt::obs::CActionRobotMovement2D zero;
  zero.computeFromOdometry(mrpt::poses::CPose2D(0, 0, 0), none);
  f.zero_action.insert(zero);
  globalLocalization();
}

// rng_'s draws, with the free-cell bitmap's word that each draw kAhead draws later would test
// prefetched: a lost filter's random poses each test a cell anywhere on the map, a cache miss
// that would otherwise be most of randomFreePose's time. A copy of the engine runs kAhead
// draws ahead of it; every draw, whatever uses it (a random pose, a resampling draw, a coin
// toss), steps both, so the draws themselves are rng_'s, unchanged.
class Localizer::FreeCellDraws {
 public:
  using result_type = pcg64::result_type;
  static constexpr result_type min() { return pcg64::min(); }
  static constexpr result_type max() { return pcg64::max(); }

  explicit FreeCellDraws(Localizer& l)
      : rng_(l.rng_), ahead_(l.rng_), bits_(l.free_bits_.data()),
        cells_(static_cast<uint64_t>(l.map_info_.width()) * l.map_info_.height()) {
    for (int i = 0; i < kAhead; ++i) prefetch(ahead_());
  }
  result_type operator()() {
    prefetch(ahead_());
    return rng_();
  }

 private:
  static constexpr int kAhead = 16;  // about 5 random poses (3-4 draws each)
  void prefetch(uint64_t draw) const {
    __builtin_prefetch(bits_ + static_cast<uint64_t>((static_cast<unsigned __int128>(draw) * cells_) >> 64) / 64);
  }
  pcg64& rng_;
  pcg64 ahead_;
  const uint64_t* bits_;
  uint64_t cells_;
};

Localizer::~Localizer() = default;

void Localizer::globalLocalization() {
  // Uniform over the free cells, as MRPT's resetUniformFreeSpace but from the free-cell bitmap
  // kept for recovery particles (the same distribution, without MRPT's scan of every cell).
  auto& ps = filter_->m_particles;
  ps.resize(params_.max_particles);
  FreeCellDraws draws(*this);
  for (auto& p : ps) p.d = randomFreePose(draws), p.log_w = 0;
  recovery_.reset();
  updates_ = 0;
  seed_pending_ = params_.global_candidates_per_bin > 0;
  searching_ = seed_pending_;
  seeded_reach_ = 0;
  settle_checks_ = 0;
  check_start_pose_ = false;
  publish_pending_ = true;
}

double Localizer::thinning() const { return globalCandidatesWanted() / static_cast<double>(globalCandidates()); }

double Localizer::globalCandidatesWanted() const {
  const double res = map_info_.resolution, bin = params_.kld_bin_xy;
  const double heading_bins =
      std::max(1.0, (params_.initial_heading_max - params_.initial_heading_min) / params_.kld_bin_phi);
  return params_.global_candidates_per_bin * free_cells_ * res * res / (bin * bin) * heading_bins;
}

size_t Localizer::globalCandidates() const {
  const double most = static_cast<double>(kMaxGlobalCandidatesFactor) * params_.max_particles;
  return static_cast<size_t>(
      std::clamp(std::ceil(globalCandidatesWanted()), static_cast<double>(params_.max_particles), most));
}

// The global start's importance sampling: the scan's likelihood is the proposal's weight, so
// the particles start where the scan fits, and a pose near the truth is among the candidates even
// when max_particles uniform poses would leave none within the likelihood's reach (amcl's
// full-heading failure). The heaviest candidates are climbed to the place each stands for
// (global_search.h).
std::vector<TPose2D> Localizer::climbedPlaces(const ScanBeams& beams, size_t places, double* fit) {
  const size_t n = globalCandidates();
  const global_search::LevelBeams levels(*field_, beams, thinning());
  const bool coarse = &levels.level(0) != &levels.fine();  // capped: level 0 wider than sigma_hit
  std::vector<TPose2D> candidates(n);
  std::vector<double> w(n);
  double fit_sum = 0;
  FreeCellDraws draws(*this);
  for (size_t i = 0; i < n; ++i) {
    candidates[i] = randomFreePose(draws);
    w[i] = field_->weight(candidates[i], levels.level(0));
    if (fit) fit_sum += (coarse ? field_->weight(candidates[i], levels.fine()) : w[i]) - 1.0;  // sigma_hit's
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

double Localizer::climb(const global_search::LevelBeams& levels, TPose2D& pose, double weight) const {
  const double step_xy = 0.5 * params_.kld_bin_xy, step_phi = 0.5 * params_.kld_bin_phi;
  const auto on_free = [this](double x, double y) { return isFree(x, y); };
  return global_search::climb(*field_, levels, pose, weight, step_xy, step_phi, on_free);
}

// The climbed places share the particles equally: the places then compete on the next scans.
double Localizer::seededPoses(const ScanBeams& beams, size_t count, std::vector<TPose2D>& out) {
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

// The search ends when the filter first settles (recovery's averages start), unless a thinned
// search settled elsewhere than the best place the scan has: then half the particles are seeded
// from this scan and the search goes on.
void Localizer::endSearchIfSettled(const ScanBeams& beams, UpdateReport& report) {
  const double spread = settledSpread();
  const bool settled = spread < params_.recovery_start_std;
  if (settled && searching_ && thinning() > 1 && settle_checks_ < global_search::kSettleChecks) {
    ++settle_checks_;
    if (betterPlaceElsewhere(beams)) {
      seedFromScan(beams, params_.max_particles / 2);
      report.resampled = report.seeded = true;
      updates_ = 0;
      return;
    }
  }
  recovery_.startIfSettled(spread);
}

// A thinned search can settle on a place next to a row like the robot's: the scan fits there
// nearly as well, and the place nearer the truth was never among the climbed candidates. When
// it first settles, a fresh search of this scan asks whether a place elsewhere fits better than
// the settled one, each climbed to its best fit on sigma_hit's weight.
// The settle check's question, asked of a remembered pose: a robot switched off and carried
// elsewhere, or parameters left on the server by an earlier launch, leave a pose the filter
// would otherwise hold on to (its recovery starts only once it settles, and it settles there).
bool Localizer::refuseStartPose(const ScanBeams& beams) {
  ++start_pose_checks_;
  start_pose_contradictions_ += betterPlaceElsewhere(beams);
  if (start_pose_contradictions_ >= global_search::kStartPoseRefusals) {
    globalLocalization();
    return true;
  }
  const int left = global_search::kStartPoseChecks - start_pose_checks_;
  if (start_pose_contradictions_ + left < global_search::kStartPoseRefusals) check_start_pose_ = false;  // kept
  return false;
}

bool Localizer::betterPlaceElsewhere(const ScanBeams& beams) {
  const global_search::LevelBeams fine(*field_, beams, 1.0);
  TPose2D settled = estimate().mean;
  const double settled_fit = climb(fine, settled, field_->weight(settled, fine.fine()));
  for (TPose2D place : climbedPlaces(beams, params_.max_particles / global_search::kParticlesPerPlace, nullptr)) {
    const bool same = std::hypot(place.x - settled.x, place.y - settled.y) < global_search::kSamePlaceXy &&
                      std::abs(angleDiff(place.phi, settled.phi)) < global_search::kSamePlacePhi;
    if (!same && field_->weight(place, fine.fine()) > settled_fit) return true;
  }
  return false;
}

double Localizer::seedFromScan(const ScanBeams& beams, size_t kept) {
  auto& ps = filter_->m_particles;
  std::vector<TPose2D> poses(kept), seeded;
  if (kept > 0) {  // drawn by weight before the seed's own draws
    linearWeights(ps, resample_.weights);
    resample_.sampler.build(resample_.weights);
    for (auto& k : poses) k = ps[resample_.sampler.draw(rng_)].d;
  }
  const double fit = seededPoses(beams, params_.max_particles - kept, seeded);
  poses.insert(poses.end(), seeded.begin(), seeded.end());
  ps.resize(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) ps[i].d = poses[i], ps[i].log_w = 0;
  return fit;
}

bool Localizer::isFree(double x, double y) const {
  const double res = map_info_.resolution;
  const double cx = std::floor((x - map_info_.origin_x) / res), cy = std::floor((y - map_info_.origin_y) / res);
  if (!(cx >= 0 && cy >= 0 && cx < map_info_.width() && cy < map_info_.height())) return false;
  return freeCell(static_cast<uint64_t>(cy) * map_info_.width() + static_cast<uint64_t>(cx));
}

void Localizer::restart(uint64_t seed) {
  params_.seed = seed;
  rng_.seed(seed);
  motion_rngs_.clear();
  seedMrptGenerator(seed);
  have_odom_ = false;
  skipped_scans_ = 0;
  globalLocalization();
}

bool Localizer::setPose(const TPose2D& mean, const Eigen::Matrix3d& given, StartPose kind) {
  const double x0 = map_info_.origin_x, y0 = map_info_.origin_y;
  const double x1 = x0 + map_info_.width() * map_info_.resolution;
  const double y1 = y0 + map_info_.height() * map_info_.resolution;
  if (!std::isfinite(mean.x) || !std::isfinite(mean.y) || !std::isfinite(mean.phi) ||
      mean.x < x0 || mean.x >= x1 || mean.y < y0 || mean.y >= y1)
    throw std::invalid_argument("initial pose (" + std::to_string(mean.x) + ", " +
                                std::to_string(mean.y) + ") is outside the map");
  if (!given.allFinite() || (given - given.transpose()).norm() > 1e-9 * (1 + given.norm()))
    throw std::invalid_argument("initial pose covariance must be finite and symmetric");
  // No wider than the map: particles spread past it would all be off the map
  const double widest = 0.5 * std::hypot(x1 - x0, y1 - y0);
  const double a = given(0, 0), b = given(0, 1), c = given(1, 1);  // the position block's largest eigenvalue
  const double position_std = std::sqrt(std::max(0.0, 0.5 * (a + c) + std::hypot(0.5 * (a - c), b)));
  const double heading_std = std::sqrt(std::max(0.0, given(2, 2)));
  const Eigen::Vector3d scale(position_std > widest ? widest / position_std : 1.0,
                              position_std > widest ? widest / position_std : 1.0,
                              heading_std > M_PI ? M_PI / heading_std : 1.0);
  const Eigen::Matrix3d cov = scale.asDiagonal() * given * scale.asDiagonal();
  Eigen::LDLT<Eigen::Matrix3d> ldlt(cov);
  if (ldlt.info() != Eigen::Success || (ldlt.vectorD().array() < -1e-12).any())
    throw std::invalid_argument("initial pose covariance must be positive semi-definite");
  const Eigen::Matrix3d l = ldlt.transpositionsP().transpose() * Eigen::Matrix3d(ldlt.matrixL()) *
                            ldlt.vectorD().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  std::normal_distribution<double> n01(0, 1);
  auto& ps = filter_->m_particles;
  ps.resize(params_.max_particles);
  for (auto& p : ps) {
    const Eigen::Vector3d z(n01(rng_), n01(rng_), n01(rng_));
    const Eigen::Vector3d d = l * z;
    p.d = TPose2D(mean.x + d.x(), mean.y + d.y(), angleDiff(mean.phi + d.z(), 0.0));
    p.log_w = 0;
  }
  recovery_.reset();
  seed_pending_ = searching_ = false;
  check_start_pose_ = kind == StartPose::kRemembered;
  start_pose_checks_ = start_pose_contradictions_ = 0;
  publish_pending_ = true;
  return scale.minCoeff() < 1.0;
}

template <class Rng>
TPose2D Localizer::randomFreePose(Rng& rng) const {
  // A cell uniform over the map by a multiply-shift of one 64-bit draw (uniform to 1e-12), kept
  // when the free-cell bitmap says free (uniform over the free cells; 1 / free fraction draws on
  // average). The bitmap is 1/32 of a list of free cells, so it stays in cache where a list
  // would cost a memory miss per pose, and a lost filter draws a full set of poses per
  // resampling. The position in the cell and the heading: 21-bit fields of a second draw.
  const uint64_t cells = static_cast<uint64_t>(map_info_.width()) * map_info_.height();
  uint64_t k;
  do k = static_cast<uint64_t>((static_cast<unsigned __int128>(rng()) * cells) >> 64);
  while (!freeCell(k));
  const uint64_t b = rng();
  constexpr double kUnit = 1.0 / (1 << 21);
  const double fx = ((b & 0x1FFFFF) + 0.5) * kUnit, fy = (((b >> 21) & 0x1FFFFF) + 0.5) * kUnit;
  const double fh = (((b >> 42) & 0x1FFFFF) + 0.5) * kUnit;
  const uint64_t w = map_info_.width();
  const double res = map_info_.resolution;
  return TPose2D(map_info_.origin_x + (k % w + fx) * res, map_info_.origin_y + (k / w + fy) * res,
                 params_.initial_heading_min + fh * (params_.initial_heading_max - params_.initial_heading_min));
}

// Recovery for MRPT's KLD step, which resamples before weighting: random particles whose share
// of the total weight is w_diff, so that the resampling picks them with that probability.
int Localizer::addRecoveryParticles(double w_diff) {
  if (w_diff <= 0) return 0;
  auto& ps = filter_->m_particles;
  double max_log = -INFINITY;
  for (const auto& p : ps) max_log = std::max(max_log, p.log_w);
  const double total = linearWeights(ps, resample_.weights);
  const size_t n = ps.size();
  const size_t m = std::max<size_t>(1, static_cast<size_t>(std::ceil(w_diff * n)));
  if (w_diff >= 1.0) ps.clear();
  const double share = w_diff >= 1.0 ? 0.0 : std::log(w_diff * total / ((1.0 - w_diff) * m)) + max_log;
  FreeCellDraws draws(*this);
  for (size_t i = 0; i < m; ++i) {
    ps.emplace_back();
    ps.back().d = randomFreePose(draws);
    ps.back().log_w = share;
  }
  return static_cast<int>(m);
}

// KLD resampling as amcl's pf_update_resample: multinomial draws from the weights, each replaced
// by a random free-space particle with probability w_diff (recovery), until the count reaches
// the KLD bound for the bins (x, y, heading) the draws occupy.
int Localizer::resampleKld(double w_diff) {
  auto& ps = filter_->m_particles;
  if (ps.empty()) return 0;
  linearWeights(ps, resample_.weights);
  resample_.sampler.build(resample_.weights);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const size_t min_n = params_.min_particles, max_n = params_.max_particles;
  KldBins& bins = resample_.bins;
  bins.reset(max_n);
  std::vector<TPose2D>& drawn = resample_.drawn;
  drawn.clear();
  size_t bound = max_n;
  int random = 0;
  // A lost filter's bound reaches max_n after a few hundred draws: the rest need no bins.
  const bool bound_only_grows = kldBoundGrowsWithBins(params_.kld_z);
  bool binning = true;
  FreeCellDraws draws(*this);
  while (drawn.size() < max_n) {
    if (w_diff > 0 && u01(draws) < w_diff) {
      drawn.push_back(randomFreePose(draws));
      ++random;
    } else {
      drawn.push_back(ps[resample_.sampler.draw(draws)].d);
    }
    const TPose2D& d = drawn.back();
    if (binning && bins.insert(d.x, d.y, d.phi, params_.kld_bin_xy, params_.kld_bin_phi)) {
      bound = kldParticleBound(bins.size(), params_.kld_err, params_.kld_z, max_n);
      binning = !(bound_only_grows && bins.size() >= 2 && bound >= max_n);
    }
    if (drawn.size() >= std::max(bound, min_n)) break;
  }
  // Into the particle deque in place: its blocks are reused when the count stays about the same.
  ps.resize(drawn.size());
  for (size_t i = 0; i < drawn.size(); ++i) ps[i].d = drawn[i], ps[i].log_w = 0;
  return random;
}

bool Localizer::wouldUpdate(const TPose2D& odom) const {
  if (!have_odom_) return true;
  return std::abs(odom.x - last_odom_.x) > params_.update_min_d ||
         std::abs(odom.y - last_odom_.y) > params_.update_min_d ||
         std::abs(angleDiff(odom.phi, last_odom_.phi)) > params_.update_min_a;
}

// amcl's update, as composed steps: motion, weighting (with recovery's fit), recovery's
// averages, resampling (every resample_interval updates, with recovery's random draws).
UpdateReport Localizer::update(const TPose2D& odom, const Scan& scan, bool force) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!std::isfinite(odom.x) || !std::isfinite(odom.y) || !std::isfinite(odom.phi))
    throw std::invalid_argument("odometry pose is not finite (NaN or inf): update ignored");
  if (scan.ranges.empty() || !std::isfinite(scan.angle_min) || !std::isfinite(scan.angle_increment) ||
      !(scan.range_max > 0))
    throw std::invalid_argument("scan is empty or its angles or range_max are not valid: update ignored");
  if (scan.angle_increment == 0 && scan.ranges.size() > 1)  // every beam in one direction
    throw std::invalid_argument("scan's angle_increment is 0 with " + std::to_string(scan.ranges.size()) +
                                " beams: update ignored");
  UpdateReport report;
  if (have_odom_ && !force && !wouldUpdate(odom)) return report;
  move(odom);
  report.updated = true;
  if (!std::isfinite(scan.mounting.x) || !std::isfinite(scan.mounting.y) || !std::isfinite(scan.mounting.phi))
    throw std::invalid_argument("the scan's mounting (base -> sensor) is not finite: update ignored");
  // laser_min_range / laser_max_range over the scan's own, as amcl (-1: the scan's)
  const float range_max = params_.laser.max_range > 0 ? static_cast<float>(params_.laser.max_range) : scan.range_max;
  const float range_min = params_.laser.min_range >= 0 ? static_cast<float>(params_.laser.min_range) : scan.range_min;
  ScanBeams beams = inRobotFrame(selectBeams(scan.ranges, scan.angle_min, scan.angle_increment, range_max,
                                             params_.laser.max_beams, range_min),
                                 scan.mounting);
  if (check_start_pose_ && beams.size() > 0) report.start_pose_refused = refuseStartPose(beams);
  // The weights this scan updates (linear, the largest 1): for beam skipping and the fit.
  if (!seed_pending_) resample_.prior_total = linearWeights(filter_->m_particles, resample_.prior, params_.threads);
  // Beam skipping (not for the seeded start's candidates: there is no particle set to agree yet).
  if (params_.laser.do_beamskip && !seed_pending_ && params_.laser_model == LaserModel::kLikelihoodField)
    report.skipped_beams = skipBeams(beams);
  report.valid_beams = beams.size();
  if (beams.size() == 0) {  // hidden vehicle: motion only
    report.scan_skipped = true;
    ++skipped_scans_;
  } else if (seed_pending_) {  // the global start's first scan: weigh candidates, draw particles
    seed_pending_ = false;
    report.fit = seedFromScan(beams, 0);
    report.resampled = report.seeded = true;
    updates_ = 0;  // the next resampling resample_interval updates later
    recovery_.observe(report.fit);
    report.w_slow = recovery_.slow();
    report.w_fast = recovery_.fast();
  } else if (searching_ && global_search::reach(beams) >= global_search::kReseedGain * seeded_reach_) {
    // the search sees farther than where it was seeded: half the particles from this scan
    report.fit = seedFromScan(beams, params_.max_particles / 2);
    report.resampled = report.seeded = true;
    updates_ = 0;
    recovery_.observe(report.fit);
    report.w_slow = recovery_.slow();
    report.w_fast = recovery_.fast();
  } else {
    report.resampled = ++updates_ % params_.resample_interval == 0;
    // MRPT's KLD step resamples from the previous weights, then weights: its recovery particles
    // join before. Otherwise MRPT weights only and we resample afterwards (amcl's order).
    const bool mrpt_kld = report.resampled && params_.resampler == KldResampler::kMrpt;
    if (mrpt_kld) report.random_particles = addRecoveryParticles(recovery_.randomShare());
    report.fit = weigh(scan, beams, mrpt_kld);
    // amcl's selective_resampling: only when the weights have degenerated (N_eff < N / 2)
    if (report.resampled && !mrpt_kld && params_.selective_resampling && !weightsDegenerate()) report.resampled = false;
    if (!recovery_.started()) endSearchIfSettled(beams, report);
    if (recovery_.started()) searching_ = false;
    recovery_.observe(report.fit);
    if (report.resampled && !report.seeded && !mrpt_kld) {
      const double share = recovery_.started() ? recovery_.randomShare()
                                               : std::max(recovery_.randomShare(), params_.search_random_share);
      report.random_particles = resampleKld(share);
    }
    report.w_slow = recovery_.slow();
    report.w_fast = recovery_.fast();
  }
  report.publish = report.resampled || report.scan_skipped || publish_pending_;
  publish_pending_ = false;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

int Localizer::skipBeams(ScanBeams& beams) const {
  const int n = beams.size();
  if (n == 0) return 0;
  const auto& ps = filter_->m_particles;
  const std::vector<double>& w = resample_.prior;  // update() computed them
  // The agreement is a share of the weight: a systematic sample of kSample particles estimates
  // it well enough, at a fraction of the cost of all of them.
  constexpr size_t kSample = 512;
  const size_t step = std::max<size_t>(1, ps.size() / kSample);
  std::vector<double> agree(n, 0.0);
  double total = 0;
  const PreparedBeams prepared = field_->prepare(beams);
  for (size_t i = 0; i < ps.size(); i += step) {
    field_->addAgreement(ps[i].d, prepared, params_.laser.beam_skip_distance, w[i], agree.data());
    total += w[i];
  }
  std::vector<int> keep;
  for (int k = 0; k < n; ++k)
    if (agree[k] > params_.laser.beam_skip_threshold * total) keep.push_back(k);
  const int skipped = n - static_cast<int>(keep.size());
  // Most beams disagree: the particles may be wrong rather than the map, and all beams count.
  if (skipped == 0 || skipped >= params_.laser.beam_skip_error_threshold * n) return 0;
  beams = subsetOf(beams, keep);
  return skipped;
}

void Localizer::move(const TPose2D& odom) {
  if (have_odom_) {  // the first odometry only sets the reference
    motion_.setIncrement(last_odom_, odom);
    auto& ps = filter_->m_particles;
    // each block its own stream (particle_blocks.h): the same draws on any number of threads
    for (size_t b = motion_rngs_.size(); b < particleBlocks(ps.size()); ++b)
      motion_rngs_.emplace_back(params_.seed, b);
    forEachBlock(ps.size(), params_.threads, [&](size_t b, size_t begin, size_t end) {
      pcg64& rng = motion_rngs_[b];
      auto pose = [](auto& particle) -> TPose2D& { return particle.d; };
      for (size_t first = begin; first < end; first += MotionModel::kChunk)
        motion_.sampleChunk(ps.begin() + first, std::min(MotionModel::kChunk, end - first), pose, rng);
    });
  }
  have_odom_ = true;
  last_odom_ = odom;
}

double Localizer::weigh(const Scan& scan, const ScanBeams& beams, bool mrpt_kld) {
  Filter& f = *filter_;
  f.beams = &beams;
  f.prepared = field_->prepare(beams);
  // The fit is the expected per-beam likelihood, sum(w_prior * p), without amcl's division by
  // the particle count: KLD changes the count from update to update (20000 at the start, about
  // 1000 once converged), which would make the averages jump. MRPT's KLD step resamples first,
  // so its prior weights are uniform.
  const std::vector<double>& prior = resample_.prior;  // update() computed them
  if (!f.use_mrpt_model && !mrpt_kld) {
    // MRPT's update stage (pfStandardProposal without an action: log_w += log-likelihood *
    // powFactor per particle, then normalizeWeights) without its per-particle costs (a CPose3D
    // and its rotation matrix, a virtual call; normalizeWeights' dynamic_cast per particle):
    // the same arithmetic, bit for bit (the yaw MRPT's CPose3D hands the hook is wrapToPi(phi)).
    // Per block: the largest log weight and the block's part of the fit, combined in block
    // order (the same on any number of threads).
    const double pow_factor = f.pf.m_options.powFactor;
    const size_t n = f.m_particles.size(), blocks = particleBlocks(n);
    std::vector<double> block_max(blocks), block_fit(blocks);
    const int beam_count = std::max(1, beams.size());
    forEachBlock(n, params_.threads, [&](size_t b, size_t begin, size_t end) {
      // The weights of a chunk of particles first, then their logs together (logPositive's
      // vector version), then the log weights: the same values as logLikelihood's, one by one.
      constexpr size_t kChunk = 128;
      float weight[kChunk], log_weight[kChunk];
      double m = -INFINITY, fit = 0;
      auto it = f.m_particles.begin() + begin;
      for (size_t first = begin; first < end; first += kChunk) {
        const size_t count = std::min(kChunk, end - first);
        auto at = it;
        for (size_t j = 0; j < count; ++j, ++at) {
          const double p = f.field->weight(TPose2D(at->d.x, at->d.y, mrpt::math::wrapToPi(at->d.phi)), f.prepared);
          weight[j] = static_cast<float>(p);
          fit += prior[first + j] * ((p - 1.0) / beam_count);
        }
        logPositive(weight, log_weight, static_cast<int>(count));
        for (size_t j = 0; j < count; ++j, ++it) {
          it->log_w += static_cast<double>(log_weight[j]) * pow_factor;
          m = std::max(m, it->log_w);
        }
      }
      block_max[b] = m, block_fit[b] = fit;
    });
    double max_log = -INFINITY, fit = 0;
    for (size_t b = 0; b < blocks; ++b) max_log = std::max(max_log, block_max[b]), fit += block_fit[b];
    forEachBlock(n, params_.threads, [&](size_t, size_t begin, size_t end) {
      for (auto it = f.m_particles.begin() + begin, stop = f.m_particles.begin() + end; it != stop; ++it)
        it->log_w -= max_log;
    });
    return resample_.prior_total > 0 ? fit / resample_.prior_total : 0.0;
  } else {
    f.fit.assign(std::max<size_t>(params_.max_particles, f.m_particles.size()) + 1, 0.0);
    mrpt::obs::CSensoryFrame sf;
    auto obs = mrpt::obs::CObservation2DRangeScan::Create();  // new per scan: MRPT caches points
    if (f.use_mrpt_model) {
      const size_t n = scan.ranges.size();
      obs->resizeScan(n);
      for (size_t i = 0; i < n; ++i) {
        const float r = scan.ranges[i];
        const bool ok = std::isfinite(r) && r > 0 && r < scan.range_max;
        obs->setScanRange(i, ok ? r : scan.range_max);
        obs->setScanRangeValidity(i, ok);
      }
      obs->aperture = static_cast<float>(scan.angle_increment * (n - 1));
      obs->rightToLeft = true;
      obs->maxRange = scan.range_max;
      obs->sensorPose = mrpt::poses::CPose3D(scan.mounting.x, scan.mounting.y, 0,
                                             scan.mounting.phi + scan.angle_min + 0.5 * obs->aperture, 0, 0);
      f.grid->likelihoodOptions.LF_maxRange = scan.range_max;
      f.grid->likelihoodOptions.LF_decimation =
          std::max(1, static_cast<int>(std::lround(static_cast<double>(n) / params_.laser.max_beams)));
    }
    sf.insert(obs);
    f.pf.executeOn(f, mrpt_kld ? &f.zero_action : nullptr, &sf, nullptr);
  }
  const size_t n = f.m_particles.size();
  double fit = 0;
  for (size_t i = 0; i < n; ++i)
    fit += (mrpt_kld ? 1.0 / n : resample_.prior_total > 0 ? prior[i] / resample_.prior_total : 0.0) * f.fit[i];
  return fit;
}

bool Localizer::weightsDegenerate() const {
  std::vector<double>& w = estimate_->weights;
  linearWeights(filter_->m_particles, w);
  double sum = 0, sum_sq = 0;
  for (double v : w) sum += v, sum_sq += v * v;
  return sum_sq > 0 && sum * sum / sum_sq < 0.5 * static_cast<double>(w.size());
}

double Localizer::settledSpread() const {
  // The whole set's spread, unless the search draws random poses: those keep the set spread
  // out, so then the heaviest cluster's, once it holds nearly all the weight the random draws
  // leave it (a lucky small cluster does not count).
  if (params_.search_random_share <= 0) return positionSpread();
  const PoseEstimate e = estimate();
  if (e.cluster_weight < 0.9 * (1.0 - params_.search_random_share)) return INFINITY;
  return std::sqrt(std::max(0.0, e.covariance(0, 0) + e.covariance(1, 1)));
}

double Localizer::positionSpread() const {
  const auto& ps = filter_->m_particles;
  std::vector<double>& w = estimate_->weights;
  linearWeights(ps, w);
  double total = 0, mx = 0, my = 0, mxx = 0, myy = 0;
  for (size_t i = 0; i < ps.size(); ++i) {
    const auto& d = ps[i].d;
    total += w[i], mx += w[i] * d.x, my += w[i] * d.y, mxx += w[i] * d.x * d.x, myy += w[i] * d.y * d.y;
  }
  if (!(total > 0)) return INFINITY;
  mx /= total, my /= total;
  return std::sqrt(std::max(0.0, mxx / total - mx * mx + myy / total - my * my));
}

PoseEstimate Localizer::moments(const std::vector<double>& w, const std::vector<size_t>* members) const {
  const auto& ps = filter_->m_particles;
  PoseEstimate e;
  e.particles = static_cast<int>(ps.size());
  if (ps.empty()) return e;
  const size_t n = members ? members->size() : ps.size();
  auto at = [&](size_t k) { return members ? (*members)[k] : k; };
  double all = 0, all_sq = 0;
  for (double v : w) all += v, all_sq += v * v;
  double total;
  e.mean = weightedMean(w, members, total);
  for (size_t k = 0; k < n; ++k) {
    const auto& d = ps[at(k)].d;
    const Eigen::Vector3d v(d.x - e.mean.x, d.y - e.mean.y, angleDiff(d.phi, e.mean.phi));
    e.covariance += (w[at(k)] / total) * v * v.transpose();
  }
  e.effective_sample_size = all * all / all_sq;
  return e;
}

TPose2D Localizer::weightedMean(const std::vector<double>& w, const std::vector<size_t>* members,
                                double& total) const {
  const auto& ps = filter_->m_particles;
  const size_t n = members ? members->size() : ps.size();
  auto at = [&](size_t k) { return members ? (*members)[k] : k; };
  total = 0;
  for (size_t k = 0; k < n; ++k) total += w[at(k)];
  double mx = 0, my = 0, sc = 0, ss = 0;
  for (size_t k = 0; k < n; ++k) {
    const auto& d = ps[at(k)].d;
    const double wk = w[at(k)] / total;
    mx += wk * d.x, my += wk * d.y;
    float sf, cf;  // float: the mean heading to 1e-7 rad, at half the cost of double
    ::sincosf(static_cast<float>(d.phi), &sf, &cf);
    sc += wk * cf, ss += wk * sf;
  }
  return TPose2D(mx, my, std::atan2(ss, sc));
}

PoseEstimate Localizer::estimate() const {
  const auto& ps = filter_->m_particles;
  EstimateScratch& s = *estimate_;
  linearWeights(ps, s.weights);
  if (ps.empty()) return moments(s.weights, nullptr);
  s.poses.resize(ps.size());
  for (size_t i = 0; i < ps.size(); ++i) s.poses[i] = ps[i].d;
  const ParticleClusters& c = s.clusterer.cluster(s.poses, s.weights);
  double total = 0;
  for (double w : c.weight) total += w;
  int clusters = 0;
  for (double w : c.weight) clusters += total > 0 && w >= kClusterMinWeight * total;
  // The estimate: the mean of the heaviest dense core (the place where the particles gather),
  // with the covariance and weight of the cluster around it. Once the filter has converged the
  // core is that cluster without its lightest fringe bins, and the mean close to amcl's (the
  // heaviest cluster's). During a global search the occupied bins join into sprawling clusters, whose mean
  // (amcl's estimate) lies between places, long after the core has found the robot; the
  // cluster's covariance and weight then say that the filter is still searching.
  const auto& cw = c.core_weight;
  const int core = cw.empty() ? -1 : static_cast<int>(std::max_element(cw.begin(), cw.end()) - cw.begin());
  const int cluster = core >= 0 ? c.cluster_of_core[core]
                                : static_cast<int>(std::max_element(c.weight.begin(), c.weight.end()) - c.weight.begin());
  s.members.clear();
  s.core_members.clear();
  for (size_t i = 0; i < ps.size(); ++i) {
    if (c.of_particle[i] == cluster) s.members.push_back(i);
    if (core >= 0 && c.core_of_particle[i] == core) s.core_members.push_back(i);
  }
  PoseEstimate e = moments(s.weights, &s.members);
  if (core >= 0) {
    double core_total;
    const TPose2D at = weightedMean(s.weights, &s.core_members, core_total);
    // The cluster's covariance about the core's mean.
    const Eigen::Vector3d d(e.mean.x - at.x, e.mean.y - at.y, angleDiff(e.mean.phi, at.phi));
    e.covariance += d * d.transpose();
    e.mean = at;
  }
  const double share = total > 0 ? c.weight[cluster] / total : 0.0;
  e.cluster_weight = share;
  e.clusters = clusters;
  e.converged = share >= kConvergedWeight &&
                std::sqrt(std::max(0.0, e.covariance(0, 0) + e.covariance(1, 1))) <= kConvergedStd;
  return e;
}

std::vector<double> Localizer::weights() const {
  std::vector<double> w;
  const double total = linearWeights(filter_->m_particles, w);
  for (double& v : w) v /= total;
  return w;
}

std::vector<TPose2D> Localizer::particles() const {
  std::vector<TPose2D> out;
  out.reserve(filter_->m_particles.size());
  for (const auto& p : filter_->m_particles) out.push_back(p.d);
  return out;
}

}  // namespace canopy_mcl
