// The canopy extractor's auto-mode parameters, each defined once.
//
// CanopyExtractorParams holds them (its member initializers are the defaults);
// extractorParamTable() describes each numeric one (name, range, unit, a one-line description).
// The nodelets read their ROS parameters through it, the Python binding's extract_canopies
// options go through it and docs/parameters.md is generated from it. The mode, the soil-hue rule
// and the paper mode's band, area and splitting are read by their own names (ros_params.h).
#pragma once

#include <string>
#include <vector>

#include "canopy_mcl/canopy_extractor.h"

namespace canopy_mcl {

struct ExtractorParamInfo {
  const char* name;                          // ROS parameter and extract_canopies option
  double CanopyExtractorParams::*field;
  double min, max;                           // the allowed range
  bool min_open, max_open;                   // whether min / max themselves are excluded
  const char* unit;                          // "" when none
  const char* description;
};

// Every numeric auto-mode field of CanopyExtractorParams, in the order of the docs.
const std::vector<ExtractorParamInfo>& extractorParamTable();
// The entry of this name, or nullptr (callers word their own message for an unknown name).
const ExtractorParamInfo* findExtractorParam(const std::string& name);

// "[0, inf)", "(0, 1]", ...
std::string rangeText(const ExtractorParamInfo& e);

// Sets one parameter; throws std::invalid_argument naming it, its range and the value when the
// value is outside the range (or not finite); `p` is then unchanged.
void setExtractorParam(CanopyExtractorParams& p, const ExtractorParamInfo& e, double value);

// Throws std::invalid_argument naming the first table parameter outside its range.
void checkExtractorParams(const CanopyExtractorParams& p);

}  // namespace canopy_mcl
