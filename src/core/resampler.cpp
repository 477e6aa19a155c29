#include "resampler.h"

#include "canopy_mcl/kld_sampling.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace canopy_mcl {

using mrpt::math::TPose2D;

namespace {

class AmclKldResampler final : public Resampler {
 public:
  AmclKldResampler(const LocalizerParams& p, MrptFilter& filter, const FreeSpace& free, pcg64& rng)
      : ps_(filter.m_particles), free_(free), rng_(rng), min_n_(p.min_particles), max_n_(p.max_particles),
        bin_xy_(p.kld_bin_xy), bin_phi_(p.kld_bin_phi), err_(p.kld_err), z_(p.kld_z),
        selective_(p.selective_resampling) {}

  double weigh(bool, double, SensorModel& sensor, const PriorWeights& prior) override {
    random_particles_ = 0;
    return sensor.weigh(prior);
  }
  bool resamples(bool due) override { return due && (!selective_ || weightsDegenerate(ps_, weights_)); }
  void resampleAfterWeighing(double random_share) override { random_particles_ = resample(random_share); }

 private:
  int resample(double w_diff);

  Particles& ps_;
  const FreeSpace& free_;
  pcg64& rng_;
  size_t min_n_, max_n_;
  double bin_xy_, bin_phi_, err_, z_;
  bool selective_;
  // kept between updates: no allocation per update
  std::vector<double> weights_;
  AliasSampler sampler_;
  KldBins bins_;
  std::vector<TPose2D> drawn_;
};

int AmclKldResampler::resample(double w_diff) {
  if (ps_.empty()) return 0;
  linearWeights(ps_, weights_);
  sampler_.build(weights_);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  bins_.reset(max_n_);
  drawn_.clear();
  size_t bound = max_n_;
  int random = 0;
  // A lost filter's bound reaches max_n after a few hundred draws: the rest need no bins.
  const bool bound_only_grows = kldBoundGrowsWithBins(z_);
  bool binning = true;
  FreeSpace::Draws draws(free_, rng_);
  while (drawn_.size() < max_n_) {
    if (w_diff > 0 && u01(draws) < w_diff) {
      drawn_.push_back(free_.randomPose(draws));
      ++random;
    } else {
      drawn_.push_back(ps_[sampler_.draw(draws)].d);
    }
    const TPose2D& d = drawn_.back();
    if (binning && bins_.insert(d.x, d.y, d.phi, bin_xy_, bin_phi_)) {
      bound = kldParticleBound(bins_.size(), err_, z_, max_n_);
      binning = !(bound_only_grows && bins_.size() >= 2 && bound >= max_n_);
    }
    if (drawn_.size() >= std::max(bound, min_n_)) break;
  }
  // Into the particle deque in place: its blocks are reused when the count stays about the same.
  ps_.resize(drawn_.size());
  for (size_t i = 0; i < drawn_.size(); ++i) ps_[i].d = drawn_[i], ps_[i].log_w = 0;
  return random;
}

class MrptKldResampler final : public Resampler {
 public:
  MrptKldResampler(MrptFilter& filter, const FreeSpace& free, pcg64& rng) : filter_(filter), free_(free), rng_(rng) {}

  double weigh(bool due, double random_share, SensorModel& sensor, const PriorWeights& prior) override;
  bool resamples(bool due) override { return due; }
  void resampleAfterWeighing(double) override {}  // resampled in weigh()

 private:
  int addRandomParticles(double w_diff);

  MrptFilter& filter_;
  const FreeSpace& free_;
  pcg64& rng_;
  std::vector<double> weights_;
};

double MrptKldResampler::weigh(bool due, double random_share, SensorModel& sensor, const PriorWeights& prior) {
  random_particles_ = 0;
  if (!due) return sensor.weigh(prior);
  random_particles_ = addRandomParticles(random_share);
  const std::vector<double>& fits = filter_.step(sensor, sensor.frame(), true);
  // resampled before the weighting: the prior weights are uniform
  const size_t n = filter_.m_particles.size();
  double fit = 0;
  for (size_t i = 0; i < n; ++i) fit += 1.0 / n * fits[i];
  return fit;
}

// Random particles whose share of the total weight is w_diff, so that the resampling picks them with that
// probability.
int MrptKldResampler::addRandomParticles(double w_diff) {
  if (w_diff <= 0) return 0;
  Particles& ps = filter_.m_particles;
  double max_log = -INFINITY;
  for (const auto& p : ps) max_log = std::max(max_log, p.log_w);
  const double total = linearWeights(ps, weights_);
  const size_t n = ps.size();
  const size_t m = std::max<size_t>(1, static_cast<size_t>(std::ceil(w_diff * n)));
  if (w_diff >= 1.0) ps.clear();
  const double share = w_diff >= 1.0 ? 0.0 : std::log(w_diff * total / ((1.0 - w_diff) * m)) + max_log;
  FreeSpace::Draws draws(free_, rng_);
  for (size_t i = 0; i < m; ++i) {
    ps.emplace_back();
    ps.back().d = free_.randomPose(draws);
    ps.back().log_w = share;
  }
  return static_cast<int>(m);
}

}  // namespace

std::unique_ptr<Resampler> makeResampler(const LocalizerParams& p, MrptFilter& filter, const FreeSpace& free,
                                         pcg64& rng) {
  if (p.resampler == KldResampler::kMrpt) return std::make_unique<MrptKldResampler>(filter, free, rng);
  return std::make_unique<AmclKldResampler>(p, filter, free, rng);
}

}  // namespace canopy_mcl
