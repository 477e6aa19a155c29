#include "canopy_mcl/camera_scan.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace canopy_mcl {
namespace {

// Nearer than this to the nadir the sides are seen from above: every beam on canopy_height.
constexpr double kNadirM = 1.0;

void checkPlanes(const ReliefPlanes& planes, double camera_height) {
  if (!(planes.height >= 0) || !(planes.relief >= 0) || !std::isfinite(planes.height + planes.relief))
    throw std::invalid_argument("camera scan: canopy_height and canopy_relief must be >= 0 and finite, got " +
                                std::to_string(planes.height) + " and " + std::to_string(planes.relief));
  if (!(planes.height + planes.relief < camera_height))
    throw std::invalid_argument("camera scan: the camera (" + std::to_string(camera_height) +
                                " m) must be above canopy_height + canopy_relief");
}

// The slope of the camera's view down to the vehicle (its horizontal distance over its height),
// up to 45 degrees: a far side's outline rises with it.
double viewSlope(double nadir_distance, double camera_height) {
  return std::min(1.0, nadir_distance / camera_height);
}

// How far the patch on canopy_height must reach for a beam on the highest plane to reach
// `reach_m` there: that plane is the patch's scaled by k about the nadir.
double patchReach(double reach_m, double nadir_distance, double camera_height, const ReliefPlanes& planes) {
  const double top = planes.relief * viewSlope(nadir_distance, camera_height);  // the highest beam plane's rise
  const double k = (camera_height - planes.height) / (camera_height - planes.height - top);
  return reach_m * k + nadir_distance * (k - 1);
}

}  // namespace

std::optional<CameraView> cameraView(const cv::Mat& bgr, const PinholeCamera& camera, const CameraPose& pose,
                                     cv::Point2d vehicle_pixel, double reach_m, double metres_per_pixel,
                                     const ReliefPlanes& planes) {
  checkPlanes(planes, pose.position[2]);
  const auto ground = groundPoint(camera, pose, vehicle_pixel, 0.0);  // the vehicle stands on the ground
  if (!ground) return std::nullopt;
  CameraView view;
  view.planes = planes;
  view.camera_height = pose.position[2];
  view.nadir_bearing = std::atan2(pose.position[1] - ground->y, pose.position[0] - ground->x);
  view.nadir_distance = std::hypot(pose.position[0] - ground->x, pose.position[1] - ground->y);
  const double reach = patchReach(reach_m, view.nadir_distance, view.camera_height, planes);
  view.plane = groundViewAt(bgr, camera, pose, *ground, reach, metres_per_pixel, planes.height);
  view.nadir_px = view.plane.patch.pixelOf({pose.position[0], pose.position[1]});
  return view;
}

GroundViewScan scanCameraView(const CameraView& view, double heading, const CanopyExtractorParams& extractor,
                              const VirtualScanner& scanner) {
  const GroundPatch& patch = view.plane.patch;
  GroundViewScan out;
  out.extraction = extractCanopies(patch.image, patch.metres_per_pixel, extractor, patch.valid);
  BeamPlanes beams;
  beams.nadir_px = view.nadir_px;
  beams.scale.resize(scanner.params().beams, 1.0);
  if (view.nadir_distance >= kNadirM) {
    const double h = view.camera_height, z0 = view.planes.height;
    // the view's slope at the vehicle: a far side's outline rises with it (farSidePlane)
    const double slope = viewSlope(view.nadir_distance, h);
    for (size_t i = 0; i < beams.scale.size(); ++i) {
      const double towards = std::max(0.0, std::cos(heading + scanner.angle(static_cast<int>(i)) - view.nadir_bearing));
      beams.scale[i] = (h - z0) / (h - z0 - view.planes.relief * slope * towards);
    }
  }
  out.scan = scanner.scan(out.extraction.mask, view.plane.vehicle_px, patch.metres_per_pixel, patch.valid, heading,
                          beams);
  return out;
}

cv::Rect cameraScanWindow(const PinholeCamera& camera, const CameraPose& pose, cv::Point2d vehicle_pixel,
                          double reach_m, const ReliefPlanes& planes) {
  checkPlanes(planes, pose.position[2]);
  const auto ground = groundPoint(camera, pose, vehicle_pixel, 0.0);
  if (!ground) return {};
  const double reach = patchReach(reach_m, std::hypot(pose.position[0] - ground->x, pose.position[1] - ground->y),
                                  pose.position[2], planes);
  // The patch's outline through the lens: a distorted image of a square's boundary bounds the
  // image of the square.
  constexpr int kPerSide = 32;
  constexpr int kMarginPx = 3;  // bilinear sampling's neighbours, and rounding
  double x0 = camera.width, y0 = camera.height, x1 = -1, y1 = -1;
  for (int i = 0; i <= 4 * kPerSide; ++i) {
    const int side = i / kPerSide;
    const double f = 2.0 * (i % kPerSide) / kPerSide - 1.0;  // -1 .. 1 along the side
    const double dx = side == 0 ? f : side == 1 ? 1.0 : side == 2 ? -f : -1.0;
    const double dy = side == 0 ? -1.0 : side == 1 ? f : side == 2 ? 1.0 : -f;
    const auto px = imagePoint(camera, pose, {ground->x + dx * reach, ground->y + dy * reach, planes.height});
    if (!px) return {0, 0, camera.width, camera.height};  // behind the camera: all of it
    x0 = std::min(x0, px->x), y0 = std::min(y0, px->y), x1 = std::max(x1, px->x), y1 = std::max(y1, px->y);
  }
  const cv::Rect window(cv::Point(static_cast<int>(std::floor(x0)) - kMarginPx, static_cast<int>(std::floor(y0)) - kMarginPx),
                        cv::Point(static_cast<int>(std::ceil(x1)) + kMarginPx + 1, static_cast<int>(std::ceil(y1)) + kMarginPx + 1));
  return window & cv::Rect(0, 0, camera.width, camera.height);
}

VirtualScan cameraScan(const cv::Mat& bgr, const PinholeCamera& camera, const CameraPose& pose,
                       cv::Point2d vehicle_pixel, double heading, double metres_per_pixel, const ReliefPlanes& planes,
                       const CanopyExtractorParams& extractor, const VirtualScanner& scanner) {
  const double reach = scanner.params().range_max + kScanWindowMarginM;
  const auto view = cameraView(bgr, camera, pose, vehicle_pixel, reach, metres_per_pixel, planes);
  if (!view) return scanner.invalidScan();
  return scanCameraView(*view, heading, extractor, scanner).scan;
}

}  // namespace canopy_mcl
