// Parameter helpers shared by the nodelets (ROS layer only).
#pragma once

#include <opencv2/core.hpp>
#include <ros/ros.h>

#include <cmath>
#include <string>
#include <vector>

#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/localizer_params.h"

namespace canopy_mcl {

// Reads an [H, S, V] list parameter; logs and keeps `fallback` when it is malformed.
inline cv::Scalar readHsv(const ros::NodeHandle& nh, const std::string& name,
                          const cv::Scalar& fallback) {
  std::vector<double> v;
  if (!nh.getParam(name, v)) return fallback;
  if (v.size() != 3 || !std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])) {
    ROS_ERROR("~%s must be a list of 3 numbers [H, S, V]; got %zu values, using [%g, %g, %g]",
              name.c_str(), v.size(), fallback[0], fallback[1], fallback[2]);
    return fallback;
  }
  return {v[0], v[1], v[2]};
}

// A named choice (~name): parsed by `parse`; a name it refuses is logged and `value` kept.
template <class T, class Parse>
void readChoice(const ros::NodeHandle& pnh, const char* name, Parse parse, T& value) {
  std::string text = toString(value);
  pnh.param(name, text, text);
  try {
    value = parse(text);
  } catch (const std::invalid_argument& e) {
    ROS_ERROR("~%s: %s; using '%s'", name, e.what(), toString(value));
  }
}

// ~mode, ~soil_hue, ~hsv_lower, ~hsv_upper, ~min_canopy_area, ~separate_touching (see
// config/*.yaml).
inline CanopyExtractorParams readExtractorParams(const ros::NodeHandle& pnh) {
  CanopyExtractorParams p;
  readChoice(pnh, "mode", parseExtractionMode, p.mode);
  readChoice(pnh, "soil_hue", parseSoilHueRule, p.soil_hue);
  p.band.lower = readHsv(pnh, "hsv_lower", p.band.lower);
  p.band.upper = readHsv(pnh, "hsv_upper", p.band.upper);
  double area = p.min_canopy_area_m2;
  pnh.param("min_canopy_area", area, area);
  if (std::isfinite(area) && area >= 0)
    p.min_canopy_area_m2 = area;
  else
    ROS_ERROR("~min_canopy_area must be a non-negative number of m^2; using %g",
              p.min_canopy_area_m2);
  pnh.param("separate_touching", p.separate_touching, p.separate_touching);
  return p;
}

// The Localizer's parameters, read through the parameter table (localizer_params.h): a value
// that the table refuses is logged with the reason and that parameter keeps its default, then
// values that only clash together are checked (all defaults then, logged).
inline LocalizerParams readLocalizerParams(const ros::NodeHandle& pnh) {
  LocalizerParams p;
  for (const auto& e : localizerParamTable()) {
    XmlRpc::XmlRpcValue v;
    if (!pnh.getParam(e.name, v)) continue;
    try {
      switch (v.getType()) {
        case XmlRpc::XmlRpcValue::TypeInt: setParam(p, e.name, static_cast<int64_t>(static_cast<int>(v))); break;
        case XmlRpc::XmlRpcValue::TypeDouble: setParam(p, e.name, static_cast<double>(v)); break;
        case XmlRpc::XmlRpcValue::TypeString: setParam(p, e.name, static_cast<std::string>(v)); break;
        case XmlRpc::XmlRpcValue::TypeBoolean: setParam(p, e.name, static_cast<bool>(v)); break;
        default: throw std::invalid_argument(std::string(e.name) + ": must be a number, a name or a boolean");
      }
    } catch (const std::invalid_argument& err) {
      ROS_ERROR("~%s; using %s", err.what(), toString(getParam(p, e.name)).c_str());
    }
  }
  try {
    validate(p);
  } catch (const std::invalid_argument& err) {
    ROS_ERROR("bad localization parameters: %s; using the defaults", err.what());
    p = LocalizerParams{};
  }
  return p;
}

}  // namespace canopy_mcl
