#include "canopy_mcl/localizer.h"

#include "free_space.h"
#include "global_start.h"
#include "mrpt_filter.h"
#include "particle_blocks.h"
#include "particle_weights.h"
#include "pose_estimator.h"
#include "resampler.h"
#include "sensor_model.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>

namespace canopy_mcl {

using mrpt::math::TPose2D;

Localizer::Localizer(const CanopyMap& map, const LocalizerParams& params)
    : params_(params), motion_((validate(params), params.odom)), rng_(params.seed) {
  if (!std::isfinite(map.origin_x) || !std::isfinite(map.origin_y) || !std::isfinite(map.origin_yaw) ||
      !(map.resolution > 0) || !std::isfinite(map.resolution))
    throw std::invalid_argument("the map's origin and resolution must be finite (and the resolution positive)");
  field_ = std::make_unique<LikelihoodField>(map, params_.laser);  // throws without outlines
  free_space_ = std::make_unique<FreeSpace>(map, params_.initial_heading_min, params_.initial_heading_max);
  estimator_ = std::make_unique<PoseEstimator>(params_.kld_bin_xy, params_.kld_bin_phi);
  prior_ = std::make_unique<PriorWeights>();
  seedMrptGenerator(params_.seed);
  filter_ = std::make_unique<MrptFilter>(map, params_);
  sensor_ = makeSensorModel(params_, *field_, *filter_);
  resampler_ = makeResampler(params_, *filter_, *free_space_, rng_);
  global_start_ = std::make_unique<GlobalStart>(*field_, *free_space_, params_, rng_);
  globalLocalization();
}

Localizer::~Localizer() = default;

void Localizer::globalLocalization() {
  // Uniform over the free cells, as MRPT's resetUniformFreeSpace but from the free-cell bitmap
  // kept for recovery particles (the same distribution, without MRPT's scan of every cell).
  auto& ps = filter_->m_particles;
  ps.resize(params_.max_particles);
  FreeSpace::Draws draws(*free_space_, rng_);
  for (auto& p : ps) p.d = free_space_->randomPose(draws), p.log_w = 0;
  recovery_.reset();
  updates_ = 0;
  global_start_->start();
  publish_pending_ = true;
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
  const double x0 = free_space_->minX(), y0 = free_space_->minY();
  const double x1 = free_space_->maxX(), y1 = free_space_->maxY();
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
  global_start_->startAt(kind);
  publish_pending_ = true;
  return scale.minCoeff() < 1.0;
}

bool Localizer::wouldUpdate(const TPose2D& odom) const {
  if (!have_odom_) return true;
  return std::abs(odom.x - last_odom_.x) > params_.update_min_d ||
         std::abs(odom.y - last_odom_.y) > params_.update_min_d ||
         std::abs(angleDiff(odom.phi, last_odom_.phi)) > params_.update_min_a;
}

// amcl's update, as composed steps: motion, the beams in use, then the global start's seeding or
// the measurement (weighting, normalisation, recovery's averages, resampling).
UpdateReport Localizer::update(const TPose2D& odom, const Scan& scan, bool force) {
  const auto t0 = std::chrono::steady_clock::now();
  checkInputs(odom, scan);
  UpdateReport report;
  if (have_odom_ && !force && !wouldUpdate(odom)) return report;
  move(odom);
  report.updated = true;
  const ScanBeams beams = usedBeams(scan, report);
  if (beams.size() == 0) {  // hidden vehicle: motion only
    report.scan_skipped = true;
    ++skipped_scans_;
  } else if (const std::optional<size_t> kept = global_start_->seedDue(beams)) {
    seed(beams, *kept, report);
  } else {
    measure(scan, beams, report);
  }
  report.publish = report.resampled || report.scan_skipped || publish_pending_;
  publish_pending_ = false;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

void Localizer::checkInputs(const TPose2D& odom, const Scan& scan) {
  if (!std::isfinite(odom.x) || !std::isfinite(odom.y) || !std::isfinite(odom.phi))
    throw std::invalid_argument("odometry pose is not finite (NaN or inf): update ignored");
  if (scan.ranges.empty() || !std::isfinite(scan.angle_min) || !std::isfinite(scan.angle_increment) ||
      !(scan.range_max > 0))
    throw std::invalid_argument("scan is empty or its angles or range_max are not valid: update ignored");
  if (scan.angle_increment == 0 && scan.ranges.size() > 1)  // every beam in one direction
    throw std::invalid_argument("scan's angle_increment is 0 with " + std::to_string(scan.ranges.size()) +
                                " beams: update ignored");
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

ScanBeams Localizer::usedBeams(const Scan& scan, UpdateReport& report) {
  if (!std::isfinite(scan.mounting.x) || !std::isfinite(scan.mounting.y) || !std::isfinite(scan.mounting.phi))
    throw std::invalid_argument("the scan's mounting (base -> sensor) is not finite: update ignored");
  // laser_min_range / laser_max_range over the scan's own, as amcl (-1: the scan's)
  const float range_max = params_.laser.max_range > 0 ? static_cast<float>(params_.laser.max_range) : scan.range_max;
  const float range_min = params_.laser.min_range >= 0 ? static_cast<float>(params_.laser.min_range) : scan.range_min;
  ScanBeams beams = inRobotFrame(selectBeams(scan.ranges, scan.angle_min, scan.angle_increment, range_max,
                                             params_.laser.max_beams, range_min),
                                 scan.mounting);
  if (global_start_->checkingStartPose() && beams.size() > 0) report.start_pose_refused = refuseStartPose(beams);
  // The weights this scan updates, for beam skipping and the fit; neither for the seeded start's candidates (no
  // particle set to agree yet).
  if (!global_start_->pending()) {
    prior_->total = linearWeights(filter_->m_particles, prior_->w, params_.threads);
    report.skipped_beams = sensor_->skipBeams(beams, filter_->m_particles, prior_->w);
  }
  report.valid_beams = beams.size();
  return beams;
}

void Localizer::seed(const ScanBeams& beams, size_t kept, UpdateReport& report) {
  report.fit = seedFromScan(beams, kept);
  report.resampled = report.seeded = true;
  updates_ = 0;  // the next resampling resample_interval updates later
  recovery_.observe(report.fit);
  report.w_slow = recovery_.slow();
  report.w_fast = recovery_.fast();
}

// MRPT's KLD step resamples inside the weighting (the resampler's weigh); amcl's order resamples
// after recovery's averages have seen the fit.
void Localizer::measure(const Scan& scan, const ScanBeams& beams, UpdateReport& report) {
  const bool due = ++updates_ % params_.resample_interval == 0;
  sensor_->prepare(scan, beams);
  report.fit = resampler_->weigh(due, recovery_.randomShare(), *sensor_, *prior_);
  normaliseLogWeights(filter_->m_particles, params_.threads);
  report.resampled = resampler_->resamples(due);
  if (!recovery_.started()) endSearchIfSettled(beams, report);
  if (recovery_.started()) global_start_->end();
  recovery_.observe(report.fit);
  if (report.resampled && !report.seeded) resampler_->resampleAfterWeighing(randomShare());
  report.random_particles = resampler_->randomParticles();
  report.w_slow = recovery_.slow();
  report.w_fast = recovery_.fast();
}

double Localizer::randomShare() const {
  return recovery_.started() ? recovery_.randomShare()
                             : std::max(recovery_.randomShare(), params_.search_random_share);
}

double Localizer::seedFromScan(const ScanBeams& beams, size_t kept) {
  auto& ps = filter_->m_particles;
  std::vector<TPose2D> poses(kept), seeded;
  if (kept > 0) {  // drawn by weight before the seed's own draws
    std::vector<double> w;
    linearWeights(ps, w);
    AliasSampler sampler;
    sampler.build(w);
    for (auto& k : poses) k = ps[sampler.draw(rng_)].d;
  }
  const double fit = global_start_->seed(beams, params_.max_particles - kept, seeded);
  poses.insert(poses.end(), seeded.begin(), seeded.end());
  ps.resize(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) ps[i].d = poses[i], ps[i].log_w = 0;
  return fit;
}

// The search ends when the filter first settles (recovery's averages start), unless a thinned
// search settled elsewhere than the best place the scan has: then half the particles are seeded
// from this scan and the search goes on.
void Localizer::endSearchIfSettled(const ScanBeams& beams, UpdateReport& report) {
  const double spread = settledSpread();
  if (global_start_->settleCheckDue(spread < params_.recovery_start_std) &&
      global_start_->betterPlaceElsewhere(beams, estimate().mean)) {
    seedFromScan(beams, params_.max_particles / 2);
    report.resampled = report.seeded = true;
    updates_ = 0;
    return;
  }
  recovery_.startIfSettled(spread);
}

bool Localizer::refuseStartPose(const ScanBeams& beams) {
  if (!global_start_->startPoseRefused(beams, estimate().mean)) return false;
  globalLocalization();
  return true;
}

double Localizer::settledSpread() const {
  // The whole set's spread, unless the search draws random poses: those keep the set spread
  // out, so then the heaviest cluster's, once it holds nearly all the weight the random draws
  // leave it (a lucky small cluster does not count).
  if (params_.search_random_share <= 0) return estimator_->positionSpread(filter_->m_particles);
  const PoseEstimate e = estimate();
  if (e.cluster_weight < 0.9 * (1.0 - params_.search_random_share)) return INFINITY;
  return std::sqrt(std::max(0.0, e.covariance(0, 0) + e.covariance(1, 1)));
}

PoseEstimate Localizer::estimate() const { return estimator_->estimate(filter_->m_particles); }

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
