// The sensor models (sensor_model.h): ours and MRPT's reference, on the particles of MRPT's filter (mrpt_filter.h).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/likelihood_field.h"
#include "canopy_mcl/virtual_scanner.h"
#include "mrpt_filter.h"
#include "particle_weights.h"
#include "sensor_model.h"

using namespace canopy_mcl;
using mrpt::math::TPose2D;

namespace {

constexpr double kRes = 0.1;

// 30 x 30 m: crowns of 1.2 m radius every 4 m along rows 5 m apart (along x), three missing; with
// `extra`, a young tree in the aisle y = 15 that the map lacks.
cv::Mat orchard(bool extra = false) {
  cv::Mat mask = cv::Mat::zeros(300, 300, CV_8UC1);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 8; ++j)
      if (!((i == 1 && j == 2) || (i == 3 && j == 4) || (i == 4 && j == 1)))
        cv::circle(mask, cv::Point(static_cast<int>((2.0 + 4.0 * j) / kRes), static_cast<int>((2.5 + 5.0 * i) / kRes)),
                   static_cast<int>(1.2 / kRes), 255, -1);
  if (extra) cv::circle(mask, cv::Point(static_cast<int>(12.0 / kRes), 300 - static_cast<int>(16.0 / kRes)), 5, 255, -1);
  return mask;
}

Scan scanAt(const cv::Mat& mask, const TPose2D& pose) {
  const VirtualScan s =
      VirtualScanner().scan(mask, {pose.x / kRes - 0.5, mask.rows - pose.y / kRes - 0.5}, kRes, cv::Mat(), pose.phi);
  Scan scan{s.ranges, s.angle_min, s.angle_increment, s.range_max};
  scan.range_min = s.range_min;
  return scan;
}

ScanBeams beamsOf(const Scan& s, int max_beams) {
  return inRobotFrame(selectBeams(s.ranges, s.angle_min, s.angle_increment, s.range_max, max_beams, s.range_min),
                      s.mounting);
}

void setParticles(MrptFilter& f, const std::vector<TPose2D>& poses) {
  f.m_particles.resize(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) f.m_particles[i].d = poses[i], f.m_particles[i].log_w = 0;
}

struct Weighed {
  std::vector<double> log_w;
  double fit;
};

// Each pose's normalised log weight and the fit, weighed by the model laser_model names.
Weighed weigh(LaserModel model, const std::vector<TPose2D>& poses, const TPose2D& truth) {
  const cv::Mat mask = orchard();
  const CanopyMap map = buildCanopyMap(mask, kRes);
  LocalizerParams p;
  p.laser_model = model;
  const LikelihoodField field(map, p.laser);
  MrptFilter filter(map, p);
  setParticles(filter, poses);
  const auto sensor = makeSensorModel(p, field, filter);
  const Scan scan = scanAt(mask, truth);
  PriorWeights prior;
  prior.total = linearWeights(filter.m_particles, prior.w);
  sensor->prepare(scan, beamsOf(scan, p.laser.max_beams));
  Weighed out;
  out.fit = sensor->weigh(prior);
  normaliseLogWeights(filter.m_particles);
  for (const auto& q : filter.m_particles) out.log_w.push_back(q.log_w);
  return out;
}

}  // namespace

TEST(SensorModel, OursAndMrptsAgreeWhichPoseFitsTheScanBetter) {
  const TPose2D truth(10.0, 10.0, 0.0);
  const std::vector<TPose2D> poses = {truth, {10.4, 10.0, 0.0}, {10.0, 10.3, 0.05}, {10.0, 10.0, 0.2}};
  for (LaserModel model : {LaserModel::kLikelihoodField, LaserModel::kMrptLikelihoodField}) {
    const Weighed w = weigh(model, poses, truth);
    EXPECT_EQ(w.log_w[0], 0.0) << "the truth is the heaviest, normalised to 0";
    for (size_t i = 1; i < poses.size(); ++i) EXPECT_LT(w.log_w[i], w.log_w[0]) << "pose " << i;
    EXPECT_GT(w.fit, 0.0);
  }
}

TEST(SensorModel, TheFitIsHigherWhereTheParticlesAreRight) {
  // recovery's averages compare fits: particles at the truth fit better than particles off it, on either model
  const TPose2D truth(10.0, 10.0, 0.0);
  for (LaserModel model : {LaserModel::kLikelihoodField, LaserModel::kMrptLikelihoodField}) {
    const double right = weigh(model, {truth, truth}, truth).fit;
    const double wrong = weigh(model, {{14.0, 12.0, 0.4}, {20.0, 22.0, -0.3}}, truth).fit;
    EXPECT_GT(right, 2 * wrong) << static_cast<int>(model);
  }
}

TEST(SensorModel, OurWeighingIsMrptsUpdateStepWithOurLikelihoodBitForBit) {
  // The vectorised weighing reproduces what MRPT's update step computes, particle by particle, with our model as
  // its measurement: the same log weights to the bit (the reference backend's claim)
  const cv::Mat mask = orchard();
  const CanopyMap map = buildCanopyMap(mask, kRes);
  LocalizerParams p;
  p.threads = 3;  // and on any thread count
  const LikelihoodField field(map, p.laser);
  MrptFilter ours(map, p), mrpts(map, p);
  std::mt19937_64 rng(2);
  std::normal_distribution<double> n01(0, 1);
  std::vector<TPose2D> poses(1500);
  for (auto& q : poses) q = TPose2D(10.0 + 0.5 * n01(rng), 10.0 + 0.5 * n01(rng), 4.0 * n01(rng));  // headings wrap
  setParticles(ours, poses);
  setParticles(mrpts, poses);
  for (size_t i = 0; i < poses.size(); ++i)  // a prior that is not uniform
    ours.m_particles[i].log_w = mrpts.m_particles[i].log_w = -0.01 * static_cast<double>(i % 7);
  const auto model = makeSensorModel(p, field, ours);
  const Scan scan = scanAt(mask, {10.0, 10.0, 0.0});
  model->prepare(scan, beamsOf(scan, p.laser.max_beams));
  PriorWeights prior;
  prior.total = linearWeights(ours.m_particles, prior.w);
  const double fit = model->weigh(prior);
  normaliseLogWeights(ours.m_particles, p.threads);
  const std::vector<double>& fits = mrpts.step(*model, model->frame(), false);
  double mrpt_fit = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    ASSERT_EQ(ours.m_particles[i].log_w, mrpts.m_particles[i].log_w) << "particle " << i;
    mrpt_fit += prior.w[i] / prior.total * fits[i];
  }
  EXPECT_NEAR(fit, mrpt_fit, 1e-12 * std::abs(fit));  // summed in another order
}

TEST(SensorModel, OursSkipsTheBeamsOnATreeTheMapLacksAndMrptsKeepsEvery) {
  const cv::Mat mask = orchard(), with_tree = orchard(true);
  const CanopyMap map = buildCanopyMap(mask, kRes);
  const TPose2D truth(10.0, 15.0, 0.0);  // the young tree 2 m ahead, 1 m to the left
  const Scan scan = scanAt(with_tree, truth);
  for (LaserModel model : {LaserModel::kLikelihoodField, LaserModel::kMrptLikelihoodField}) {
    LocalizerParams p;
    p.laser_model = model;
    p.laser.max_beams = 360;
    const LikelihoodField field(map, p.laser);
    MrptFilter filter(map, p);
    setParticles(filter, std::vector<TPose2D>(100, truth));
    const auto sensor = makeSensorModel(p, field, filter);
    PriorWeights prior;
    prior.total = linearWeights(filter.m_particles, prior.w);
    ScanBeams beams = beamsOf(scan, p.laser.max_beams);
    const int before = beams.size();
    const int skipped = sensor->skipBeams(beams, filter.m_particles, prior.w);
    EXPECT_EQ(beams.size(), before - skipped);
    if (model == LaserModel::kLikelihoodField) {
      EXPECT_GT(skipped, 0);
      EXPECT_LT(skipped, before / 4);
    } else {
      EXPECT_EQ(skipped, 0);
    }
  }
}
