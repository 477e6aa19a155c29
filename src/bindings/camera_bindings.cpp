#include "camera_bindings.h"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <opencv2/imgproc.hpp>

#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "canopy_mcl/camera_ground.h"
#include "canopy_mcl/camera_scan.h"
#include "ndarray_mat.h"
#include "without_gil.h"

namespace py = pybind11;

namespace canopy_mcl::bindings {
namespace {

using FloatArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using ImageArray = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;

cv::Matx33d toMatx(const FloatArray& a, const char* what) {
  if (a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3)
    throw std::invalid_argument(std::string(what) + " must be 3 x 3");
  cv::Matx33d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = a.at(i, j);
  return m;
}

FloatArray fromMatx(const cv::Matx33d& m) {
  FloatArray a({3, 3});
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) a.mutable_at(i, j) = m(i, j);
  return a;
}

using FloatField = py::array_t<float, py::array::c_style | py::array::forcecast>;

cv::Mat floatMat(const FloatField& a, const char* what) {
  const auto info = a.request();
  if (info.ndim != 2) throw std::invalid_argument(std::string("TopViewWorld: ") + what + " must be (H, W) float32");
  return cv::Mat(static_cast<int>(info.shape[0]), static_cast<int>(info.shape[1]), CV_32FC1, info.ptr).clone();
}

py::object optionalPoint(const std::optional<cv::Point2d>& p) {
  return p ? py::object(py::make_tuple(p->x, p->y)) : py::object(py::none());
}

// The camera, its pose, and the rays between pixels and the world.
void bindCameraModel(py::module_& m) {
  py::class_<PinholeCamera>(m, "PinholeCamera",
                            "A pinhole camera with plumb_bob distortion (sensor_msgs/CameraInfo's K and D).")
      .def(py::init([](int width, int height, const FloatArray& K, std::vector<double> D) {
             PinholeCamera c;
             c.width = width, c.height = height, c.K = toMatx(K, "K"), c.D = std::move(D);
             c.check();
             return c;
           }),
           py::arg("width"), py::arg("height"), py::arg("K"), py::arg("D") = std::vector<double>{})
      .def_static("with_field_of_view", &PinholeCamera::withFieldOfView, py::arg("width"), py::arg("height"),
                  py::arg("horizontal_fov"), py::arg("D") = std::vector<double>{},
                  "Square pixels, the principal point at the centre, horizontal_fov in rad.")
      .def_readonly("width", &PinholeCamera::width)
      .def_readonly("height", &PinholeCamera::height)
      .def_property_readonly("K", [](const PinholeCamera& c) { return fromMatx(c.K); })
      .def_readonly("D", &PinholeCamera::D);
  py::class_<CameraPose>(m, "CameraPose", "A camera's pose in the world (ENU, the ground at z = 0).")
      .def(py::init([](const FloatArray& rotation, const std::vector<double>& position) {
             if (position.size() != 3) throw std::invalid_argument("position must have 3 values");
             CameraPose p;
             p.rotation = toMatx(rotation, "rotation");
             p.position = cv::Vec3d(position[0], position[1], position[2]);
             return p;
           }),
           py::arg("rotation"), py::arg("position"))
      .def_property_readonly("rotation", [](const CameraPose& p) { return fromMatx(p.rotation); },
                             "world from the optical frame (x right, y down, z along the axis)")
      .def_property_readonly("position", [](const CameraPose& p) {
        return std::vector<double>{p.position[0], p.position[1], p.position[2]};
      });
  m.def("nadir_camera", &nadirCamera, py::arg("x"), py::arg("y"), py::arg("height"), py::arg("yaw"),
        py::arg("tilt_x") = 0.0, py::arg("tilt_y") = 0.0,
        "A camera at (x, y, height) looking down, the image's x axis along yaw (rad from east), turned by "
        "tilt_x about its x axis and then tilt_y about its y axis.");
  m.def(
      "ground_point",
      [](const PinholeCamera& c, const CameraPose& p, std::pair<double, double> px, double plane_z) {
        return optionalPoint(groundPoint(c, p, {px.first, px.second}, plane_z));
      },
      py::arg("camera"), py::arg("pose"), py::arg("pixel"), py::arg("plane_z") = 0.0,
      "World (x, y) where the pixel's ray meets the plane z = plane_z, or None.");
  m.def(
      "image_point",
      [](const PinholeCamera& c, const CameraPose& p, std::tuple<double, double, double> w) {
        return optionalPoint(imagePoint(c, p, {std::get<0>(w), std::get<1>(w), std::get<2>(w)}));
      },
      py::arg("camera"), py::arg("pose"), py::arg("world"), "The pixel (u, v) that sees the world point, or None.");
}

// Frames onto the ground, and the virtual scans a camera front end casts on them.
void bindGroundProjection(py::module_& m) {
  py::class_<GroundPatch>(m, "GroundPatch", "A camera's image resampled onto a horizontal plane, north-up.")
      .def_property_readonly("image", [](const GroundPatch& g) { return toArray(g.image); })
      .def_property_readonly("valid", [](const GroundPatch& g) { return toArray(g.valid); },
                             "uint8, 255 where the camera sees the cell")
      .def_property_readonly("corner", [](const GroundPatch& g) { return py::make_tuple(g.corner.x, g.corner.y); },
                             "world x, y of the top-left cell's centre")
      .def_readonly("metres_per_pixel", &GroundPatch::metres_per_pixel);
  m.def(
      "project_to_ground",
      [](const ImageArray& image, const PinholeCamera& c, const CameraPose& p, std::pair<double, double> centre,
         double half_width_m, double metres_per_pixel, double plane_z, bool nearest) {
        const cv::Mat img = matView(image, "project_to_ground");
        return withoutGil([&] {
          return projectToGround(img, c, p, {centre.first, centre.second}, half_width_m, metres_per_pixel, plane_z,
                                 nearest ? cv::INTER_NEAREST : cv::INTER_LINEAR);
        });
      },
      py::arg("image"), py::arg("camera"), py::arg("pose"), py::arg("centre"), py::arg("half_width_m"),
      py::arg("metres_per_pixel"), py::arg("plane_z") = 0.0, py::arg("nearest") = false,
      "The image resampled onto the plane z = plane_z: a north-up square around centre (world x, y), a "
      "GroundPatch. nearest: for masks.");
  m.attr("DEFAULT_CANOPY_HEIGHT") = kDefaultCanopyHeight;
  m.attr("DEFAULT_CANOPY_RELIEF") = kDefaultCanopyRelief;
  m.def(
      "camera_scan_window",
      [](const PinholeCamera& c, const CameraPose& p, std::pair<double, double> vehicle_px, double canopy_height,
         double canopy_relief) {
        const cv::Rect w = cameraScanWindow(c, p, {vehicle_px.first, vehicle_px.second},
                                            VirtualScanner{}.params().range_max + kScanWindowMarginM,
                                            ReliefPlanes{canopy_height, canopy_relief});
        return w.empty() ? py::object(py::none()) : py::object(py::make_tuple(w.x, w.y, w.width, w.height));
      },
      py::arg("camera"), py::arg("pose"), py::arg("vehicle_px"), py::arg("canopy_height") = kDefaultCanopyHeight,
      py::arg("canopy_relief") = kDefaultCanopyRelief,
      "The pixels (x, y, width, height) of a frame that camera_scan reads (its planes' patches around the "
      "vehicle), or None when the vehicle pixel's ray misses the ground.");
  m.def(
      "camera_scan",
      [](const ImageArray& image, const PinholeCamera& c, const CameraPose& p, std::pair<double, double> vehicle_px,
         double heading, double metres_per_pixel, double canopy_height, double canopy_relief) {
        const cv::Mat bgr = matView(image, "camera_scan");
        const VirtualScan scan = withoutGil([&] {
          return cameraScan(bgr, c, p, {vehicle_px.first, vehicle_px.second}, heading, metres_per_pixel,
                            ReliefPlanes{canopy_height, canopy_relief}, CanopyExtractorParams{}, VirtualScanner{});
        });
        return py::array_t<float>(static_cast<py::ssize_t>(scan.ranges.size()), scan.ranges.data());
      },
      py::arg("image"), py::arg("camera"), py::arg("pose"), py::arg("vehicle_px"), py::arg("heading"),
      py::arg("metres_per_pixel"), py::arg("canopy_height") = kDefaultCanopyHeight,
      py::arg("canopy_relief") = kDefaultCanopyRelief,
      "A camera frame's virtual scan (the VirtualScanNodelet's camera front end, its defaults): the frame "
      "resampled around the vehicle's ground point, at metres_per_pixel, onto the planes canopy_height and "
      "beams towards the nadir on planes raised by canopy_relief (camera_scan.h), its canopies "
      "extracted and scanned from the vehicle heading `heading` (rad, ENU). The ranges (float32; all NaN when "
      "the pixel's ray misses the ground).");
}

// Synthetic frames: a camera's view of a top-view world.
void bindRendering(py::module_& m) {
  py::class_<TopViewWorld>(m, "TopViewWorld",
                           "A top-view world to render: an orthophoto, north-up, and the height above the ground of "
                           "what each pixel shows.")
      .def(py::init([](const ImageArray& bgr, const FloatField& height, std::pair<double, double> corner,
                       double metres_per_pixel, const std::optional<FloatField>& bottom,
                       const std::optional<ImageArray>& ground) {
             TopViewWorld w;
             w.bgr = matView(bgr, "TopViewWorld bgr").clone();
             w.height = floatMat(height, "height");
             if (bottom) w.bottom = floatMat(*bottom, "bottom");
             if (ground) w.ground = matView(*ground, "TopViewWorld ground").clone();
             w.corner = {corner.first, corner.second};
             w.metres_per_pixel = metres_per_pixel;
             prepareWorld(w);
             return w;
           }),
           py::arg("bgr"), py::arg("height"), py::arg("corner"), py::arg("metres_per_pixel"),
           py::arg("bottom") = py::none(), py::arg("ground") = py::none(),
           "bgr (H, W, 3) uint8 at metres_per_pixel, its top-left pixel's centre at corner (world x, y); height "
           "(H, W) float32, m above the ground; bottom (optional, like height): the crowns' undersides, which a ray "
           "may pass below; ground (optional, like bgr): the ground under the crowns.")
      .def_property_readonly("height", [](const TopViewWorld& w) {
        py::array_t<float> a({w.height.rows, w.height.cols});
        for (int r = 0; r < w.height.rows; ++r)
          std::copy(w.height.ptr<float>(r), w.height.ptr<float>(r) + w.height.cols, a.mutable_data(r, 0));
        return a;
      }, "the heights (a copy)");
  py::class_<ViewRenderer>(m, "ViewRenderer", "A camera's view of a top-view world whose crowns stand above the ground.")
      .def(py::init<const PinholeCamera&>(), py::arg("camera"))
      .def(
          "render",
          [](const ViewRenderer& r, const TopViewWorld& world, const CameraPose& pose, std::vector<double> fill,
             std::optional<std::tuple<int, int, int, int>> window) {
            fill.resize(3, 0.0);
            cv::Rect drawn;
            if (window) {
              const auto [x, y, w, h] = *window;
              if (w <= 0 || h <= 0) throw std::invalid_argument("render: the window's width and height must be > 0");
              drawn = cv::Rect(x, y, w, h);
            }
            const cv::Mat out =
                withoutGil([&] { return r.render(world, pose, cv::Scalar(fill[0], fill[1], fill[2]), drawn); });
            return toArray(out);
          },
          py::arg("world"), py::arg("pose"), py::arg("fill") = std::vector<double>{0, 0, 0},
          py::arg("window") = py::none(),
          "The camera's view (BGR uint8, its size) of the world; rays that leave it show fill. window "
          "(x, y, width, height): only those pixels are rendered, the others show fill.");
}

}  // namespace

void bindCamera(py::module_& m) {
  // In this order: later signatures name the classes bound before them.
  bindCameraModel(m);
  bindGroundProjection(m);
  bindRendering(m);
}

}  // namespace canopy_mcl::bindings
