#include "canopy_mcl/camera_ground.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace canopy_mcl {
namespace {

cv::Matx33d rotX(double a) {
  const double c = std::cos(a), s = std::sin(a);
  return {1, 0, 0, 0, c, -s, 0, s, c};
}

cv::Matx33d rotY(double a) {
  const double c = std::cos(a), s = std::sin(a);
  return {c, 0, s, 0, 1, 0, -s, 0, c};
}

// plumb_bob's distortion of a normalised point (OpenCV's model).
cv::Point2d distort(const std::vector<double>& d, double x, double y) {
  if (d.empty()) return {x, y};
  const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3], k3 = d.size() > 4 ? d[4] : 0.0;
  const double r2 = x * x + y * y, radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

// Normalised, undistorted points of pixels: iterated to 1e-10 (OpenCV's default of 5 iterations
// leaves a tenth of a pixel at a wide lens's corners).
template <class Point>
std::vector<Point> undistort(const PinholeCamera& c, const std::vector<Point>& pixels) {
  std::vector<Point> normal;
  cv::undistortPoints(pixels, normal, cv::Mat(c.K), c.D.empty() ? cv::Mat() : cv::Mat(c.D), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-10));
  return normal;
}

// The largest radius (normalised, undistorted) the image's border reaches: beyond it a distortion
// polynomial can fold far points back into the image, so nothing farther out is projected.
double maxRadius(const PinholeCamera& c) {
  std::vector<cv::Point2d> border;
  const double w = c.width - 1, h = c.height - 1;
  for (double f : {0.0, 0.5, 1.0})
    for (double g : {0.0, 0.5, 1.0}) border.emplace_back(f * w, g * h);
  double r = 0;
  for (const auto& p : undistort(c, border)) r = std::max(r, std::hypot(p.x, p.y));
  return 1.05 * r;
}

// The pixel that sees the camera-frame point (x, y, z), within the radius; false behind the camera
// or beyond it.
bool project(const PinholeCamera& c, double max_r2, const cv::Vec3d& pc, cv::Point2d& px) {
  if (!(pc[2] > 1e-9)) return false;
  const double x = pc[0] / pc[2], y = pc[1] / pc[2];
  if (x * x + y * y > max_r2) return false;
  const cv::Point2d d = distort(c.D, x, y);
  px = {c.K(0, 0) * d.x + c.K(0, 1) * d.y + c.K(0, 2), c.K(1, 1) * d.y + c.K(1, 2)};
  return true;
}

void requirePositive(double v, const char* what) {
  if (!(v > 0) || !std::isfinite(v))
    throw std::invalid_argument(std::string(what) + " must be positive and finite, got " + std::to_string(v));
}

void checkPose(const CameraPose& pose) {
  for (int i = 0; i < 9; ++i)
    if (!std::isfinite(pose.rotation.val[i])) throw std::invalid_argument("camera pose: the rotation is not finite");
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(pose.position[i])) throw std::invalid_argument("camera pose: the position is not finite");
}

// Bilinear BGR at a world pixel (x right, y down), false outside.
bool sampleBgr(const cv::Mat& bgr, double x, double y, cv::Vec3b& out) {
  if (!(x >= -0.5 && y >= -0.5 && x <= bgr.cols - 0.5 && y <= bgr.rows - 0.5)) return false;
  const double cx = std::clamp(x, 0.0, bgr.cols - 1.0), cy = std::clamp(y, 0.0, bgr.rows - 1.0);
  const int x0 = std::min(static_cast<int>(cx), bgr.cols - 2 < 0 ? 0 : bgr.cols - 2);
  const int y0 = std::min(static_cast<int>(cy), bgr.rows - 2 < 0 ? 0 : bgr.rows - 2);
  const int x1 = std::min(x0 + 1, bgr.cols - 1), y1 = std::min(y0 + 1, bgr.rows - 1);
  const double fx = cx - x0, fy = cy - y0;
  const cv::Vec3b &a = bgr.at<cv::Vec3b>(y0, x0), &b = bgr.at<cv::Vec3b>(y0, x1), &c = bgr.at<cv::Vec3b>(y1, x0),
                  &d = bgr.at<cv::Vec3b>(y1, x1);
  for (int k = 0; k < 3; ++k)
    out[k] = cv::saturate_cast<uint8_t>((1 - fy) * ((1 - fx) * a[k] + fx * b[k]) + fy * ((1 - fx) * c[k] + fx * d[k]));
  return true;
}

}  // namespace

PinholeCamera PinholeCamera::withFieldOfView(int width, int height, double horizontal_fov, std::vector<double> D) {
  PinholeCamera c;
  c.width = width, c.height = height;
  const double f = 0.5 * width / std::tan(0.5 * horizontal_fov);
  c.K = cv::Matx33d(f, 0, 0.5 * (width - 1), 0, f, 0.5 * (height - 1), 0, 0, 1);
  c.D = std::move(D);
  c.check();
  return c;
}

void PinholeCamera::check() const {
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("camera: the image size must be positive, got " + std::to_string(width) + " x " +
                                std::to_string(height));
  for (int i = 0; i < 9; ++i)
    if (!std::isfinite(K.val[i])) throw std::invalid_argument("camera: K is not finite");
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0))
    throw std::invalid_argument("camera: the focal lengths (K[0], K[4]) must be positive");
  if (!(D.empty() || D.size() == 4 || D.size() == 5))
    throw std::invalid_argument("camera: plumb_bob's D has 5 values (k1, k2, p1, p2, k3), got " +
                                std::to_string(D.size()));
  for (double d : D)
    if (!std::isfinite(d)) throw std::invalid_argument("camera: D is not finite");
}

CameraPose nadirCamera(double x, double y, double height, double yaw, double tilt_x, double tilt_y) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  // columns: the image's x along yaw, its y (down the image) to the right of it, the axis down
  const cv::Matx33d nadir(c, s, 0, s, -c, 0, 0, 0, -1);
  CameraPose pose;
  pose.rotation = nadir * rotX(tilt_x) * rotY(tilt_y);
  pose.position = cv::Vec3d(x, y, height);
  return pose;
}

std::optional<cv::Point2d> imagePoint(const PinholeCamera& camera, const CameraPose& pose, const cv::Point3d& world) {
  camera.check();
  checkPose(pose);
  const cv::Vec3d pc = pose.rotation.t() * (cv::Vec3d(world.x, world.y, world.z) - pose.position);
  const double r = maxRadius(camera);
  cv::Point2d px;
  if (!project(camera, r * r, pc, px)) return std::nullopt;
  return px;
}

std::optional<cv::Point2d> groundPoint(const PinholeCamera& camera, const CameraPose& pose, cv::Point2d px,
                                       double plane_z) {
  camera.check();
  checkPose(pose);
  if (!std::isfinite(px.x) || !std::isfinite(px.y) || !std::isfinite(plane_z)) return std::nullopt;
  const std::vector<cv::Point2d> out = undistort(camera, std::vector<cv::Point2d>{px});
  const cv::Vec3d ray = pose.rotation * cv::Vec3d(out[0].x, out[0].y, 1.0);
  if (!(ray[2] < 0) || !(pose.position[2] > plane_z)) return std::nullopt;
  const double t = (plane_z - pose.position[2]) / ray[2];
  return cv::Point2d(pose.position[0] + t * ray[0], pose.position[1] + t * ray[1]);
}

GroundPatch projectToGround(const cv::Mat& image, const PinholeCamera& camera, const CameraPose& pose,
                            cv::Point2d centre, double half_width_m, double metres_per_pixel, double plane_z,
                            int interpolation) {
  camera.check();
  checkPose(pose);
  if (image.cols != camera.width || image.rows != camera.height)
    throw std::invalid_argument("projectToGround: the image is " + std::to_string(image.cols) + " x " +
                                std::to_string(image.rows) + ", the camera's " + std::to_string(camera.width) +
                                " x " + std::to_string(camera.height));
  requirePositive(half_width_m, "projectToGround: the half-width");
  requirePositive(metres_per_pixel, "projectToGround: the scale");
  if (!std::isfinite(centre.x) || !std::isfinite(centre.y) || !std::isfinite(plane_z))
    throw std::invalid_argument("projectToGround: the centre and the plane must be finite");
  const int half = static_cast<int>(std::lround(half_width_m / metres_per_pixel));
  if (half > 10000) throw std::invalid_argument("projectToGround: more than 20001 x 20001 cells asked");
  const int n = 2 * half + 1;
  GroundPatch patch;
  patch.metres_per_pixel = metres_per_pixel;
  patch.corner = {centre.x - half * metres_per_pixel, centre.y + half * metres_per_pixel};
  cv::Mat map_x(n, n, CV_32FC1), map_y(n, n, CV_32FC1);
  patch.valid = cv::Mat::zeros(n, n, CV_8UC1);
  const double r = maxRadius(camera), max_r2 = r * r;
  const cv::Matx33d to_camera = pose.rotation.t();
  for (int row = 0; row < n; ++row) {
    float* mx = map_x.ptr<float>(row);
    float* my = map_y.ptr<float>(row);
    uint8_t* ok = patch.valid.ptr<uint8_t>(row);
    const double y = patch.corner.y - row * metres_per_pixel;
    for (int col = 0; col < n; ++col) {
      const double x = patch.corner.x + col * metres_per_pixel;
      cv::Point2d px;
      const bool seen = project(camera, max_r2, to_camera * (cv::Vec3d(x, y, plane_z) - pose.position), px) &&
                        px.x >= -0.5 && px.y >= -0.5 && px.x < camera.width - 0.5 && px.y < camera.height - 0.5;
      mx[col] = seen ? static_cast<float>(px.x) : -1.0f;
      my[col] = seen ? static_cast<float>(px.y) : -1.0f;
      ok[col] = seen ? 255 : 0;
    }
  }
  cv::remap(image, patch.image, map_x, map_y, interpolation, cv::BORDER_CONSTANT, cv::Scalar());
  return patch;
}

std::optional<VehicleGroundView> groundViewAround(const cv::Mat& image, const PinholeCamera& camera,
                                                  const CameraPose& pose, cv::Point2d vehicle_pixel, double reach_m,
                                                  double metres_per_pixel, double canopy_height) {
  const auto ground = groundPoint(camera, pose, vehicle_pixel, 0.0);  // the vehicle stands on the ground
  if (!ground) return std::nullopt;
  return groundViewAt(image, camera, pose, *ground, reach_m, metres_per_pixel, canopy_height);
}

VehicleGroundView groundViewAt(const cv::Mat& image, const PinholeCamera& camera, const CameraPose& pose,
                               cv::Point2d vehicle_ground, double reach_m, double metres_per_pixel, double canopy_height) {
  VehicleGroundView view;
  view.patch = projectToGround(image, camera, pose, vehicle_ground, reach_m, metres_per_pixel, canopy_height);
  view.vehicle_px = view.patch.pixelOf(vehicle_ground);
  return view;
}

void prepareWorld(TopViewWorld& world) {
  if (world.height.empty() || world.height.type() != CV_32FC1)
    throw std::invalid_argument("prepareWorld: the world's heights must be CV_32FC1");
  cv::distanceTransform(world.height <= 0.0f, world.clearance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  const int side = 2 * kCeilingRadiusPx + 1;
  cv::dilate(world.height, world.ceiling, cv::getStructuringElement(cv::MORPH_RECT, {side, side}));
}

ViewRenderer::ViewRenderer(const PinholeCamera& camera) : camera_(camera) {
  camera_.check();
  std::vector<cv::Point2f> pixels;
  pixels.reserve(static_cast<size_t>(camera_.width) * camera_.height);
  for (int v = 0; v < camera_.height; ++v)
    for (int u = 0; u < camera_.width; ++u) pixels.emplace_back(static_cast<float>(u), static_cast<float>(v));
  const std::vector<cv::Point2f> normal = undistort(camera_, pixels);
  rays_.resize(normal.size());
  for (size_t i = 0; i < normal.size(); ++i) rays_[i] = cv::Vec3f(normal[i].x, normal[i].y, 1.0f);
}

cv::Mat ViewRenderer::render(const TopViewWorld& world, const CameraPose& pose, const cv::Scalar& fill,
                             const cv::Rect& window) const {
  checkPose(pose);
  if (world.bgr.empty() || world.bgr.type() != CV_8UC3)
    throw std::invalid_argument("ViewRenderer: the world's image must be 8-bit BGR (CV_8UC3)");
  if (world.height.type() != CV_32FC1 || world.height.size() != world.bgr.size())
    throw std::invalid_argument("ViewRenderer: the world's heights must be CV_32FC1 of its image's size");
  requirePositive(world.metres_per_pixel, "ViewRenderer: the world's scale");
  if (world.clearance.size() != world.height.size() || world.clearance.type() != CV_32FC1 ||
      world.ceiling.size() != world.height.size() || world.ceiling.type() != CV_32FC1)
    throw std::invalid_argument("ViewRenderer: the world is not prepared (prepareWorld)");
  if (!world.bottom.empty() && (world.bottom.type() != CV_32FC1 || world.bottom.size() != world.bgr.size()))
    throw std::invalid_argument("ViewRenderer: the world's undersides must be CV_32FC1 of its image's size");
  if (!world.ground.empty() && (world.ground.type() != CV_8UC3 || world.ground.size() != world.bgr.size()))
    throw std::invalid_argument("ViewRenderer: the ground under the world's crowns must be BGR of its image's size");
  const bool undersides = !world.bottom.empty();
  const cv::Mat& ground = world.ground.empty() ? world.bgr : world.ground;
  double lowest, highest;
  cv::minMaxLoc(world.height, &lowest, &highest);
  highest = std::max(highest, 0.0);
  if (!(pose.position[2] > highest))
    throw std::invalid_argument("ViewRenderer: the camera (" + std::to_string(pose.position[2]) +
                                " m) is not above the world's highest point (" + std::to_string(highest) + " m)");
  const cv::Vec3b background(cv::saturate_cast<uint8_t>(fill[0]), cv::saturate_cast<uint8_t>(fill[1]),
                             cv::saturate_cast<uint8_t>(fill[2]));
  cv::Mat out(camera_.height, camera_.width, CV_8UC3, cv::Scalar(background[0], background[1], background[2]));
  const cv::Rect all(0, 0, camera_.width, camera_.height);
  const cv::Rect drawn = window.empty() ? all : (window & all);
  const double mpp = world.metres_per_pixel, per_metre = 1.0 / mpp;
  const cv::Vec3d c = pose.position;
  const cv::Matx33d r = pose.rotation;
#pragma omp parallel for schedule(dynamic, 16)
  for (int v = drawn.y; v < drawn.y + drawn.height; ++v) {
    cv::Vec3b* row = out.ptr<cv::Vec3b>(v);
    for (int u = drawn.x; u < drawn.x + drawn.width; ++u) {
      const cv::Vec3f& ray = rays_[static_cast<size_t>(v) * camera_.width + u];
      const cv::Vec3d d = r * cv::Vec3d(ray[0], ray[1], ray[2]);
      if (!(d[2] < 0)) continue;
      const double t_top = (highest - c[2]) / d[2], t_ground = -c[2] / d[2];
      const double across = std::sqrt(d[0] * d[0] + d[1] * d[1]);  // a unit-scale ray: no overflow to guard
      // one world pixel across per step: each step tests the solid of the pixel it starts in
      // against the heights the ray passes through within it
      const double dt = across > 0 ? std::min(mpp / across, t_ground - t_top) : t_ground - t_top;
      const double cells_per_metre_down = dt > 0 ? 1.0 / (-d[2] * dt) : 0.0;
      // the ray in the world image's pixels: p(t) = p0 + t * dp
      const double px0 = (c[0] - world.corner.x) * per_metre, py0 = (world.corner.y - c[1]) * per_metre;
      const double dpx = d[0] * per_metre, dpy = -d[1] * per_metre;
      for (double t = t_top;;) {
        const double px = px0 + t * dpx, py = py0 + t * dpy, z = c[2] + t * d[2];
        const int ix = cvRound(px), iy = cvRound(py);  // one instruction, where lround is a call
        const bool inside = ix >= 0 && iy >= 0 && ix < world.bgr.cols && iy < world.bgr.rows;
        if (inside) {
          const double top = world.height.at<float>(iy, ix);
          const double bottom = undersides ? world.bottom.at<float>(iy, ix) : 0.0;
          const double z_next = c[2] + std::min(t + dt, t_ground) * d[2];
          if (top > 0 && z_next <= top && z >= bottom) {  // the ray passes through what stands here
            const double t_hit = z > top ? (top - c[2]) / d[2] : t;  // through its top, or its side
            sampleBgr(world.bgr, px0 + t_hit * dpx, py0 + t_hit * dpy, row[u]);
            break;
          }
        }
        if (t >= t_ground) {  // on the ground (under a crown's underside: the ground under crowns)
          if (inside) sampleBgr(world.height.at<float>(iy, ix) > 0 ? ground : world.bgr, px, py, row[u]);
          break;
        }
        // Further in one step where nothing can be met: across the open ground's clearance, or
        // while the ray stays above the highest point around it (within the ceiling's radius).
        double cells = 1;
        if (inside) {
          cells = std::max(cells, static_cast<double>(world.clearance.at<float>(iy, ix)) - 1.0);
          const double above = z - world.ceiling.at<float>(iy, ix);
          if (above > 0)
            cells = std::max(cells, std::min<double>(kCeilingRadiusPx - 1, std::floor(above * cells_per_metre_down)));
        }
        t = std::min(t + dt * cells, t_ground);
      }
    }
  }
  return out;
}

}  // namespace canopy_mcl
