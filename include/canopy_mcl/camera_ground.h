// A camera above the ground: where its pixels fall on a horizontal plane, the image resampled onto
// that plane (a ground patch at a chosen scale), and the view such a camera has of a top-view
// world whose crowns stand above the ground (for flights rendered as a UAV records them).
//
// Frames: the world is gravity-aligned, x east, y north, z up (REP 103's ENU), the ground the
// plane z = 0; the camera's optical frame is REP 103's (x right, y down, z forward along the axis).
// Intrinsics are sensor_msgs/CameraInfo's: K, and plumb_bob's D (k1, k2, p1, p2, k3), OpenCV's model.
//
// Why planes above the ground: a crown's outline is at its top, h above the ground. Projected onto
// z = 0 through a camera at height H, a point of it at horizontal distance d from the nadir lands
// d * h / (H - h) farther out than it stands (relief displacement: 1.6 m for a 4 m crown 10 m off
// nadir from 25 m, eight times the likelihood's sigma). Projected onto z = h, it lands where it
// stands, as an orthophoto map shows it.
#pragma once

#include <opencv2/core.hpp>

#include <optional>
#include <vector>

namespace canopy_mcl {

struct PinholeCamera {
  int width = 0, height = 0;       // pixels
  cv::Matx33d K = cv::Matx33d::eye();
  std::vector<double> D;           // plumb_bob (k1, k2, p1, p2[, k3]); empty: no distortion

  // A camera whose horizontal field of view is `horizontal_fov` (rad), square pixels, the
  // principal point at the image's centre.
  static PinholeCamera withFieldOfView(int width, int height, double horizontal_fov, std::vector<double> D = {});
  // Throws std::invalid_argument naming the problem: a non-positive size or focal length,
  // non-finite values, or D of another length than 0, 4 or 5.
  void check() const;
};

struct CameraPose {
  cv::Matx33d rotation = cv::Matx33d::eye();  // world from optical frame (its columns: the optical
                                              // x, y, z axes in the world)
  cv::Vec3d position;                         // m, world; position[2]: the height above the ground
};

// A camera at (x, y, height) looking down: with no tilt its optical axis points at the nadir and
// the image's x axis (its columns) along the world heading `yaw` (rad, counter-clockwise from
// east), so the image's top looks along yaw + pi/2. Tilt: the camera turned about its own x axis
// by `tilt_x` (the image's top away from the nadir for positive values) and then about its y axis
// by `tilt_y` (rad).
CameraPose nadirCamera(double x, double y, double height, double yaw, double tilt_x = 0, double tilt_y = 0);

// The world point (x, y) where pixel `px`'s ray meets the plane z = plane_z; none when the ray
// does not descend to it (a pixel above the horizon, or a camera below the plane).
std::optional<cv::Point2d> groundPoint(const PinholeCamera& camera, const CameraPose& pose, cv::Point2d px,
                                       double plane_z = 0);

// The pixel (distorted: where the image shows it) that sees the world point; none behind the camera.
std::optional<cv::Point2d> imagePoint(const PinholeCamera& camera, const CameraPose& pose, const cv::Point3d& world);

// A north-up patch of a plane (rows go south): cell (col, row) has its centre at world
// (corner.x + col * metres_per_pixel, corner.y - row * metres_per_pixel).
struct GroundPatch {
  cv::Mat image;                // the camera's image resampled onto the plane (the image's type)
  cv::Mat valid;                // CV_8UC1, 255 where the camera sees the cell
  cv::Point2d corner;           // world x, y of the top-left cell's centre
  double metres_per_pixel = 0;
  // The patch's pixel coordinates (x right, y down) of a world point.
  cv::Point2d pixelOf(cv::Point2d world) const {
    return {(world.x - corner.x) / metres_per_pixel, (corner.y - world.y) / metres_per_pixel};
  }
};

// The image resampled onto the plane z = plane_z, over the square of half-width `half_width_m`
// around `centre` (world x, y), at `metres_per_pixel`: each cell takes the image at the pixel that
// sees its centre (`interpolation`: cv::INTER_LINEAR for colour, cv::INTER_NEAREST for masks).
// Throws std::invalid_argument on an image of another size than the camera's, a bad camera, or a
// non-positive or non-finite scale or half-width.
GroundPatch projectToGround(const cv::Mat& image, const PinholeCamera& camera, const CameraPose& pose,
                            cv::Point2d centre, double half_width_m, double metres_per_pixel, double plane_z = 0,
                            int interpolation = 1 /* cv::INTER_LINEAR */);

// What a scan needs of a camera's frame: the frame resampled onto the plane of the crowns'
// outline (z = canopy_height) around the vehicle's ground point, north-up at the scan's scale,
// reaching `reach_m` on each side, and the vehicle's pixel in it. None when the vehicle pixel's
// ray does not reach the ground.
// The plane a camera's frames are resampled onto by default (m above the ground): the height of
// a crown's widest part, whose outline both the UAV's silhouette and the orthophoto map show
// (an olive's: 1-2 m; bench/camera_relief.py measures the choice).
inline constexpr double kDefaultCanopyHeight = 1.5;

struct VehicleGroundView {
  GroundPatch patch;
  cv::Point2d vehicle_px;  // in patch's pixels
};
std::optional<VehicleGroundView> groundViewAround(const cv::Mat& image, const PinholeCamera& camera,
                                                  const CameraPose& pose, cv::Point2d vehicle_pixel, double reach_m,
                                                  double metres_per_pixel, double canopy_height);
// The same around a vehicle whose ground point (world x, y) is known.
VehicleGroundView groundViewAt(const cv::Mat& image, const PinholeCamera& camera, const CameraPose& pose,
                               cv::Point2d vehicle_ground, double reach_m, double metres_per_pixel, double canopy_height);

// A top-view world to render: an orthophoto (north-up, as GroundPatch's grid) and the height above
// the ground of what each of its pixels shows (crowns; 0: the ground).
struct TopViewWorld {
  cv::Mat bgr;                  // CV_8UC3
  cv::Mat height;               // CV_32FC1 of bgr's size, m
  cv::Point2d corner;           // world x, y of the top-left pixel's centre
  double metres_per_pixel = 0;
  cv::Mat clearance;            // CV_32FC1: pixels to the nearest pixel above the ground, which a
                                // ray may cross in one step (prepareWorld; the renderer's)
  cv::Mat ceiling;              // CV_32FC1: the highest point within kCeilingRadiusPx pixels, m:
                                // a ray above it may cross that radius in one step (prepareWorld)
  // Optional: crowns with an underside. bottom (CV_32FC1, m) is the lowest point of what stands
  // over each pixel (a ray passing below it goes on), and ground (CV_8UC3) what the ground
  // under the crowns looks like there. Empty: what stands reaches down to the ground.
  cv::Mat bottom;
  cv::Mat ground;
};

// The world's clearance and ceiling, once: a ray over open ground, or above the crowns around
// it, then crosses them in a few steps.
constexpr int kCeilingRadiusPx = 8;
void prepareWorld(TopViewWorld& world);

// The camera's view of a top-view world, each pixel's ray marched down through the height field
// a world pixel at a time: it shows the first pixel whose solid (from its underside to its top)
// the ray passes through within that pixel, or the ground where it reaches it. Over open ground a
// step crosses the clearance, and above the crowns around it the ceiling's radius. A crown seen
// obliquely then stands out of the ground as it does in a low flight's frame (its top shifted
// outward, the ground behind it hidden); its sides take its top's colours. Rays that leave the
// world show `fill`. Rays are computed once per camera.
class ViewRenderer {
 public:
  explicit ViewRenderer(const PinholeCamera& camera);  // throws as PinholeCamera::check
  // Throws std::invalid_argument on an empty or non-BGR world, a height field of another size or
  // type, a non-positive scale, a world not prepared, or a camera not above its highest point.
  // Only the pixels inside `window` are rendered (all of them when it is empty); the others show `fill`.
  cv::Mat render(const TopViewWorld& world, const CameraPose& pose, const cv::Scalar& fill = {},
                 const cv::Rect& window = {}) const;
  const PinholeCamera& camera() const { return camera_; }

 private:
  PinholeCamera camera_;
  std::vector<cv::Vec3f> rays_;  // per pixel, row-major: the ray's direction in the optical frame (z = 1)
};

}  // namespace canopy_mcl
