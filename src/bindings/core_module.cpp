// canopy_mcl._core: the C++ core for the Python package (offline tools, tests, experiments).
#include <pybind11/stl.h>

#include "canopy_mcl/canopy_extractor.h"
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
                 double min_canopy_area_m2) {
  const cv::Mat bgr = matView(image, "extract_canopies");
  CanopyExtractorParams p;
  p.mode = parseExtractionMode(mode);
  p.band.lower = toScalar(hsv_lower, "hsv_lower");
  p.band.upper = toScalar(hsv_upper, "hsv_upper");
  p.min_canopy_area_m2 = min_canopy_area_m2;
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
        "Canopy extraction (paper Algorithm 1 or the adaptive 'auto' mode) on a BGR uint8 image. "
        "Returns a dict: mask (uint8, 255 = canopy), canopies (list of dicts: contour N x 2 px, "
        "area_m2, centroid_px), used_luminance, luminance_threshold, min_area_used_m2. "
        "min_canopy_area_m2 applies to paper mode.");
}
