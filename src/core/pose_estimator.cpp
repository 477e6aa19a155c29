#include "pose_estimator.h"

#include "canopy_mcl/motion_model.h"

#include <algorithm>
#include <cmath>

namespace canopy_mcl {

using mrpt::math::TPose2D;

PoseEstimate PoseEstimator::estimate(const Particles& ps) const {
  linearWeights(ps, weights_);
  poses_.resize(ps.size());
  for (size_t i = 0; i < ps.size(); ++i) poses_[i] = ps[i].d;
  if (ps.empty()) return moments(weights_, nullptr);
  const ParticleClusters& c = clusterer_.cluster(poses_, weights_);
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
  members_.clear();
  core_members_.clear();
  for (size_t i = 0; i < ps.size(); ++i) {
    if (c.of_particle[i] == cluster) members_.push_back(i);
    if (core >= 0 && c.core_of_particle[i] == core) core_members_.push_back(i);
  }
  PoseEstimate e = moments(weights_, &members_);
  if (core >= 0) {
    double core_total;
    const TPose2D at = weightedMean(weights_, &core_members_, core_total);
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

double PoseEstimator::positionSpread(const Particles& ps) const {
  std::vector<double>& w = weights_;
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

PoseEstimate PoseEstimator::moments(const std::vector<double>& w, const std::vector<size_t>* members) const {
  PoseEstimate e;
  e.particles = static_cast<int>(poses_.size());
  if (poses_.empty()) return e;
  const size_t n = members ? members->size() : poses_.size();
  auto at = [&](size_t k) { return members ? (*members)[k] : k; };
  double all = 0, all_sq = 0;
  for (double v : w) all += v, all_sq += v * v;
  double total;
  e.mean = weightedMean(w, members, total);
  for (size_t k = 0; k < n; ++k) {
    const TPose2D& d = poses_[at(k)];
    const Eigen::Vector3d v(d.x - e.mean.x, d.y - e.mean.y, angleDiff(d.phi, e.mean.phi));
    e.covariance += (w[at(k)] / total) * v * v.transpose();
  }
  e.effective_sample_size = all * all / all_sq;
  return e;
}

TPose2D PoseEstimator::weightedMean(const std::vector<double>& w, const std::vector<size_t>* members,
                                    double& total) const {
  const size_t n = members ? members->size() : poses_.size();
  auto at = [&](size_t k) { return members ? (*members)[k] : k; };
  total = 0;
  for (size_t k = 0; k < n; ++k) total += w[at(k)];
  double mx = 0, my = 0, sc = 0, ss = 0;
  for (size_t k = 0; k < n; ++k) {
    const TPose2D& d = poses_[at(k)];
    const double wk = w[at(k)] / total;
    mx += wk * d.x, my += wk * d.y;
    float sf, cf;  // float: the mean heading to 1e-7 rad, at half the cost of double
    ::sincosf(static_cast<float>(d.phi), &sf, &cf);
    sc += wk * cf, ss += wk * sf;
  }
  return TPose2D(mx, my, std::atan2(ss, sc));
}

}  // namespace canopy_mcl
