// One offline localization run (the paper's experiments): a vehicle along known poses, its
// virtual scan cast on a (tracking) mask at each step, the filter fed with odometry and scans.
// The loop is here, not in Python, because it runs 30 times per simulated second.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <optional>
#include <vector>

#include "canopy_mcl/localizer.h"
#include "canopy_mcl/virtual_scanner.h"

namespace canopy_mcl {

struct SimulatedRunInput {
  std::vector<mrpt::math::TPose2D> truth;     // world poses, one per step
  std::vector<mrpt::math::TPose2D> odometry;  // odometry poses (odom frame), one per step
  double metres_per_pixel = 0;                // of the scan mask; world (0, 0) is its bottom-left
  double scan_sigma = 0;                      // m, Gaussian noise on every finite range
  uint64_t noise_seed = 1;
  cv::Mat valid;                              // optional, CV_8UC1 like the mask: the tracking
                                              // image's valid area (rays end at no-data)
  // A camera's scans instead of the mask's (camera_scan.h), one per step: none where no frame
  // arrived (the filter is then not updated, as no scan message would update it). Given, the
  // mask is not cast on (it may be empty).
  std::vector<std::optional<VirtualScan>> frames;
};

struct SimulatedStep {
  bool updated = false;        // a new estimate at this step (UpdateReport::publish: amcl's rule)
  bool scan_valid = false;     // the vehicle is visible (its pixel not under a canopy, not on
                               // no-data; with frames: the last frame's scan has a valid beam)
  bool have_estimate = false;  // false before the first update
  PoseEstimate estimate;       // the last one published (held between them)
  // The pose a robot would use at this step: the last estimate composed with the odometry since
  // that update (map -> odom -> base_link), valid when have_estimate.
  mrpt::math::TPose2D pose;
};

// The pose a robot would use between filter updates: the estimate made at odometry
// `odom_at_estimate`, composed with the odometry since (map -> odom -> base_link at `odom_now`).
mrpt::math::TPose2D poseFromOdometry(const mrpt::math::TPose2D& estimate,
                                     const mrpt::math::TPose2D& odom_at_estimate,
                                     const mrpt::math::TPose2D& odom_now);

// Runs the localizer from its current state. A scan is cast only where the filter updates (the
// others would be ignored); validity is known at every step from the mask. Throws
// std::invalid_argument on inputs of different lengths or a pose outside the mask.
std::vector<SimulatedStep> simulateRun(Localizer& localizer, const cv::Mat& scan_mask,
                                       const SimulatedRunInput& input,
                                       const VirtualScanner& scanner = VirtualScanner());

}  // namespace canopy_mcl
