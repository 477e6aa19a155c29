#include "sensor_model.h"

#include "canopy_mcl/float_math.h"
#include "particle_blocks.h"

#include <mrpt/math/wrap2pi.h>
#include <mrpt/obs/CObservation2DRangeScan.h>

#include <algorithm>
#include <cmath>

namespace canopy_mcl {

using mrpt::math::TPose2D;

namespace {

// amcl's likelihood field on the canopy map (LikelihoodField).
class LikelihoodFieldModel final : public SensorModel {
 public:
  LikelihoodFieldModel(const LikelihoodField& field, MrptFilter& filter, const LikelihoodFieldParams& laser,
                       int threads)
      : field_(field), filter_(filter), laser_(laser), threads_(threads) {}

  int skipBeams(ScanBeams& beams, const Particles& ps, const std::vector<double>& prior) const override;
  void prepare(const Scan&, const ScanBeams& beams) override {
    prepared_ = field_.prepare(beams);
    beam_count_ = std::max(1, beams.size());
  }
  double weigh(const PriorWeights& prior) override;
  mrpt::obs::CSensoryFrame frame() const override {
    mrpt::obs::CSensoryFrame sf;
    sf.insert(mrpt::obs::CObservation2DRangeScan::Create());  // MRPT's step weighs only with an observation
    return sf;
  }
  double logLikelihood(const MrptFilter&, size_t, const mrpt::obs::CSensoryFrame&, const mrpt::poses::CPose3D& x,
                       double& fit) const override {
    const double p = field_.weight(TPose2D(x.x(), x.y(), x.yaw()), prepared_);
    // Recovery compares fit quality, so it records the mean per-beam term: a robot that sees few
    // canopies (a headland) fits as well as one that sees many, while a kidnapped one fits badly.
    fit = (p - 1.0) / beam_count_;
    return logPositive(static_cast<float>(p));  // p has a float's precision (a float sum)
  }

 private:
  const LikelihoodField& field_;
  MrptFilter& filter_;
  LikelihoodFieldParams laser_;
  int threads_;
  PreparedBeams prepared_;  // the beams of the scan being weighed
  int beam_count_ = 1;
};

int LikelihoodFieldModel::skipBeams(ScanBeams& beams, const Particles& ps, const std::vector<double>& w) const {
  const int n = beams.size();
  if (!laser_.do_beamskip || n == 0) return 0;
  // The agreement is a share of the weight: a systematic sample of kSample particles estimates
  // it well enough, at a fraction of the cost of all of them.
  constexpr size_t kSample = 512;
  const size_t step = std::max<size_t>(1, ps.size() / kSample);
  std::vector<double> agree(n, 0.0);
  double total = 0;
  const PreparedBeams prepared = field_.prepare(beams);
  for (size_t i = 0; i < ps.size(); i += step) {
    field_.addAgreement(ps[i].d, prepared, laser_.beam_skip_distance, w[i], agree.data());
    total += w[i];
  }
  std::vector<int> keep;
  for (int k = 0; k < n; ++k)
    if (agree[k] > laser_.beam_skip_threshold * total) keep.push_back(k);
  const int skipped = n - static_cast<int>(keep.size());
  // Most beams disagree: the particles may be wrong rather than the map, and all beams count.
  if (skipped == 0 || skipped >= laser_.beam_skip_error_threshold * n) return 0;
  beams = subsetOf(beams, keep);
  return skipped;
}

// MRPT's update stage (pfStandardProposal without an action: log_w += log-likelihood * powFactor
// per particle) without its per-particle costs (a CPose3D and its rotation matrix, a virtual
// call): the same arithmetic, bit for bit (the yaw MRPT's CPose3D hands the hook is
// wrapToPi(phi)). The fit is the expected per-beam likelihood, sum(w_prior * p), without amcl's
// division by the particle count: KLD changes the count from update to update (20000 at the
// start, about 1000 once converged), which would make the averages jump. Per block the block's
// part of the fit, combined in block order (the same on any number of threads).
double LikelihoodFieldModel::weigh(const PriorWeights& prior) {
  Particles& ps = filter_.m_particles;
  const double pow_factor = filter_.powFactor();
  const size_t n = ps.size(), blocks = particleBlocks(n);
  std::vector<double> block_fit(blocks);
  forEachBlock(n, threads_, [&](size_t b, size_t begin, size_t end) {
    // The weights of a chunk of particles first, then their logs together (logPositive's
    // vector version), then the log weights: the same values as logLikelihood's, one by one.
    constexpr size_t kChunk = 128;
    float weight[kChunk], log_weight[kChunk];
    double fit = 0;
    auto it = ps.begin() + begin;
    for (size_t first = begin; first < end; first += kChunk) {
      const size_t count = std::min(kChunk, end - first);
      auto at = it;
      for (size_t j = 0; j < count; ++j, ++at) {
        const double p = field_.weight(TPose2D(at->d.x, at->d.y, mrpt::math::wrapToPi(at->d.phi)), prepared_);
        weight[j] = static_cast<float>(p);
        fit += prior.w[first + j] * ((p - 1.0) / beam_count_);
      }
      logPositive(weight, log_weight, static_cast<int>(count));
      for (size_t j = 0; j < count; ++j, ++it) it->log_w += static_cast<double>(log_weight[j]) * pow_factor;
    }
    block_fit[b] = fit;
  });
  double fit = 0;
  for (size_t b = 0; b < blocks; ++b) fit += block_fit[b];
  return prior.total > 0 ? fit / prior.total : 0.0;
}

// MRPT's lmLikelihoodField_Thrun (a product of beam likelihoods) on the filter's occupancy grid, through MRPT's
// update step: the reference.
class MrptLikelihoodFieldModel final : public SensorModel {
 public:
  MrptLikelihoodFieldModel(MrptFilter& filter, const LikelihoodFieldParams& laser)
      : filter_(filter), max_beams_(laser.max_beams) {
    auto& lo = filter.grid().likelihoodOptions;
    lo.likelihoodMethod = mrpt::maps::COccupancyGridMap2D::lmLikelihoodField_Thrun;
    lo.LF_stdHit = static_cast<float>(laser.sigma_hit);
    lo.LF_zHit = static_cast<float>(laser.z_hit);
    lo.LF_zRandom = static_cast<float>(laser.z_rand);
    lo.LF_maxCorrsDistance = static_cast<float>(laser.max_dist);
  }

  // amcl's beam skipping is the likelihood field's: MRPT's model uses every beam.
  int skipBeams(ScanBeams&, const Particles&, const std::vector<double>&) const override { return 0; }
  void prepare(const Scan& scan, const ScanBeams& beams) override;
  double weigh(const PriorWeights& prior) override {
    const std::vector<double>& fits = filter_.step(*this, frame(), false);
    double fit = 0;
    for (size_t i = 0, n = filter_.m_particles.size(); i < n; ++i)
      fit += (prior.total > 0 ? prior.w[i] / prior.total : 0.0) * fits[i];
    return fit;
  }
  mrpt::obs::CSensoryFrame frame() const override {
    mrpt::obs::CSensoryFrame sf;
    sf.insert(obs_);
    return sf;
  }
  double logLikelihood(const MrptFilter& f, size_t i, const mrpt::obs::CSensoryFrame& sf,
                       const mrpt::poses::CPose3D& x, double& fit) const override {
    const double log_l = f.mrptLogLikelihood(i, sf, x);
    fit = std::exp(log_l / beam_count_);  // scale-free per-beam likelihood for the recovery averages
    return log_l;
  }

 private:
  MrptFilter& filter_;
  int max_beams_;
  mrpt::obs::CObservation2DRangeScan::Ptr obs_;  // the scan being weighed
  int beam_count_ = 1;
};

void MrptLikelihoodFieldModel::prepare(const Scan& scan, const ScanBeams& beams) {
  obs_ = mrpt::obs::CObservation2DRangeScan::Create();  // new per scan: MRPT caches points
  const size_t n = scan.ranges.size();
  obs_->resizeScan(n);
  for (size_t i = 0; i < n; ++i) {
    const float r = scan.ranges[i];
    const bool ok = std::isfinite(r) && r > 0 && r < scan.range_max;
    obs_->setScanRange(i, ok ? r : scan.range_max);
    obs_->setScanRangeValidity(i, ok);
  }
  obs_->aperture = static_cast<float>(scan.angle_increment * (n - 1));
  obs_->rightToLeft = true;
  obs_->maxRange = scan.range_max;
  obs_->sensorPose = mrpt::poses::CPose3D(scan.mounting.x, scan.mounting.y, 0,
                                          scan.mounting.phi + scan.angle_min + 0.5 * obs_->aperture, 0, 0);
  auto& lo = filter_.grid().likelihoodOptions;
  lo.LF_maxRange = scan.range_max;
  lo.LF_decimation = std::max(1, static_cast<int>(std::lround(static_cast<double>(n) / max_beams_)));
  beam_count_ = std::max(1, beams.size());
}

}  // namespace

std::unique_ptr<SensorModel> makeSensorModel(const LocalizerParams& p, const LikelihoodField& field,
                                             MrptFilter& filter) {
  if (p.laser_model == LaserModel::kMrptLikelihoodField)
    return std::make_unique<MrptLikelihoodFieldModel>(filter, p.laser);
  return std::make_unique<LikelihoodFieldModel>(field, filter, p.laser, p.threads);
}

}  // namespace canopy_mcl
