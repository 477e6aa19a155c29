// canopy_mcl._core: the C++ core for the Python package (offline tools, tests, experiments).
#include <pybind11/stl.h>

#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/scale_calibration.h"
#include "canopy_mcl/vehicle_detector.h"
#include "canopy_mcl/virtual_scanner.h"
#include "ndarray_mat.h"

namespace py = pybind11;
using namespace canopy_mcl;
using bindings::matView;
using bindings::toArray;

namespace {

cv::Scalar toScalar(const std::vector<double>& v, const char* name) {
  if (v.size() != 3)
    throw std::invalid_argument(std::string(name) + " must have 3 values (H, S, V), got " +
                                std::to_string(v.size()));
  return {v[0], v[1], v[2]};
}

py::dict extract(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& image,
                 double metres_per_pixel, const std::string& mode,
                 const std::vector<double>& hsv_lower, const std::vector<double>& hsv_upper,
                 double min_canopy_area_m2, bool separate_touching) {
  const cv::Mat bgr = matView(image, "extract_canopies");
  CanopyExtractorParams p;
  p.mode = parseExtractionMode(mode);
  p.band.lower = toScalar(hsv_lower, "hsv_lower");
  p.band.upper = toScalar(hsv_upper, "hsv_upper");
  p.min_canopy_area_m2 = min_canopy_area_m2;
  p.separate_touching = separate_touching;
  CanopyExtraction result;
  {
    py::gil_scoped_release release;
    result = extractCanopies(bgr, metres_per_pixel, p);
  }
  py::list canopies;
  for (const auto& c : result.canopies) {
    py::array_t<int32_t> contour({static_cast<py::ssize_t>(c.contour.size()), py::ssize_t{2}});
    auto r = contour.mutable_unchecked<2>();
    for (size_t i = 0; i < c.contour.size(); ++i) {
      r(i, 0) = c.contour[i].x;
      r(i, 1) = c.contour[i].y;
    }
    py::dict d;
    d["contour"] = contour;
    d["area_m2"] = c.area_m2;
    d["centroid_px"] = py::make_tuple(c.centroid_px.x, c.centroid_px.y);
    canopies.append(d);
  }
  py::dict out;
  out["mask"] = toArray(result.mask);
  out["canopies"] = canopies;
  out["used_luminance"] = result.used_luminance;
  out["luminance_threshold"] = result.luminance_threshold;
  out["min_area_used_m2"] = result.min_area_used_m2;
  return out;
}

py::dict scan(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& mask,
              double origin_x, double origin_y, double metres_per_pixel, int beams,
              double range_min, double range_max) {
  const cv::Mat m = matView(mask, "virtual_scan");
  if (m.channels() != 1) throw std::invalid_argument("virtual_scan: mask must be (H, W) uint8");
  VirtualScanParams p;
  p.beams = beams;
  p.range_min = range_min;
  p.range_max = range_max;
  VirtualScan s;
  {
    py::gil_scoped_release release;
    s = VirtualScanner(p).scan(m, {origin_x, origin_y}, metres_per_pixel);
  }
  py::dict out;
  out["ranges"] = py::array_t<float>(static_cast<py::ssize_t>(s.ranges.size()), s.ranges.data());
  out["angle_min"] = s.angle_min;
  out["angle_max"] = s.angle_max;
  out["angle_increment"] = s.angle_increment;
  out["range_min"] = s.range_min;
  out["range_max"] = s.range_max;
  out["valid_beams"] = s.valid_beams;
  out["origin_in_canopy"] = s.origin_in_canopy;
  return out;
}

py::dict buildMap(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& mask,
                  double metres_per_pixel, const std::string& prefix) {
  const cv::Mat m = matView(mask, "build_canopy_map");
  if (m.channels() != 1) throw std::invalid_argument("build_canopy_map: mask must be (H, W) uint8");
  const CanopyMap map = buildCanopyMap(m, metres_per_pixel);
  if (!prefix.empty()) writeMapServerFiles(map, prefix);
  py::dict out;
  out["image"] = toArray(map.image);
  out["resolution"] = map.resolution;
  out["canopies"] = map.canopies;
  return out;
}

py::dict scale(const std::vector<std::pair<double, double>>& centroids, double row_spacing,
               double tree_spacing) {
  std::vector<cv::Point2d> c;
  for (const auto& p : centroids) c.emplace_back(p.first, p.second);
  const ScaleEstimate e = estimateScale(c, row_spacing, tree_spacing);
  py::dict out;
  out["metres_per_pixel"] = e.metres_per_pixel;
  out["tree_spacing_px"] = e.tree_spacing_px;
  out["row_spacing_px"] = e.row_spacing_px;
  out["row_direction"] = e.row_direction;
  return out;
}

py::object vehicle(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& image) {
  const auto v = detectVehicle(matView(image, "detect_vehicle"));
  if (!v) return py::none();
  return py::make_tuple(v->pixel.x, v->pixel.y);
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "canopy_mcl C++ core (canopy extraction; more to come)";
  const CanopyExtractorParams defaults;
  m.attr("PAPER_MIN_AREA_M2") = kPaperMinAreaM2;
  m.def("extract_canopies", &extract, py::arg("image"), py::arg("metres_per_pixel"),
        py::arg("mode") = std::string(toString(defaults.mode)),
        py::arg("hsv_lower") = std::vector<double>{defaults.band.lower[0], defaults.band.lower[1],
                                                   defaults.band.lower[2]},
        py::arg("hsv_upper") = std::vector<double>{defaults.band.upper[0], defaults.band.upper[1],
                                                   defaults.band.upper[2]},
        py::arg("min_canopy_area_m2") = defaults.min_canopy_area_m2,
        py::arg("separate_touching") = defaults.separate_touching,
        "Canopy extraction (paper Algorithm 1 or the adaptive 'auto' mode) on a BGR uint8 image. "
        "Returns a dict: mask (uint8, 255 = canopy), canopies (list of dicts: contour N x 2 px, "
        "area_m2, centroid_px), used_luminance, luminance_threshold, min_area_used_m2. "
        "min_canopy_area_m2 applies to paper mode; separate_touching splits touching crowns.");
  const VirtualScanParams scan_defaults;
  m.def("virtual_scan", &scan, py::arg("mask"), py::arg("origin_x"), py::arg("origin_y"),
        py::arg("metres_per_pixel"), py::arg("beams") = scan_defaults.beams,
        py::arg("range_min") = scan_defaults.range_min,
        py::arg("range_max") = scan_defaults.range_max,
        "Paper Algorithm 2: virtual canopy scan from origin (pixels, x right, y down) over a "
        "uint8 mask. Returns a dict with LaserScan fields: ranges (float32, m; inf no hit, NaN "
        "left the image or origin under a canopy), angle_min/max/increment, range_min/max, "
        "valid_beams, origin_in_canopy.");
  m.def("build_canopy_map", &buildMap, py::arg("mask"), py::arg("metres_per_pixel"),
        py::arg("prefix") = std::string(),
        "Canopy map (paper encoding) from a uint8 mask; writes PREFIX.pgm + PREFIX.yaml when "
        "prefix is given. Returns a dict: image, resolution, canopies.");
  m.def("estimate_scale", &scale, py::arg("centroids"), py::arg("row_spacing"),
        py::arg("tree_spacing"),
        "Metres per pixel from canopy centroids [(x, y) px] and the orchard's measured row and "
        "tree spacing (m): the mean of the two ratios, as the paper. Returns a dict.");
  m.def("detect_vehicle", &vehicle, py::arg("image"),
        "The UGV's purple marker in a BGR image: (x, y) pixel of the largest blob, or None.");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const std::runtime_error& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    }
  });
}
