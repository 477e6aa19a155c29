// A camera's frame as a virtual scan: the frame resampled onto a plane above the ground around
// the vehicle (camera_ground.h), its canopies extracted there and scanned from the vehicle's
// point, as an orthophoto frame is. The VirtualScanNodelet's camera front end and the offline
// runner's camera flights both call it.
//
// Why a plane per beam: the map holds the crowns' widest outline, and a beam across or away from
// the camera's nadir sees it there (a crown's near side shows down to its widest part, its
// underside hidden beneath). A beam towards the nadir meets a crown's far side, which the camera
// sees over the crown's top: the outline leans out towards the vehicle the more, the more
// obliquely the camera looks. Beam b measures on the plane canopy_height + canopy_relief * slope *
// max(0, cos(b's bearing - the nadir's bearing)), slope the view's at the vehicle (its distance
// from the nadir over the camera's height, up to 1). Seen through the camera's centre, any plane
// is the frame's plane at canopy_height scaled about the nadir, so one resampled patch and one
// extraction serve every beam (VirtualScanner's BeamPlanes).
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
  double relief = kDefaultCanopyRelief;  // the far sides' plane this much higher at a 45-degree view
};

// A frame on the plane canopy_height around the vehicle, and where the camera stands over it.
struct CameraView {
  VehicleGroundView plane;    // reaching far enough for every beam's plane
  ReliefPlanes planes;
  double camera_height = 0;   // m above the ground
  cv::Point2d nadir_px;       // the camera's nadir in plane.patch's pixels
  double nadir_bearing = 0;   // rad, ENU: from the vehicle towards the camera's nadir
  double nadir_distance = 0;  // m
};

// None when the vehicle pixel's ray misses the ground. Throws std::invalid_argument as
// projectToGround does, and on planes below the ground or up to the camera.
std::optional<CameraView> cameraView(const cv::Mat& bgr, const PinholeCamera& camera, const CameraPose& pose,
                                     cv::Point2d vehicle_pixel, double reach_m, double metres_per_pixel,
                                     const ReliefPlanes& planes);

struct GroundViewScan {
  CanopyExtraction extraction;  // of the view's patch (for pictures and canopy lists)
  VirtualScan scan;             // from the vehicle, in the robot's frame, each beam on its plane
};

// The view's scan from the vehicle heading `heading` (rad, ENU: the patch is north-up).
GroundViewScan scanCameraView(const CameraView& view, double heading, const CanopyExtractorParams& extractor,
                              const VirtualScanner& scanner);

// The pixels of a frame that its scan reads (the view's patch and a margin for interpolation;
// clipped to the frame; empty when the vehicle pixel's ray misses the ground): a renderer need
// make no more of the frame than this.
cv::Rect cameraScanWindow(const PinholeCamera& camera, const CameraPose& pose, cv::Point2d vehicle_pixel,
                          double reach_m, const ReliefPlanes& planes);

// Both: the scan of a frame; every beam NaN when the vehicle pixel's ray misses the ground.
VirtualScan cameraScan(const cv::Mat& bgr, const PinholeCamera& camera, const CameraPose& pose,
                       cv::Point2d vehicle_pixel, double heading, double metres_per_pixel, const ReliefPlanes& planes,
                       const CanopyExtractorParams& extractor, const VirtualScanner& scanner);

}  // namespace canopy_mcl
