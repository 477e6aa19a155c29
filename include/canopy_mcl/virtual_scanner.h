// Virtual canopy laser scan (paper Algorithm 2): rays from the vehicle's pixel across a canopy
// mask, as a sensor_msgs/LaserScan-compatible range array.
//
// Beams are evenly spread over the full circle and symmetric about the vehicle's forward axis
// (angle_min = -angle_max), because mrpt::ros1bridge assumes that layout (reference section 2).
// Angles are counter-clockwise in the robot's frame (REP 103: x forward, y left), the robot
// heading `heading` in the image's y-up frame: beam angle a walks the image along
// (cos(a + heading), -sin(a + heading)), so a scan cast on the map image at a map pose is the
// scan a lidar on the robot would give there. Heading 0: the image's own axes.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

namespace canopy_mcl {

struct VirtualScanParams {
  int beams = 360;
  double range_min = 3 * 0.026;    // m; the paper: 3 px at 0.026 m/px
  double range_max = 250 * 0.026;  // m; the paper: 250 px at 0.026 m/px
  int coarse_samples = 50;         // radii sampled from range_min to range_max (paper: 50)
  double fine_step_px = 0.25;      // refinement step between the last free coarse sample and
                                   // the hit, pixels (keeps ranges within a pixel)
};

struct VirtualScan {
  float angle_min = 0, angle_max = 0, angle_increment = 0;  // rad
  float range_min = 0, range_max = 0;                       // m
  // Per beam: metres to the first canopy pixel; +inf when nothing within range_max; NaN when
  // the ray leaves the image (or its valid area) first, or for every beam when the origin is
  // inside or beside a canopy (4-neighbours: half under a crown) or on no-data.
  std::vector<float> ranges;
  int valid_beams = 0;             // finite ranges
  bool origin_in_canopy = false;   // the vehicle is hidden under a canopy: all NaN
};

// Each beam measured on a plane of its own while the mask shows one plane (a camera's frame
// resampled onto one plane, camera_scan.h): through the camera's centre, beam b's plane appears
// on the mask's scaled by scale[b] about the camera's nadir, so the beam starts at
// nadir + (origin - nadir) * scale[b] and walks scale[b] mask pixels per pixel of range.
struct BeamPlanes {
  cv::Point2d nadir_px;        // the camera's nadir in the mask's pixels
  std::vector<double> scale;   // per beam, > 0: (height - mask plane) / (height - beam's plane)
};

class VirtualScanner {
 public:
  // Throws std::invalid_argument on beams < 1, non-finite or inconsistent ranges.
  explicit VirtualScanner(const VirtualScanParams& params = {});

  // mask: CV_8UC1, non-zero = canopy. origin_px: the vehicle's pixel (x right, y down; pixel
  // centres at integer coordinates). valid (optional, CV_8UC1 like mask, non-zero = valid): a
  // ray entering no-data ends there as if it left the image (NaN), and a vehicle on no-data sees
  // nothing. Throws std::invalid_argument on an empty or non-8-bit mask, a valid mask of another
  // size, a non-positive scale or an origin outside the image.
  // heading: the robot's, rad counter-clockwise from the image's x axis (y up).
  VirtualScan scan(const cv::Mat& mask, cv::Point2d origin_px, double metres_per_pixel,
                   const cv::Mat& valid = cv::Mat(), double heading = 0) const;

  // The same with each beam on its own plane. A beam whose start lies in a canopy or off the
  // mask is NaN. Throws as scan does, and on a scale per beam that is missing or not positive.
  VirtualScan scan(const cv::Mat& mask, cv::Point2d origin_px, double metres_per_pixel, const cv::Mat& valid,
                   double heading, const BeamPlanes& planes) const;

  // The scan of a vehicle that is not visible (hidden, not detected): every beam NaN.
  VirtualScan invalidScan() const;

  const VirtualScanParams& params() const { return params_; }
  // Beam i's angle (rad, counter-clockwise, in the robot's frame).
  double angle(int i) const { return angle_min_ + i * increment_; }

 private:
  VirtualScan cast(const cv::Mat& mask, cv::Point2d origin_px, double metres_per_pixel, const cv::Mat& valid,
                   double heading, const BeamPlanes* planes) const;

  VirtualScanParams params_;
  double angle_min_, increment_;
  std::vector<double> cos_, sin_;
};

}  // namespace canopy_mcl
