// Parameter helpers shared by the nodelets (ROS layer only).
#pragma once

#include <opencv2/core.hpp>
#include <ros/ros.h>

#include <cmath>
#include <set>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "canopy_mcl/amcl_interface.h"
#include "canopy_mcl/canopy_extractor.h"
#include "canopy_mcl/extractor_params.h"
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

// The auto mode's numeric parameters, read through their table (extractor_params.h): a value it
// refuses is logged with the reason and that parameter keeps its default.
inline void readExtractorTable(const ros::NodeHandle& pnh, CanopyExtractorParams& p) {
  for (const auto& e : extractorParamTable()) {
    XmlRpc::XmlRpcValue v;
    if (!pnh.getParam(e.name, v)) continue;
    try {
      if (v.getType() == XmlRpc::XmlRpcValue::TypeInt)
        setExtractorParam(p, e, static_cast<int>(v));
      else if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble)
        setExtractorParam(p, e, static_cast<double>(v));
      else
        throw std::invalid_argument(std::string(e.name) + ": must be a number");
    } catch (const std::invalid_argument& err) {
      ROS_ERROR("~%s; using %g", err.what(), p.*e.field);
    }
  }
}

// ~mode, ~soil_hue, ~hsv_lower, ~hsv_upper, ~min_canopy_area, ~separate_touching (see
// config/*.yaml) and the auto mode's table (~working_resolution_m, ...).
inline CanopyExtractorParams readExtractorParams(const ros::NodeHandle& pnh) {
  CanopyExtractorParams p;
  readExtractorTable(pnh, p);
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
    if (std::string(e.name) == "laser_model_type" && v.getType() == XmlRpc::XmlRpcValue::TypeString) {
      const std::string model = v;
      if (model == "likelihood_field_prob") {  // amcl's likelihood field with beam skipping: ours has both
        ROS_INFO("~laser_model_type likelihood_field_prob: taken as likelihood_field, whose beam skipping is "
                 "~do_beamskip here");
        v = std::string("likelihood_field");
      } else if (model == "beam") {
        ROS_ERROR("~laser_model_type beam: not implemented (a virtual canopy scan has no short readings or "
                  "max-range returns for the beam model to weigh); using likelihood_field");
        continue;
      }
    }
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

// A parameter of the nodelet's own table (amcl_interface.h), its default from the table.
template <class T>
T readNodeParam(const ros::NodeHandle& pnh, const char* name) {
  const ParamValue& d = nodeParameter(name).default_value;
  T value{};
  if constexpr (std::is_same_v<T, std::string>) value = std::get<std::string>(d);
  else if constexpr (std::is_same_v<T, bool>) value = std::get<bool>(d);
  else if constexpr (std::is_same_v<T, int>) value = static_cast<int>(std::get<int64_t>(d));
  else value = std::get<double>(d);
  pnh.param(name, value, value);
  return value;
}

// Each key in the nodelet's namespace that is neither its parameter nor amcl's is warned about
// once, by name (a typo, or a parameter of another package); amcl's that do not apply are said
// once at debug level, as amcl ignores the beam model's when it uses the likelihood field.
inline void warnUnknownParams(const ros::NodeHandle& pnh, const char* node) {
  std::vector<std::string> names;
  if (!ros::param::getParamNames(names)) return;
  const std::string prefix = pnh.getNamespace() + "/";
  std::set<std::string> seen;
  for (const std::string& full : names) {
    if (full.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string key = full.substr(prefix.size());
    const std::string top = key.substr(0, key.find('/'));
    if (!seen.insert(top).second) continue;
    switch (ownerOf(top)) {
      case ParamOwner::kUnknown:
        ROS_WARN("~%s is not a parameter of %s (nor of amcl): ignored", top.c_str(), node);
        break;
      case ParamOwner::kAmclOnly:
        ROS_DEBUG("~%s: amcl's, not used here", top.c_str());
        break;
      default:
        break;
    }
  }
}

}  // namespace canopy_mcl
