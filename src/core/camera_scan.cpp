#include "canopy_mcl/camera_scan.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace canopy_mcl {
namespace {

// Beams within this of the bearing to the nadir meet a far side; within it of the opposite, a
// near side (a third of the circle each way; across in between).
constexpr double kSideCos = 0.5;
// Nearer than this to the nadir the sides are seen from above: every beam from `across`.
constexpr double kNadirM = 1.0;

}  // namespace

std::optional<CameraViews> cameraViews(const cv::Mat& bgr, const PinholeCamera& camera, const CameraPose& pose,
                                       cv::Point2d vehicle_pixel, double reach_m, double metres_per_pixel,
                                       const ReliefPlanes& planes) {
  if (!(planes.height - planes.relief >= 0) || !(planes.relief >= 0) || !std::isfinite(planes.height + planes.relief))
    throw std::invalid_argument("camera scan: canopy_height - canopy_relief must be >= 0 and both finite, got " +
                                std::to_string(planes.height) + " and " + std::to_string(planes.relief));
  const auto ground = groundPoint(camera, pose, vehicle_pixel, 0.0);  // the vehicle stands on the ground
  if (!ground) return std::nullopt;
  const auto view = [&](double plane) {
    return groundViewAt(bgr, camera, pose, *ground, reach_m, metres_per_pixel, plane);
  };
  CameraViews views;
  views.across = view(planes.height);
  views.towards = view(planes.height + planes.relief);
  views.away = view(planes.height - planes.relief);
  views.nadir_bearing = std::atan2(pose.position[1] - ground->y, pose.position[0] - ground->x);
  views.nadir_distance = std::hypot(pose.position[0] - ground->x, pose.position[1] - ground->y);
  return views;
}

GroundViewScan scanCameraViews(const CameraViews& views, double heading, const CanopyExtractorParams& extractor,
                               const VirtualScanner& scanner) {
  const auto scan = [&](const VehicleGroundView& v, CanopyExtraction* keep) {
    CanopyExtraction e = extractCanopies(v.patch.image, v.patch.metres_per_pixel, extractor, v.patch.valid);
    VirtualScan s = scanner.scan(e.mask, v.vehicle_px, v.patch.metres_per_pixel, v.patch.valid, heading);
    if (keep) *keep = std::move(e);
    return s;
  };
  GroundViewScan out;
  out.scan = scan(views.across, &out.extraction);
  if (views.nadir_distance < kNadirM || out.scan.origin_in_canopy) return out;
  const VirtualScan towards = scan(views.towards, nullptr), away = scan(views.away, nullptr);
  out.scan.valid_beams = 0;
  for (size_t i = 0; i < out.scan.ranges.size(); ++i) {
    const double c = std::cos(heading + scanner.angle(static_cast<int>(i)) - views.nadir_bearing);
    if (c > kSideCos) out.scan.ranges[i] = towards.ranges[i];
    else if (c < -kSideCos) out.scan.ranges[i] = away.ranges[i];
    out.scan.valid_beams += std::isfinite(out.scan.ranges[i]);
  }
  return out;
}

cv::Rect cameraScanWindow(const PinholeCamera& camera, const CameraPose& pose, cv::Point2d vehicle_pixel,
                          double reach_m, const ReliefPlanes& planes) {
  const auto ground = groundPoint(camera, pose, vehicle_pixel, 0.0);
  if (!ground) return {};
  // The patches' outlines through the lens: a distorted image of a square's boundary bounds the
  // image of the square.
  constexpr int kPerSide = 32;
  constexpr int kMarginPx = 3;  // bilinear sampling's neighbours, and rounding
  double x0 = camera.width, y0 = camera.height, x1 = -1, y1 = -1;
  for (const double z : {planes.height - planes.relief, planes.height, planes.height + planes.relief}) {
    for (int i = 0; i <= 4 * kPerSide; ++i) {
      const int side = i / kPerSide;
      const double f = 2.0 * (i % kPerSide) / kPerSide - 1.0;  // -1 .. 1 along the side
      const double dx = side == 0 ? f : side == 1 ? 1.0 : side == 2 ? -f : -1.0;
      const double dy = side == 0 ? -1.0 : side == 1 ? f : side == 2 ? 1.0 : -f;
      const auto px = imagePoint(camera, pose, {ground->x + dx * reach_m, ground->y + dy * reach_m, z});
      if (!px) return {0, 0, camera.width, camera.height};  // behind the camera: all of it
      x0 = std::min(x0, px->x), y0 = std::min(y0, px->y), x1 = std::max(x1, px->x), y1 = std::max(y1, px->y);
    }
  }
  const cv::Rect window(cv::Point(static_cast<int>(std::floor(x0)) - kMarginPx, static_cast<int>(std::floor(y0)) - kMarginPx),
                        cv::Point(static_cast<int>(std::ceil(x1)) + kMarginPx + 1, static_cast<int>(std::ceil(y1)) + kMarginPx + 1));
  return window & cv::Rect(0, 0, camera.width, camera.height);
}

VirtualScan cameraScan(const cv::Mat& bgr, const PinholeCamera& camera, const CameraPose& pose,
                       cv::Point2d vehicle_pixel, double heading, double metres_per_pixel, const ReliefPlanes& planes,
                       const CanopyExtractorParams& extractor, const VirtualScanner& scanner) {
  const double reach = scanner.params().range_max + kScanWindowMarginM;
  const auto views = cameraViews(bgr, camera, pose, vehicle_pixel, reach, metres_per_pixel, planes);
  if (!views) return scanner.invalidScan();
  return scanCameraViews(*views, heading, extractor, scanner).scan;
}

}  // namespace canopy_mcl
