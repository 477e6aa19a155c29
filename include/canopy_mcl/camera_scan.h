// A camera's frame as a virtual scan: the frame resampled onto planes above the ground around the
// vehicle (camera_ground.h), its canopies extracted there and scanned from the vehicle's point,
// as an orthophoto frame is. The VirtualScanNodelet's camera front end and the offline runner's
// camera flights both call it.
//
// Why three planes: a beam towards the camera's nadir meets the far side of a crown, which the
// camera sees over the crown's top (high, leaning out towards the vehicle); a beam away from the
// nadir meets a crown's near side, which the camera sees down to its foot (low). Each beam's
// ranges come from the plane of the side it meets: canopy_height + canopy_relief towards the
// nadir, canopy_height - canopy_relief away from it, canopy_height across (the crowns' widest part).
#pragma once

#include <opencv2/core.hpp>

#include <optional>

#include "canopy_mcl/camera_ground.h"
#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/virtual_scanner.h"

namespace canopy_mcl {

inline constexpr double kDefaultCanopyRelief = 1.0;  // m

struct ReliefPlanes {
  double height = kDefaultCanopyHeight;  // across: the crowns' widest part
  double relief = kDefaultCanopyRelief;  // the far sides this much higher, the near sides lower
};

// A frame's views around the vehicle on the three planes, and where the nadir lies from it.
struct CameraViews {
  VehicleGroundView towards, across, away;  // the planes of the sides a beam meets
  double nadir_bearing = 0;   // rad, ENU: from the vehicle towards the camera's nadir
  double nadir_distance = 0;  // m
};

// None when the vehicle pixel's ray misses the ground. Throws std::invalid_argument as
// projectToGround does, and on planes below the ground.
std::optional<CameraViews> cameraViews(const cv::Mat& bgr, const PinholeCamera& camera, const CameraPose& pose,
                                       cv::Point2d vehicle_pixel, double reach_m, double metres_per_pixel,
                                       const ReliefPlanes& planes);

struct GroundViewScan {
  CanopyExtraction extraction;  // of the `across` patch (for pictures and canopy lists)
  VirtualScan scan;             // from the vehicle, in the robot's frame, each beam from its plane
};

// The views' scan from the vehicle heading `heading` (rad, ENU: the patches are north-up).
GroundViewScan scanCameraViews(const CameraViews& views, double heading, const CanopyExtractorParams& extractor,
                               const VirtualScanner& scanner);

// The pixels of a frame that its scan reads (the three planes' patches around the vehicle, a
// margin for interpolation; clipped to the frame; empty when the vehicle pixel's ray misses the
// ground): a renderer or a cropper need make no more of the frame than this.
cv::Rect cameraScanWindow(const PinholeCamera& camera, const CameraPose& pose, cv::Point2d vehicle_pixel,
                          double reach_m, const ReliefPlanes& planes);

// Both: the scan of a frame; every beam NaN when the vehicle pixel's ray misses the ground.
VirtualScan cameraScan(const cv::Mat& bgr, const PinholeCamera& camera, const CameraPose& pose,
                       cv::Point2d vehicle_pixel, double heading, double metres_per_pixel, const ReliefPlanes& planes,
                       const CanopyExtractorParams& extractor, const VirtualScanner& scanner);

}  // namespace canopy_mcl
