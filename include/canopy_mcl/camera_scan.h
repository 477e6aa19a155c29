// A camera's frame as a virtual scan: the frame resampled onto the crowns' plane around the
// vehicle (camera_ground.h), its canopies extracted there and scanned from the vehicle's point,
// as an orthophoto frame is. The VirtualScanNodelet's camera front end and the offline runner's
// camera flights both call it.
#pragma once

#include <opencv2/core.hpp>

#include <optional>

#include "canopy_mcl/camera_ground.h"
#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/virtual_scanner.h"

namespace canopy_mcl {

struct GroundViewScan {
  CanopyExtraction extraction;  // of the view's patch
  VirtualScan scan;             // from the vehicle's pixel in it, in the robot's frame
};

// The view's canopies and their scan from the vehicle, the robot heading `heading` (rad, ENU:
// the patch is north-up). metres_per_pixel: the patch's.
GroundViewScan scanGroundView(const VehicleGroundView& view, double heading, const CanopyExtractorParams& extractor,
                              const VirtualScanner& scanner);

// The scan of a frame: the vehicle at `vehicle_pixel`, the patch at metres_per_pixel on the plane
// canopy_height; every beam NaN when the pixel's ray misses the ground.
VirtualScan cameraScan(const cv::Mat& bgr, const PinholeCamera& camera, const CameraPose& pose,
                       cv::Point2d vehicle_pixel, double heading, double metres_per_pixel, double canopy_height,
                       const CanopyExtractorParams& extractor, const VirtualScanner& scanner);

}  // namespace canopy_mcl
