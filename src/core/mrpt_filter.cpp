#include "mrpt_filter.h"

#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/poses/CPose2D.h>
#include <mrpt/random.h>

#include <algorithm>
#include <cmath>

namespace canopy_mcl {

namespace {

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

void seedMrptGenerator(uint64_t seed) {
  mrpt::random::getRandomGenerator() = mrpt::random::CRandomGenerator(static_cast<uint32_t>(seed));
}

MrptFilter::MrptFilter(const CanopyMap& map, const LocalizerParams& p)
    : mrpt::slam::CMonteCarloLocalization2D(1), max_particles_(p.max_particles), grid_(toGrid(map)) {
  options.metricMap = grid_;
  auto& kld = options.KLD_params;
  kld.KLD_binSize_XY = p.kld_bin_xy;
  kld.KLD_binSize_PHI = p.kld_bin_phi;
  kld.KLD_epsilon = p.kld_err;
  // amcl uses kld_z as the standard normal quantile z itself (0.99 -> z = 0.99); MRPT takes the
  // tail probability delta of chi2inv(1 - delta): the same z is delta = 1 - Phi(kld_z).
  kld.KLD_delta = 0.5 * std::erfc(p.kld_z / std::sqrt(2.0));
  kld.KLD_minSampleSize = p.min_particles;
  kld.KLD_maxSampleSize = p.max_particles;
  pf_.m_options.PF_algorithm = mrpt::bayes::CParticleFilter::pfStandardProposal;
  pf_.m_options.adaptiveSampleSize = true;
  pf_.m_options.resamplingMethod = mrpt::bayes::CParticleFilter::prMultinomial;
  // A zero increment with zero noise: MRPT resamples (KLD) and adds nothing to our motion.
  mrpt::obs::CActionRobotMovement2D::TMotionModelOptions none;
  none.modelSelection = mrpt::obs::CActionRobotMovement2D::mmGaussian;
  none.gaussianModel = {0, 0, 0, 0, 0, 0};
  mrpt::obs::CActionRobotMovement2D zero;
  zero.computeFromOdometry(mrpt::poses::CPose2D(0, 0, 0), none);
  zero_action_.insert(zero);
}

const std::vector<double>& MrptFilter::step(const ParticleMeasurement& model, const mrpt::obs::CSensoryFrame& sf,
                                            bool resample) {
  // sized for the set before and after the step (KLD: at most max_particles)
  fits_.assign(std::max(max_particles_, m_particles.size()) + 1, 0.0);
  const Step step{model, fits_};
  struct Clear {
    const Step*& step;
    ~Clear() { step = nullptr; }
  } clear{step_};
  step_ = &step;
  pf_.executeOn(*this, resample ? &zero_action_ : nullptr, &sf, nullptr);
  return fits_;
}

double MrptFilter::mrptLogLikelihood(size_t i, const mrpt::obs::CSensoryFrame& sf,
                                     const mrpt::poses::CPose3D& x) const {
  return CMonteCarloLocalization2D::PF_SLAM_computeObservationLikelihoodForParticle(pf_.m_options, i, sf, x);
}

double MrptFilter::PF_SLAM_computeObservationLikelihoodForParticle(
    const mrpt::bayes::CParticleFilter::TParticleFilterOptions&, size_t i, const mrpt::obs::CSensoryFrame& sf,
    const mrpt::poses::CPose3D& x) const {
  double fit = 0;
  const double log_l = step_->model.logLikelihood(*this, i, sf, x, fit);
  if (i < step_->fits.size()) step_->fits[i] = fit;
  return log_l;
}

}  // namespace canopy_mcl
