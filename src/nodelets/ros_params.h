// Parameter helpers shared by the nodelets (ROS layer only).
#pragma once

#include <opencv2/core.hpp>
#include <ros/ros.h>

#include <string>
#include <vector>

namespace canopy_mcl {

// Reads an [H, S, V] list parameter; logs and keeps `fallback` when it is malformed.
inline cv::Scalar readHsv(const ros::NodeHandle& nh, const std::string& name,
                          const cv::Scalar& fallback) {
  std::vector<double> v;
  if (!nh.getParam(name, v)) return fallback;
  if (v.size() != 3) {
    ROS_ERROR("~%s must be a list of 3 numbers [H, S, V]; got %zu values, using [%g, %g, %g]",
              name.c_str(), v.size(), fallback[0], fallback[1], fallback[2]);
    return fallback;
  }
  return {v[0], v[1], v[2]};
}

}  // namespace canopy_mcl
