#include "canopy_mcl/camera_scan.h"

namespace canopy_mcl {

GroundViewScan scanGroundView(const VehicleGroundView& view, double heading, const CanopyExtractorParams& extractor,
                              const VirtualScanner& scanner) {
  const GroundPatch& patch = view.patch;
  GroundViewScan out;
  out.extraction = extractCanopies(patch.image, patch.metres_per_pixel, extractor, patch.valid);
  out.scan = scanner.scan(out.extraction.mask, view.vehicle_px, patch.metres_per_pixel, patch.valid, heading);
  return out;
}

VirtualScan cameraScan(const cv::Mat& bgr, const PinholeCamera& camera, const CameraPose& pose,
                       cv::Point2d vehicle_pixel, double heading, double metres_per_pixel, double canopy_height,
                       const CanopyExtractorParams& extractor, const VirtualScanner& scanner) {
  const double reach = scanner.params().range_max + kScanWindowMarginM;
  const auto view = groundViewAround(bgr, camera, pose, vehicle_pixel, reach, metres_per_pixel, canopy_height);
  if (!view) return scanner.invalidScan();
  return scanGroundView(*view, heading, extractor, scanner).scan;
}

}  // namespace canopy_mcl
