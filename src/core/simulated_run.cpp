#include "canopy_mcl/simulated_run.h"

#include <mrpt/poses/CPose2D.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

namespace canopy_mcl {

mrpt::math::TPose2D poseFromOdometry(const mrpt::math::TPose2D& estimate,
                                     const mrpt::math::TPose2D& odom_at_estimate,
                                     const mrpt::math::TPose2D& odom_now) {
  // MRPT's a - b is b's inverse composed with a: the odometry's motion since the estimate
  const mrpt::poses::CPose2D since = mrpt::poses::CPose2D(odom_now) - mrpt::poses::CPose2D(odom_at_estimate);
  return (mrpt::poses::CPose2D(estimate) + since).asTPose();
}

std::vector<SimulatedStep> simulateRun(Localizer& localizer, const cv::Mat& mask,
                                       const SimulatedRunInput& in, const VirtualScanner& scanner) {
  if (in.truth.size() != in.odometry.size())
    throw std::invalid_argument("simulateRun: " + std::to_string(in.truth.size()) + " poses but " +
                                std::to_string(in.odometry.size()) + " odometry poses");
  const bool from_frames = !in.frames.empty();
  if (from_frames && in.frames.size() != in.truth.size())
    throw std::invalid_argument("simulateRun: " + std::to_string(in.truth.size()) + " poses but " +
                                std::to_string(in.frames.size()) + " frames (one per step, none where none arrived)");
  if (!from_frames && (mask.empty() || mask.type() != CV_8UC1 || !(in.metres_per_pixel > 0)))
    throw std::invalid_argument("simulateRun: needs an 8-bit mask and a positive scale");
  if (!(in.scan_sigma >= 0)) throw std::invalid_argument("simulateRun: scan_sigma must be >= 0");
  std::mt19937_64 rng(in.noise_seed);
  std::normal_distribution<float> noise(0.0f, static_cast<float>(in.scan_sigma));
  const float range_min = static_cast<float>(scanner.params().range_min);
  std::vector<SimulatedStep> steps(in.truth.size());
  bool have = false, frame_valid = false;
  PoseEstimate last;
  mrpt::math::TPose2D odom_at_update;
  for (size_t k = 0; k < in.truth.size(); ++k) {
    const auto& p = in.truth[k];
    SimulatedStep& s = steps[k];
    std::optional<VirtualScan> scan;  // this step's, where the filter would update
    if (from_frames) {
      const auto& frame = in.frames[k];
      if (frame) frame_valid = frame->valid_beams > 0;
      s.scan_valid = frame_valid;
      if (frame && localizer.wouldUpdate(in.odometry[k])) scan = *frame;
    } else {
      const cv::Point2d px(p.x / in.metres_per_pixel - 0.5, mask.rows - p.y / in.metres_per_pixel - 0.5);
      const int u = static_cast<int>(std::lround(px.x)), v = static_cast<int>(std::lround(px.y));
      if (u < 0 || v < 0 || u >= mask.cols || v >= mask.rows)
        throw std::invalid_argument("simulateRun: step " + std::to_string(k) + " at (" + std::to_string(p.x) +
                                    ", " + std::to_string(p.y) + ") m is outside the scan image");
      s.scan_valid = mask.at<uint8_t>(v, u) == 0 && (in.valid.empty() || in.valid.at<uint8_t>(v, u) != 0);
      if (localizer.wouldUpdate(in.odometry[k]))
        scan = scanner.scan(mask, px, in.metres_per_pixel, in.valid, p.phi);  // the robot's frame
    }
    if (scan) {
      if (in.scan_sigma > 0)
        for (float& r : scan->ranges)
          if (std::isfinite(r)) r = std::max(range_min, r + noise(rng));
      const UpdateReport r = localizer.update(
          in.odometry[k], Scan{std::move(scan->ranges), scan->angle_min, scan->angle_increment, scan->range_max,
                               scan->range_min});
      if (r.publish) {  // UpdateReport::publish (amcl's rule); held, and composed, between
        s.updated = true;
        last = localizer.estimate();
        odom_at_update = in.odometry[k];
        have = true;
      }
    }
    s.have_estimate = have;
    if (have) {
      s.estimate = last;
      s.pose = poseFromOdometry(last.mean, odom_at_update, in.odometry[k]);
    }
  }
  return steps;
}

}  // namespace canopy_mcl
