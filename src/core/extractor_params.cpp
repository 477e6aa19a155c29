#include "canopy_mcl/extractor_params.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace canopy_mcl {

namespace {

using P = CanopyExtractorParams;
constexpr double kInf = std::numeric_limits<double>::infinity();

// name, field, min, max, min_open, max_open, unit, description
const std::vector<ExtractorParamInfo> kTable = {
    {"working_resolution_m", &P::working_resolution_m, 0, kInf, true, false, "m",
     "Every image is segmented at about this scale: finer ones averaged down, coarser ones brought up."},
    {"chroma_guide_px", &P::chroma_guide_px, 0, 64, false, false, "px",
     "Colour refitted to the luminance over this radius (a guided filter) where a working pixel spans at most "
     "two image pixels: JPEG blurs and blocks the colour, not the luminance (0: off)."},
    {"chroma_guide_eps", &P::chroma_guide_eps, 0, kInf, true, false, "(0-255)^2",
     "The guided filter's eps: luminance variations under about its square root are smoothed over."},
    {"vegetation_red_weight", &P::vegetation_red_weight, 0, kInf, false, false, "",
     "Vegetation index: green - this * red."},
    {"blur_m", &P::blur_m, 0, kInf, false, false, "m", "The index's blur (sigma) before Otsu's threshold."},
    {"soil_hue_max", &P::soil_hue_max, 0, 180, false, false, "0-180",
     "Soil-hue rule: a red-orange-brown hue is OpenCV H below this (or above the band's)."},
    {"hue_min_saturation", &P::hue_min_saturation, 0, 255, false, false, "0-255",
     "Soil-hue rule: only pixels of at least this saturation (shadows on soil are not)."},
    {"hue_min_value", &P::hue_min_value, 0, 255, false, false, "0-255",
     "Soil-hue rule: only pixels at least this bright (a dark pixel's hue is noise)."},
    {"hue_colourful_saturation", &P::hue_colourful_saturation, 0, 255, false, false, "0-255",
     "Soil-hue rule auto: applied when the valid area's median saturation is at least this."},
    {"opening_m", &P::opening_m, 0, kInf, false, false, "m", "Opening diameter: speckle and thin bridges go."},
    {"radius_percentile", &P::radius_percentile, 0, 1, true, false, "fraction",
     "Crown radius: this percentile of the distance-transform maxima of the foreground."},
    {"seed_blur", &P::seed_blur, 0, kInf, true, false, "radii",
     "Relief: difference of Gaussians of sigma this many crown radii."},
    {"shape_weight", &P::shape_weight, 0, kInf, false, false, "per radius",
     "Relief: minus the distance to the background, this much per radius, against the index's spread."},
    {"seed_separation", &P::seed_separation, 0, kInf, true, false, "radii",
     "Seeds: the relief's minima, one within this many radii."},
    {"seed_depth_fraction", &P::seed_depth_fraction, 0, kInf, false, false, "fraction",
     "Seeds: at least this fraction of the median seed's depth (0: all)."},
    {"crown_reach", &P::crown_reach, 0, kInf, true, false, "radii",
     "A tree's crown ends this many radii from its seed (farther is shadow or grass)."},
    {"position_reach", &P::position_reach, 0, kInf, true, false, "radii",
     "Where a tree stands: the centroid of its crown grown this far, lobes and all."},
    {"noise_area_m2", &P::noise_area_m2, 0, kInf, false, false, "m^2",
     "A crown is noise when under this area and under min_area_fraction of the median crown."},
    {"min_area_fraction", &P::min_area_fraction, 0, kInf, false, false, "fraction",
     "A crown is noise when under this fraction of the median crown and under noise_area_m2."},
    {"canopy_area_fraction", &P::canopy_area_fraction, 0, kInf, false, false, "fraction",
     "The canopy area (maps, scans) holds the crowns of at least this fraction of the median crown; smaller "
     "ones are counted trees only."},
    {"shade_fraction", &P::shade_fraction, 0, kInf, false, false, "fraction",
     "A tree shows its own shade: its darkest tenth below this fraction of the way from the trees' median "
     "luminance to the ground's (0: off)."},
    {"border_fraction", &P::border_fraction, 0, kInf, false, false, "fraction",
     "A crown at the valid area's edge under this fraction of the median: the next parcel's, not counted."},
};

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

bool inRange(const ExtractorParamInfo& e, double v) {
  return std::isfinite(v) && (e.min_open ? v > e.min : v >= e.min) && (e.max_open ? v < e.max : v <= e.max);
}

[[noreturn]] void refuse(const ExtractorParamInfo& e, double v) {
  throw std::invalid_argument(std::string(e.name) + ": must be in " + rangeText(e) + ", got " + number(v));
}

}  // namespace

const std::vector<ExtractorParamInfo>& extractorParamTable() { return kTable; }

const ExtractorParamInfo* findExtractorParam(const std::string& name) {
  for (const auto& e : kTable)
    if (name == e.name) return &e;
  return nullptr;
}

std::string rangeText(const ExtractorParamInfo& e) {
  const std::string lo = e.min == -kInf ? "(-inf" : (e.min_open ? "(" : "[") + number(e.min);
  const std::string hi = e.max == kInf ? "inf)" : number(e.max) + (e.max_open ? ")" : "]");
  return lo + ", " + hi;
}

void setExtractorParam(CanopyExtractorParams& p, const ExtractorParamInfo& e, double value) {
  if (!inRange(e, value)) refuse(e, value);
  p.*e.field = value;
}

void checkExtractorParams(const CanopyExtractorParams& p) {
  for (const auto& e : kTable)
    if (!inRange(e, p.*e.field)) refuse(e, p.*e.field);
}

}  // namespace canopy_mcl
