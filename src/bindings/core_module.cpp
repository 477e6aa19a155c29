// canopy_mcl._core: the C++ core for the Python package (offline tools, tests, experiments).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <limits>
#include <pybind11/stl.h>

#include "canopy_mcl/amcl_interface.h"
#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/colour_calibration.h"
#include "canopy_mcl/canopy_map.h"
#include "canopy_mcl/errors.h"
#include "canopy_mcl/extractor_params.h"
#include "canopy_mcl/localizer.h"
#include "canopy_mcl/path_planner.h"
#include "canopy_mcl/scale_calibration.h"
#include "canopy_mcl/simulated_run.h"
#include "canopy_mcl/vehicle_detector.h"
#include "canopy_mcl/virtual_scanner.h"
#include "camera_bindings.h"
#include "columns_csv.h"
#include "ndarray_mat.h"
#include "without_gil.h"

namespace py = pybind11;
using namespace canopy_mcl;
using bindings::matView;
using bindings::toArray;
using bindings::withoutGil;

namespace {

cv::Scalar toScalar(const std::vector<double>& v, const char* name) {
  if (v.size() != 3)
    throw std::invalid_argument(std::string(name) + " must have 3 values (H, S, V), got " +
                                std::to_string(v.size()));
  return {v[0], v[1], v[2]};
}

// The auto mode's settings by name, for research on the extraction (extract_canopies(options=)).
void setAutoOptions(CanopyExtractorParams& p, const py::dict& options) {
  for (const auto& item : options) {
    const std::string name = py::str(item.first);
    const ExtractorParamInfo* e = findExtractorParam(name);
    if (!e) throw std::invalid_argument("extract_canopies: unknown option '" + name + "'");
    setExtractorParam(p, *e, py::cast<double>(item.second));
  }
}

// One dict per entry of a table, as row makes it.
template <class Table, class Row>
py::list dictsOf(const Table& table, Row row) {
  py::list out;
  for (const auto& e : table) out.append(row(e));
  return out;
}

// The extraction's parameter table, one dict per parameter (docs/parameters.md is generated from it).
py::list extractorParameters() {
  const CanopyExtractorParams defaults;
  return dictsOf(extractorParamTable(), [&](const auto& e) {
    py::dict d;
    d["name"] = e.name, d["kind"] = "float", d["default"] = defaults.*e.field;
    d["min"] = e.min, d["max"] = e.max, d["min_open"] = e.min_open, d["max_open"] = e.max_open;
    d["unit"] = e.unit, d["description"] = e.description;
    return d;
  });
}

// An extraction as Python sees it: its images as arrays, made once.
struct PyExtraction {
  py::array mask, trees, valid;
  py::list canopies;  // of DetectedCanopy
  double valid_area_m2, min_area_used_m2, vegetation_threshold, crown_radius_m;
  bool soil_hue_used;
};

PyExtraction toPython(const CanopyExtraction& r) {
  py::list canopies;
  for (const DetectedCanopy& c : r.canopies) canopies.append(py::cast(c));
  return {toArray(r.mask),     toArray(r.trees),    toArray(r.valid),          canopies,
          r.valid_area_m2,     r.min_area_used_m2, r.vegetation_threshold,     r.crown_radius_m,
          r.soil_hue_used};
}

py::array_t<int32_t> contourArray(const std::vector<cv::Point>& contour) {
  py::array_t<int32_t> out({static_cast<py::ssize_t>(contour.size()), py::ssize_t{2}});
  auto r = out.mutable_unchecked<2>();
  for (size_t i = 0; i < contour.size(); ++i) r(i, 0) = contour[i].x, r(i, 1) = contour[i].y;
  return out;
}

void bindExtractionResult(py::module_& m) {
  py::class_<DetectedCanopy>(m, "DetectedCanopy", "One canopy of an extraction (auto mode: one tree's crown).")
      .def_property_readonly("contour", [](const DetectedCanopy& c) { return contourArray(c.contour); },
                             "(N, 2) int32 pixels (x, y) of its outline")
      .def_readonly("area_m2", &DetectedCanopy::area_m2)
      .def_property_readonly("centroid_px", [](const DetectedCanopy& c) {
        return py::make_tuple(c.centroid_px.x, c.centroid_px.y);
      })
      .def_property_readonly(
          "position_px", [](const DetectedCanopy& c) { return py::make_tuple(c.position_px.x, c.position_px.y); },
          "the tree's place (where the trunk reference draws its trunk)");
  py::class_<PyExtraction>(m, "CanopyExtraction", "What extract_canopies found in an image.")
      .def_readonly("mask", &PyExtraction::mask, "uint8, 255 = canopy area (maps, scans)")
      .def_readonly("trees", &PyExtraction::trees, "uint8, 255 = crowns, one 8-connected component per tree")
      .def_readonly("valid", &PyExtraction::valid, "uint8, 255 = the image's valid area")
      .def_readonly("canopies", &PyExtraction::canopies, "DetectedCanopy, one per tree (paper mode: per contour)")
      .def_readonly("valid_area_m2", &PyExtraction::valid_area_m2)
      .def_readonly("min_area_used_m2", &PyExtraction::min_area_used_m2)
      .def_readonly("vegetation_threshold", &PyExtraction::vegetation_threshold, "auto mode's Otsu threshold")
      .def_readonly("crown_radius_m", &PyExtraction::crown_radius_m)
      .def_readonly("soil_hue_used", &PyExtraction::soil_hue_used);
}

PyExtraction extract(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& image,
                 double metres_per_pixel, const std::string& mode,
                 const std::vector<double>& hsv_lower, const std::vector<double>& hsv_upper,
                 double min_canopy_area_m2, bool separate_touching, const py::object& valid_arg,
                 const py::dict& options, const std::string& soil_hue) {
  const cv::Mat bgr = matView(image, "extract_canopies");
  cv::Mat valid;
  py::array_t<uint8_t, py::array::c_style | py::array::forcecast> valid_array;
  if (!valid_arg.is_none()) {
    valid_array = py::cast<py::array_t<uint8_t, py::array::c_style | py::array::forcecast>>(valid_arg);
    valid = matView(valid_array, "extract_canopies valid");
  }
  CanopyExtractorParams p;
  setAutoOptions(p, options);
  p.mode = parseExtractionMode(mode);
  p.soil_hue = parseSoilHueRule(soil_hue);
  p.band.lower = toScalar(hsv_lower, "hsv_lower");
  p.band.upper = toScalar(hsv_upper, "hsv_upper");
  p.min_canopy_area_m2 = min_canopy_area_m2;
  p.separate_touching = separate_touching;
  const CanopyExtraction result = withoutGil([&] { return extractCanopies(bgr, metres_per_pixel, p, valid); });
  return toPython(result);
}

using U8Array = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;

cv::Mat optionalMask(const py::object& arg, U8Array& keep, const char* what) {
  if (arg.is_none()) return cv::Mat();
  keep = py::cast<U8Array>(arg);
  return matView(keep, what);
}

py::array_t<uint8_t> applyColourCurves(const U8Array& image, const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& curves,
                                       const py::object& valid_arg) {
  U8Array valid_array;
  const cv::Mat bgr = matView(image, "apply_colour_curves");
  const cv::Mat valid = optionalMask(valid_arg, valid_array, "apply_colour_curves valid");
  if (curves.ndim() != 2 || curves.shape(0) != 3 || curves.shape(1) != 256)
    throw std::invalid_argument("apply_colour_curves: curves must be a (3, 256) array");
  ColourCalibration c;
  const auto r = curves.unchecked<2>();
  for (int k = 0; k < 3; ++k)
    for (int v = 0; v < 256; ++v) c.curve[k][v] = r(k, v);
  const cv::Mat out = withoutGil([&] { return applyColourCalibration(bgr, c, valid); });
  return toArray(out);
}

py::array_t<uint8_t> colourCurves(const U8Array& image, const U8Array& reference, const py::object& valid_arg,
                                  const py::object& reference_valid_arg) {
  U8Array valid_array, reference_valid_array;
  const cv::Mat bgr = matView(image, "colour_curves"), ref = matView(reference, "colour_curves reference");
  const cv::Mat valid = optionalMask(valid_arg, valid_array, "colour_curves valid");
  const cv::Mat ref_valid = optionalMask(reference_valid_arg, reference_valid_array, "colour_curves reference_valid");
  const ColourCalibration c = withoutGil([&] { return calibrateColours(bgr, valid, ref, ref_valid); });
  py::array_t<uint8_t> out({3, 256});
  auto r = out.mutable_unchecked<2>();
  for (int k = 0; k < 3; ++k)
    for (int v = 0; v < 256; ++v) r(k, v) = c.curve[k][v];
  return out;
}

PyExtraction extractAround(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& image, double u,
                       double v, double reach_px, double metres_per_pixel) {
  const cv::Mat bgr = matView(image, "extract_canopies_around");
  const CanopyExtraction result =
      withoutGil([&] { return extractCanopiesAround(bgr, {u, v}, reach_px, metres_per_pixel); });
  return toPython(result);
}

py::dict scan(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& mask,
              double origin_x, double origin_y, double metres_per_pixel, int beams,
              double range_min, double range_max, const py::object& valid_arg, double heading) {
  const cv::Mat m = matView(mask, "virtual_scan");
  if (m.channels() != 1) throw std::invalid_argument("virtual_scan: mask must be (H, W) uint8");
  cv::Mat valid;
  py::array_t<uint8_t, py::array::c_style | py::array::forcecast> valid_array;
  if (!valid_arg.is_none()) {
    valid_array = py::cast<py::array_t<uint8_t, py::array::c_style | py::array::forcecast>>(valid_arg);
    valid = matView(valid_array, "virtual_scan valid");
  }
  VirtualScanParams p;
  p.beams = beams;
  p.range_min = range_min;
  p.range_max = range_max;
  const VirtualScan s =
      withoutGil([&] { return VirtualScanner(p).scan(m, {origin_x, origin_y}, metres_per_pixel, valid, heading); });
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

Georeference toGeoreference(const py::object& g) {
  if (g.is_none()) return {};
  const py::dict d = py::cast<py::dict>(g);
  return {py::cast<std::string>(d["crs"]), py::cast<double>(d["easting"]), py::cast<double>(d["northing"]),
          d.contains("yaw") ? py::cast<double>(d["yaw"]) : 0.0};
}

py::object fromGeoreference(const Georeference& g) {
  if (!g.valid()) return py::none();
  py::dict d;
  d["crs"] = g.crs, d["easting"] = g.easting, d["northing"] = g.northing, d["yaw"] = g.yaw;
  return std::move(d);
}

py::dict loadMap(const std::string& yaml) {
  const CanopyMap map = loadMapServerFiles(yaml);
  py::dict out;
  out["image"] = toArray(map.image);
  out["resolution"] = map.resolution;
  out["origin"] = py::make_tuple(map.origin_x, map.origin_y, map.origin_yaw);
  out["georeference"] = fromGeoreference(map.georeference);
  return out;
}

py::dict buildMap(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& mask,
                  double metres_per_pixel, const std::string& prefix, const py::object& valid_arg,
                  const py::object& georeference) {
  const cv::Mat m = matView(mask, "build_canopy_map");
  if (m.channels() != 1) throw std::invalid_argument("build_canopy_map: mask must be (H, W) uint8");
  cv::Mat valid;
  py::array_t<uint8_t, py::array::c_style | py::array::forcecast> valid_array;
  if (!valid_arg.is_none()) {
    valid_array = py::cast<py::array_t<uint8_t, py::array::c_style | py::array::forcecast>>(valid_arg);
    valid = matView(valid_array, "build_canopy_map valid");
  }
  CanopyMap map = buildCanopyMap(m, metres_per_pixel, 3, valid);
  map.georeference = toGeoreference(georeference);
  if (!prefix.empty()) writeMapServerFiles(map, prefix);
  py::dict out;
  out["image"] = toArray(map.image);
  out["resolution"] = map.resolution;
  out["canopies"] = map.canopies;
  return out;
}

py::array_t<int8_t> occupancy(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& map_image) {
  CanopyMap map;
  map.image = matView(map_image, "occupancy_data");
  if (map.image.channels() != 1) throw std::invalid_argument("occupancy_data: the map image must be (H, W) uint8");
  const std::vector<int8_t> data = toOccupancyData(map);
  return py::array_t<int8_t>(static_cast<py::ssize_t>(data.size()), data.data());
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
  return py::make_tuple(v->pixel.x, v->pixel.y, v->heading, v->axis);
}

// LocalizerParams from a dict of amcl-named keys; unknown keys are an error (typos must not be
// silently ignored).
// A Python value as the parameter table takes it (which refuses a bool for a number and a number
// for a bool); None, lists... are refused by name.
ParamValue paramValue(const std::string& name, const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>();
  if (py::isinstance<py::int_>(v)) {
    try {
      return v.cast<int64_t>();
    } catch (const py::cast_error&) {
      throw std::invalid_argument(name + ": " + std::string(py::str(v)) + " is too large");
    }
  }
  if (py::isinstance<py::float_>(v)) return v.cast<double>();
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  // numpy scalars and other numbers
  if (py::hasattr(v, "__float__") && !py::isinstance<py::sequence>(v))
    return py::reinterpret_borrow<py::object>(v).cast<double>();
  throw std::invalid_argument(name + ": must be a number or a name, got " +
                              std::string(py::str(v.get_type().attr("__name__"))));
}

// A Localizer parameter dict (amcl's names) through the parameter table.
LocalizerParams localizerParams(const py::dict& d) {
  LocalizerParams p;
  for (const auto& item : d) {
    const std::string k = py::str(item.first);
    setParam(p, k, paramValue(k, item.second));
  }
  return p;
}

py::object toPython(const ParamValue& v) {
  if (const auto* b = std::get_if<bool>(&v)) return py::bool_(*b);
  if (const auto* i = std::get_if<int64_t>(&v)) return py::int_(*i);
  if (const auto* x = std::get_if<double>(&v)) return py::float_(*x);
  return py::str(std::get<std::string>(v));
}

// The parameter table, one dict per parameter (docs/parameters.md is generated from it).
py::list localizerParameters() {
  const LocalizerParams defaults;
  return dictsOf(localizerParamTable(), [&](const LocalizerParamInfo& e) {
    py::dict d;
    d["name"] = e.name;
    using Kind = LocalizerParamInfo::Kind;
    d["kind"] = e.kind == Kind::kInteger ? "int" : e.kind == Kind::kReal ? "float"
                : e.kind == Kind::kBool    ? "bool" : "choice";
    d["default"] = toPython(getParam(defaults, e.name));
    if (e.kind == Kind::kChoice) {
      d["choices"] = e.choices;
    } else if (e.kind == Kind::kBool) {
      d["choices"] = std::vector<std::string>{"false", "true"};
    } else {
      d["min"] = e.min, d["max"] = e.max;
      d["min_open"] = e.min_open, d["max_open"] = e.max_open;
    }
    d["unit"] = e.unit, d["amcl"] = e.amcl, d["description"] = e.description;
    return d;
  });
}

// The LocalizationNodelet's own parameters and ROS amcl's (amcl_interface.h), for the docs.
py::list nodeParameterList() {
  return dictsOf(nodeParameters(), [](const auto& e) {
    py::dict d;
    d["name"] = e.name, d["default"] = toPython(e.default_value), d["unit"] = e.unit, d["amcl"] = e.amcl;
    d["description"] = e.description;
    return d;
  });
}

py::list amclParameterList() {
  return dictsOf(amclParameters(), [](const auto& e) {
    py::dict d;
    d["name"] = e.name, d["amcl_default"] = e.amcl_default, d["status"] = toString(e.status), d["note"] = e.note;
    return d;
  });
}

using PoseArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using MaskArray = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;

// simulate's truth or odometry: (N, 3) rows of x, y, yaw.
std::vector<mrpt::math::TPose2D> simulatedPoses(const PoseArray& a, const char* what) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw std::invalid_argument(std::string("simulate: ") + what + " must be an (N, 3) array of x, y, yaw");
  std::vector<mrpt::math::TPose2D> out(a.shape(0));
  auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) out[i] = {r(i, 0), r(i, 1), r(i, 2)};
  return out;
}

// simulate's camera scans: per step the ranges, or None where no frame arrived (no scan then).
std::vector<std::optional<VirtualScan>> simulatedFrames(const py::list& frames) {
  const VirtualScanner scanner;
  std::vector<std::optional<VirtualScan>> out;
  for (const py::handle& f : frames) {
    if (f.is_none()) {
      out.emplace_back();
      continue;
    }
    const auto ranges = py::cast<py::array_t<float, py::array::c_style | py::array::forcecast>>(f);
    VirtualScan scan = scanner.invalidScan();
    if (static_cast<size_t>(ranges.size()) != scan.ranges.size())
      throw std::invalid_argument("simulate: a frame's scan has " + std::to_string(ranges.size()) +
                                  " ranges, the scanner's " + std::to_string(scan.ranges.size()));
    scan.ranges.assign(ranges.data(), ranges.data() + ranges.size());
    scan.valid_beams = 0;
    for (float r : scan.ranges) scan.valid_beams += std::isfinite(r);
    out.push_back(std::move(scan));
  }
  return out;
}

// simulate's per-step arrays; a step without a held estimate gets NaN poses and no confidence.
class SimulatedArrays {
 public:
  explicit SimulatedArrays(py::ssize_t n)
      : updated_(n), valid_(n), have_(n), converged_(n), particles_(n), clusters_(n), cluster_weight_(n),
        est_({n, py::ssize_t{3}}), pose_({n, py::ssize_t{3}}), cov_({n, py::ssize_t{3}, py::ssize_t{3}}) {}

  void set(py::ssize_t i, const SimulatedStep& s) {
    const bool h = s.have_estimate;
    updated_.mutable_unchecked<1>()(i) = s.updated;
    valid_.mutable_unchecked<1>()(i) = s.scan_valid;
    have_.mutable_unchecked<1>()(i) = h;
    particles_.mutable_unchecked<1>()(i) = s.estimate.particles;
    clusters_.mutable_unchecked<1>()(i) = h ? s.estimate.clusters : 0;
    cluster_weight_.mutable_unchecked<1>()(i) = h ? s.estimate.cluster_weight : 0.0;
    converged_.mutable_unchecked<1>()(i) = h && s.estimate.converged;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    auto e = est_.mutable_unchecked<2>();
    auto po = pose_.mutable_unchecked<2>();
    auto c = cov_.mutable_unchecked<3>();
    e(i, 0) = h ? s.estimate.mean.x : nan;
    e(i, 1) = h ? s.estimate.mean.y : nan;
    e(i, 2) = h ? s.estimate.mean.phi : nan;
    po(i, 0) = h ? s.pose.x : nan;
    po(i, 1) = h ? s.pose.y : nan;
    po(i, 2) = h ? s.pose.phi : nan;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) c(i, a, b) = h ? s.estimate.covariance(a, b) : nan;
  }

  py::array_t<bool> updated_, valid_, have_, converged_;
  py::array_t<int32_t> particles_, clusters_;
  py::array_t<double> cluster_weight_, est_, pose_, cov_;
};

SimulatedArrays simulatedArrays(const std::vector<SimulatedStep>& steps) {
  SimulatedArrays arrays(static_cast<py::ssize_t>(steps.size()));
  for (size_t i = 0; i < steps.size(); ++i) arrays.set(static_cast<py::ssize_t>(i), steps[i]);
  return arrays;
}

// A run's, an update's and an estimate's results as Python classes.
void bindLocalizerResults(py::module_& m) {
  py::class_<SimulatedArrays>(m, "SimulatedRun", "Localizer.simulate's steps, one row each.")
      .def_readonly("updated", &SimulatedArrays::updated_)
      .def_readonly("scan_valid", &SimulatedArrays::valid_)
      .def_readonly("have_estimate", &SimulatedArrays::have_)
      .def_readonly("estimate", &SimulatedArrays::est_, "(N, 3) the held estimate, NaN before the first")
      .def_readonly("pose", &SimulatedArrays::pose_, "(N, 3) the pose a robot uses (held estimate + odometry)")
      .def_readonly("covariance", &SimulatedArrays::cov_, "(N, 3, 3)")
      .def_readonly("particles", &SimulatedArrays::particles_)
      .def_readonly("clusters", &SimulatedArrays::clusters_)
      .def_readonly("cluster_weight", &SimulatedArrays::cluster_weight_)
      .def_readonly("converged", &SimulatedArrays::converged_);
  py::class_<UpdateReport>(m, "UpdateReport", "What one Localizer.update did.")
      .def_readonly("updated", &UpdateReport::updated)
      .def_readonly("resampled", &UpdateReport::resampled)
      .def_readonly("publish", &UpdateReport::publish, "a new estimate is due (amcl's rule)")
      .def_readonly("seeded", &UpdateReport::seeded)
      .def_readonly("scan_skipped", &UpdateReport::scan_skipped)
      .def_readonly("valid_beams", &UpdateReport::valid_beams)
      .def_readonly("skipped_beams", &UpdateReport::skipped_beams)
      .def_readonly("random_particles", &UpdateReport::random_particles)
      .def_readonly("fit", &UpdateReport::fit)
      .def_readonly("w_slow", &UpdateReport::w_slow)
      .def_readonly("w_fast", &UpdateReport::w_fast)
      .def_readonly("seconds", &UpdateReport::seconds);
  py::class_<PoseEstimate>(m, "PoseEstimate", "The filter's estimate: the heaviest cluster's mean and covariance.")
      .def_property_readonly("x", [](const PoseEstimate& e) { return e.mean.x; })
      .def_property_readonly("y", [](const PoseEstimate& e) { return e.mean.y; })
      .def_property_readonly("yaw", [](const PoseEstimate& e) { return e.mean.phi; })
      .def_readonly("covariance", &PoseEstimate::covariance, "(3, 3) x, y, yaw")
      .def_readonly("particles", &PoseEstimate::particles)
      .def_readonly("effective_sample_size", &PoseEstimate::effective_sample_size)
      .def_readonly("cluster_weight", &PoseEstimate::cluster_weight)
      .def_readonly("clusters", &PoseEstimate::clusters)
      .def_readonly("converged", &PoseEstimate::converged);
}

class PyLocalizer {
 public:
  PyLocalizer(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& map_image,
              double resolution, const py::dict& params) {
    CanopyMap map;
    map.image = matView(map_image, "Localizer").clone();
    if (map.image.channels() != 1)
      throw std::invalid_argument("Localizer: the map image must be (H, W) uint8 (0, 128, 255)");
    map.resolution = resolution;
    if (!(resolution > 0)) throw std::invalid_argument("Localizer: resolution must be positive");
    loc_ = std::make_unique<Localizer>(map, localizerParams(params));
  }
  void global() { loc_->globalLocalization(); }
  void restart(uint64_t seed) { loc_->restart(seed); }
  bool setPose(double x, double y, double yaw, const Eigen::Matrix3d& cov) {
    return loc_->setPose({x, y, yaw}, cov);
  }
  UpdateReport update(const std::tuple<double, double, double>& odom,
                      const py::array_t<float, py::array::c_style | py::array::forcecast>& ranges,
                      float angle_min, float angle_increment, float range_max, bool force) {
    Scan s;
    s.ranges.assign(ranges.data(), ranges.data() + ranges.size());
    s.angle_min = angle_min;
    s.angle_increment = angle_increment;
    s.range_max = range_max;
    const mrpt::math::TPose2D at(std::get<0>(odom), std::get<1>(odom), std::get<2>(odom));
    return withoutGil([&] { return loc_->update(at, s, force); });
  }
  PoseEstimate estimate() const { return loc_->estimate(); }
  py::array_t<double> particles() const {
    const auto ps = loc_->particles();
    py::array_t<double> out({static_cast<py::ssize_t>(ps.size()), py::ssize_t{3}});
    auto r = out.mutable_unchecked<2>();
    for (size_t i = 0; i < ps.size(); ++i) r(i, 0) = ps[i].x, r(i, 1) = ps[i].y, r(i, 2) = ps[i].phi;
    return out;
  }
  py::array_t<double> weights() const {
    const auto w = loc_->weights();
    return py::array_t<double>(static_cast<py::ssize_t>(w.size()), w.data());
  }
  int skipped() const { return loc_->skippedScans(); }

  SimulatedArrays simulate(const py::object& scan_mask_arg, const PoseArray& truth, const PoseArray& odometry,
                    double metres_per_pixel, double scan_sigma, uint64_t noise_seed,
                    const py::object& valid_arg, const py::object& frames_arg) {
    SimulatedRunInput in;
    in.truth = simulatedPoses(truth, "truth");
    in.odometry = simulatedPoses(odometry, "odometry");
    in.metres_per_pixel = metres_per_pixel;
    in.scan_sigma = scan_sigma;
    in.noise_seed = noise_seed;
    // The arrays own the pixels the masks view until the run is done.
    MaskArray mask_array, valid_array;
    cv::Mat mask;
    if (!scan_mask_arg.is_none()) {
      mask_array = py::cast<MaskArray>(scan_mask_arg);
      mask = matView(mask_array, "simulate");
    }
    if (!frames_arg.is_none())
      in.frames = simulatedFrames(py::cast<py::list>(frames_arg));
    else if (mask.empty())
      throw std::invalid_argument("simulate: give scan_mask or frames");
    if (!valid_arg.is_none()) {
      valid_array = py::cast<MaskArray>(valid_arg);
      in.valid = matView(valid_array, "simulate valid");
      if (in.valid.size() != mask.size() || in.valid.channels() != 1)
        throw std::invalid_argument("simulate: valid must be an (H, W) uint8 array like scan_mask");
    }
    const std::vector<SimulatedStep> steps = withoutGil([&] { return simulateRun(*loc_, mask, in); });
    return simulatedArrays(steps);
  }

 private:
  std::unique_ptr<Localizer> loc_;
};

// The pose at every step from held estimates, the steps where they were made, and the odometry.
py::array_t<double> posesAtEveryStep(const py::array_t<double, py::array::c_style | py::array::forcecast>& est,
                                     const py::array_t<bool, py::array::c_style | py::array::forcecast>& updated,
                                     const py::array_t<double, py::array::c_style | py::array::forcecast>& odom) {
  if (est.ndim() != 2 || est.shape(1) != 3 || odom.ndim() != 2 || odom.shape(1) != 3 || updated.ndim() != 1 ||
      odom.shape(0) != est.shape(0) || updated.shape(0) != est.shape(0))
    throw std::invalid_argument("poses_at_every_step: estimates and odometry (N, 3), updated (N,) of one length");
  const py::ssize_t n = est.shape(0);
  auto e = est.unchecked<2>();
  auto o = odom.unchecked<2>();
  auto u = updated.unchecked<1>();
  py::array_t<double> out({n, py::ssize_t{3}});
  auto r = out.mutable_unchecked<2>();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  bool have = false;
  mrpt::math::TPose2D estimate, at;
  for (py::ssize_t i = 0; i < n; ++i) {
    if (u(i) && std::isfinite(e(i, 0))) {
      estimate = {e(i, 0), e(i, 1), e(i, 2)};
      at = {o(i, 0), o(i, 1), o(i, 2)};
      have = true;
    }
    const mrpt::math::TPose2D p = have ? poseFromOdometry(estimate, at, {o(i, 0), o(i, 1), o(i, 2)})
                                       : mrpt::math::TPose2D(nan, nan, nan);
    r(i, 0) = p.x, r(i, 1) = p.y, r(i, 2) = p.phi;
  }
  return out;
}

py::array_t<float> cost(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& mask,
                        double metres_per_pixel, double clearance_m, double near_cost,
                        double canopy_cost, double max_depth_m, const py::object& valid_arg) {
  const TraversalCostParams p{clearance_m, near_cost, canopy_cost, max_depth_m};
  cv::Mat valid;
  py::array_t<uint8_t, py::array::c_style | py::array::forcecast> valid_array;
  if (!valid_arg.is_none()) {
    valid_array = py::cast<py::array_t<uint8_t, py::array::c_style | py::array::forcecast>>(valid_arg);
    valid = matView(valid_array, "traversal_cost valid");
  }
  const cv::Mat m = matView(mask, "traversal_cost");
  const cv::Mat c = withoutGil([&] { return traversalCost(m, metres_per_pixel, p, valid); });
  return py::array_t<float>({c.rows, c.cols}, c.ptr<float>(0));
}

py::array_t<int32_t> path(const py::array_t<float, py::array::c_style | py::array::forcecast>& cost,
                          std::pair<int, int> start, std::pair<int, int> goal) {
  const auto info = cost.request();
  if (info.ndim != 2) throw std::invalid_argument("plan_path: the cost map must be a 2-D float32 array");
  const cv::Mat c(static_cast<int>(info.shape[0]), static_cast<int>(info.shape[1]), CV_32F, info.ptr);
  const std::vector<cv::Point> pts =
      withoutGil([&] { return planPath(c, {start.first, start.second}, {goal.first, goal.second}); });
  py::array_t<int32_t> out({static_cast<py::ssize_t>(pts.size()), py::ssize_t{2}});
  auto r = out.mutable_unchecked<2>();
  for (size_t i = 0; i < pts.size(); ++i) r(i, 0) = pts[i].x, r(i, 1) = pts[i].y;
  return out;
}

// Canopy extraction, virtual scans, scale and the vehicle marker on images.
void bindPerception(py::module_& m) {
  bindExtractionResult(m);
  const CanopyExtractorParams defaults;
  m.attr("PAPER_MIN_AREA_M2") = kPaperMinAreaM2;
  m.attr("PAPER_HEADING_RANGE") = kPaperHeadingRange;
  m.attr("scan_window_margin_m") = kScanWindowMarginM;
  m.def("extract_canopies_around", &extractAround, py::arg("image"), py::arg("u"), py::arg("v"),
        py::arg("reach_px"), py::arg("metres_per_pixel"),
        "The live path's extraction (VirtualScanNodelet): extract_canopies' defaults on the window a scan "
        "from pixel (u, v) reaching reach_px sees; a CanopyExtraction in the image's pixels (masks zero "
        "outside the window).");
  m.def("apply_colour_curves", &applyColourCurves, py::arg("image"), py::arg("curves"), py::arg("valid") = py::none(),
        "A BGR uint8 image through colour_curves' (3, 256) curves; outside valid (when given) it is left as it is.");
  m.def("colour_curves", &colourCurves, py::arg("image"), py::arg("reference"), py::arg("valid") = py::none(),
        py::arg("reference_valid") = py::none(),
        "The curves that put a later flight's image (BGR uint8, registered onto the reference's pixels) in the "
        "reference image's colours: each channel's distribution over the pixels both cover matched to the "
        "reference's (colour_calibration.h). A (3, 256) uint8 array, per channel (blue, green, red) the level "
        "each level becomes. valid, reference_valid: the pixels each covers (no-data fill is found in any case). "
        "ValueError when the images differ in size or cover under 10000 pixels in common.");
  m.def("extractor_parameters", &extractorParameters,
        "The canopy extraction's auto-mode parameter table (extract_canopies' options, the nodelets' ROS "
        "parameters): a list of dicts (name, kind float, default, min/max/min_open/max_open, unit, description).");
  m.def("extract_canopies", &extract, py::arg("image"), py::arg("metres_per_pixel"),
        py::arg("mode") = std::string(toString(defaults.mode)),
        py::arg("hsv_lower") = std::vector<double>{defaults.band.lower[0], defaults.band.lower[1],
                                                   defaults.band.lower[2]},
        py::arg("hsv_upper") = std::vector<double>{defaults.band.upper[0], defaults.band.upper[1],
                                                   defaults.band.upper[2]},
        py::arg("min_canopy_area_m2") = defaults.min_canopy_area_m2,
        py::arg("separate_touching") = defaults.separate_touching, py::arg("valid") = py::none(),
        py::arg("options") = py::dict(), py::arg("soil_hue") = std::string(toString(defaults.soil_hue)),
        "Canopy extraction (paper Algorithm 1 or the adaptive 'auto' mode) on a BGR uint8 image. "
        "Returns a CanopyExtraction (in auto mode one canopy per tree). "
        "min_canopy_area_m2 and separate_touching apply to paper mode; valid (H x W uint8, "
        "non-zero = valid) is the area the image covers, besides the no-data fill found in it; "
        "options sets auto mode's settings by name (extractor_parameters(), range-checked); soil_hue ('auto', "
        "'on', 'off'): auto mode's soil-hue rule, decided by the image or set (e.g. to a map's "
        "soil_hue_used, for the images tracked on it).");
  const VirtualScanParams scan_defaults;
  m.def("virtual_scan", &scan, py::arg("mask"), py::arg("origin_x"), py::arg("origin_y"),
        py::arg("metres_per_pixel"), py::arg("beams") = scan_defaults.beams,
        py::arg("range_min") = scan_defaults.range_min,
        py::arg("range_max") = scan_defaults.range_max, py::arg("valid") = py::none(),
        py::arg("heading") = 0.0,
        "Paper Algorithm 2: virtual canopy scan from origin (pixels, x right, y down) over a "
        "uint8 mask, in the robot's frame: heading is the robot's (rad, counter-clockwise from "
        "the image's x axis, y up; 0: the image's axes). Returns a dict with LaserScan fields: ranges (float32, m; inf no hit, NaN "
        "left the image or its valid area, or origin in or beside a canopy or on no-data), "
        "angle_min/max/increment, range_min/max, valid_beams, origin_in_canopy. valid: optional "
        "(H, W) uint8 like mask, non-zero = valid area.");
  m.def("estimate_scale", &scale, py::arg("centroids"), py::arg("row_spacing"),
        py::arg("tree_spacing"),
        "Metres per pixel from canopy centroids [(x, y) px] and the orchard's measured row and "
        "tree spacing (m): the mean of the two ratios, as the paper. Returns a dict.");
  m.def("detect_vehicle", &vehicle, py::arg("image"),
        "The UGV's purple marker in a BGR image: (x, y, heading, axis) of the largest blob, or "
        "None: its pixel, and the vehicle's heading and the marker's long axis (rad, "
        "counter-clockwise from the image's x axis, y up; NaN where the shape shows none).");
}

// Canopy maps, their files and topics, and planning on them.
void bindMaps(py::module_& m) {
  m.def("build_canopy_map", &buildMap, py::arg("mask"), py::arg("metres_per_pixel"),
        py::arg("prefix") = std::string(), py::arg("valid") = py::none(), py::arg("georeference") = py::none(),
        "Canopy map (paper encoding) from a uint8 mask; writes PREFIX.pgm + PREFIX.yaml when "
        "prefix is given; valid (optional (H, W) uint8, non-zero = valid area): outside it the "
        "map is unknown, not free; georeference (optional dict crs, easting, northing, yaw): kept "
        "in the YAML. Returns a dict: image, resolution, canopies.");
  m.def("load_canopy_map", &loadMap, py::arg("yaml"),
        "A map_server YAML and its image as the nodelets load them: a dict image (paper encoding), "
        "resolution, origin (x, y, yaw), georeference (a dict, or None).");
  m.def("occupancy_data", &occupancy, py::arg("map_image"),
        "nav_msgs/OccupancyGrid data (int8, row 0 at the bottom: 0 free, 100 outline, -1 interior) "
        "of a canopy map image, as the CanopyMapNodelet publishes it.");
  const TraversalCostParams cost_defaults;
  m.def("traversal_cost", &cost, py::arg("mask"), py::arg("metres_per_pixel"),
        py::arg("clearance_m") = cost_defaults.clearance_m, py::arg("near_cost") = cost_defaults.near_cost,
        py::arg("canopy_cost") = cost_defaults.canopy_cost, py::arg("max_depth_m") = cost_defaults.max_depth_m,
        py::arg("valid") = py::none(),
        "Per-pixel traversal cost (float32, >= 1, inf impassable) from a uint8 canopy mask: 1 in "
        "the open, rising to 1 + near_cost within clearance_m of a canopy (or of no-data), "
        "canopy_cost under a canopy, impassable deeper than max_depth_m inside one and outside the "
        "valid area (optional (H, W) uint8, non-zero = valid).");
  m.def("plan_path", &path, py::arg("cost"), py::arg("start"), py::arg("goal"),
        "8-connected A* on a traversal cost map between pixels start and goal ((x, y), "
        "inclusive). Returns an (N, 2) int32 array of (x, y). ValueError for an end outside the "
        "image or impassable, RuntimeError when the goal cannot be reached.");
}

// Helpers of the offline experiments (runner.py).
void bindExperiment(py::module_& m) {
  m.def("format_columns_csv", &formatColumnsCsv, py::arg("names"), py::arg("columns"),
        "CSV text (bytes) of equal-length 1-D columns: floats as %.9g, NaN empty, integers and booleans as "
        "integers (runner.write_columns_csv).");
  m.def("poses_at_every_step", &posesAtEveryStep, py::arg("estimates"), py::arg("updated"), py::arg("odometry"),
        "The pose a robot would use at each step: the last estimate made at an `updated` step, "
        "composed with the odometry since that step (the same composition as simulate's 'pose'). "
        "estimates, odometry (N, 3) x, y, yaw; updated (N,) bool. NaN before the first estimate.");
}

// The localizer, its parameter tables and the nodelet's.
void bindLocalizer(py::module_& m) {
  bindLocalizerResults(m);
  m.def("check_localizer_params", [](const py::dict& d) { validate(localizerParams(d)); }, py::arg("params"),
        "Raises ValueError naming the first unknown name or bad value of a Localizer parameter dict.");
  m.def("node_parameters", &nodeParameterList,
        "The LocalizationNodelet's own parameters (frames, tf, map, start): dicts name, default, unit, amcl, "
        "description.");
  m.def("amcl_parameters", &amclParameterList,
        "Every ROS amcl parameter with what it means here: dicts name, status (same, different, not applicable), "
        "note (how it differs or why it does not apply).");
  m.def("localizer_parameters", &localizerParameters,
        "The Localizer's parameter table: a list of dicts (name, kind int/float/choice/bool, default, "
        "min/max/min_open/max_open or choices, unit, amcl: whether ROS amcl has it, description).");
  py::class_<PyLocalizer>(m, "Localizer",
                          "Monte Carlo localization on a canopy map (the C++ core's Localizer). "
                          "params: amcl-named keys (min_particles, kld_err, laser_model_type, "
                          "odom_alpha1, ...), see config/localization.yaml.")
      .def(py::init<const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>&,
                    double, const py::dict&>(),
           py::arg("map_image"), py::arg("resolution"), py::arg("params") = py::dict())
      .def("global_localization", &PyLocalizer::global)
      .def("simulate", &PyLocalizer::simulate, py::arg("scan_mask"), py::arg("truth"), py::arg("odometry"),
           py::arg("metres_per_pixel"), py::arg("scan_sigma") = 0.0, py::arg("noise_seed") = 1,
           py::arg("valid") = py::none(), py::arg("frames") = py::none(),
           "One offline run from the current state: per step of truth (N, 3 world poses), the "
           "scan cast on scan_mask where the filter updates (in the robot's frame: turned by the "
           "true heading), with odometry (N, 3) and Gaussian "
           "range noise; valid (H x W uint8, optional): the scan image's valid area (rays end at "
           "no-data); frames (optional, scan_mask then None): a camera's scans instead, per step the "
           "ranges (camera_scan's) or None where no frame arrived. Returns a SimulatedRun: per step whether "
           "the filter updated, the held estimate, the pose a robot uses and the estimate's confidence "
           "(cluster_weight, clusters of >= 5 % of the weight, converged: a single hypothesis).")
      .def("restart", &PyLocalizer::restart, py::arg("seed"),
           "A new run on the same map, as if constructed with this seed (global localization, "
           "no odometry reference), without rebuilding the likelihood field.")
      .def("set_pose", &PyLocalizer::setPose, py::arg("x"), py::arg("y"), py::arg("yaw"),
           py::arg("covariance"), "Particles around a pose; returns whether the covariance was narrowed to the map.")
      .def("update", &PyLocalizer::update, py::arg("odom"), py::arg("ranges"),
           py::arg("angle_min"), py::arg("angle_increment"), py::arg("range_max"),
           py::arg("force") = false)
      .def("estimate", &PyLocalizer::estimate)
      .def("particles", &PyLocalizer::particles, "The particles, (N, 3) map x, y, yaw.")
      .def("weights", &PyLocalizer::weights, "The particles' weights (N,), normalised to sum 1.")
      .def_property_readonly("skipped_scans", &PyLocalizer::skipped);
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  bindings::bindCamera(m);
  m.doc() = "canopy_mcl C++ core: perception, virtual scans, planning, localization";
  bindPerception(m);
  bindMaps(m);
  bindExperiment(m);
  bindLocalizer(m);
  // The core's FileError is an OSError; std::invalid_argument is ValueError and
  // std::runtime_error RuntimeError by pybind11's own rules (errors.h).
  py::register_exception<FileError>(m, "FileError", PyExc_OSError);
}
