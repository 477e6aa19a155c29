// Parameter helpers shared by the nodelets (ROS layer only).
#pragma once

#include <opencv2/core.hpp>
#include <ros/ros.h>

#include <cmath>
#include <string>
#include <vector>

#include "canopy_mcl/canopy_extractor.h"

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

// ~mode, ~hsv_lower, ~hsv_upper, ~min_canopy_area, ~separate_touching (see config/*.yaml).
inline CanopyExtractorParams readExtractorParams(const ros::NodeHandle& pnh) {
  CanopyExtractorParams p;
  std::string mode = toString(p.mode);
  pnh.param("mode", mode, mode);
  try {
    p.mode = parseExtractionMode(mode);
  } catch (const std::invalid_argument& e) {
    ROS_ERROR("~mode: %s; using '%s'", e.what(), toString(p.mode));
  }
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

}  // namespace canopy_mcl
