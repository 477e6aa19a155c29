// The canopy extractor's parameter table: it covers the auto mode's numeric fields, its defaults
// are allowed values, and it refuses a value out of range by name.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <string>

#include "canopy_mcl/extractor_params.h"

using namespace canopy_mcl;

namespace {

bool inRange(const ExtractorParamInfo& e, double v) {
  return (e.min_open ? v > e.min : v >= e.min) && (e.max_open ? v < e.max : v <= e.max);
}

}  // namespace

TEST(ExtractorParams, EveryDefaultLiesInItsRange) {
  const CanopyExtractorParams defaults;
  for (const auto& e : extractorParamTable()) {
    EXPECT_TRUE(inRange(e, defaults.*e.field)) << e.name << " = " << defaults.*e.field << " not in " << rangeText(e);
    EXPECT_GT(std::string(e.description).size(), 10u) << e.name;
  }
  EXPECT_NO_THROW(checkExtractorParams(defaults));
}

TEST(ExtractorParams, TheTableHoldsExactlyTheAutoModesNumericFields) {
  // Every numeric auto-mode field, each once under its own name, and nothing else.
  using P = CanopyExtractorParams;
  const std::map<std::string, double P::*> expected = {
      {"working_resolution_m", &P::working_resolution_m}, {"chroma_guide_px", &P::chroma_guide_px},
      {"chroma_guide_eps", &P::chroma_guide_eps}, {"canopy_area_fraction", &P::canopy_area_fraction}, {"opening_m", &P::opening_m}, {"blur_m", &P::blur_m},
      {"vegetation_red_weight", &P::vegetation_red_weight}, {"hue_min_saturation", &P::hue_min_saturation},
      {"hue_min_value", &P::hue_min_value}, {"hue_colourful_saturation", &P::hue_colourful_saturation},
      {"soil_hue_max", &P::soil_hue_max}, {"radius_percentile", &P::radius_percentile},
      {"seed_blur", &P::seed_blur}, {"shape_weight", &P::shape_weight}, {"seed_separation", &P::seed_separation},
      {"seed_depth_fraction", &P::seed_depth_fraction}, {"crown_reach", &P::crown_reach},
      {"position_reach", &P::position_reach}, {"noise_area_m2", &P::noise_area_m2},
      {"min_area_fraction", &P::min_area_fraction}, {"shade_fraction", &P::shade_fraction},
      {"border_fraction", &P::border_fraction}};
  std::set<std::string> names;
  for (const auto& e : extractorParamTable()) {
    EXPECT_TRUE(names.insert(e.name).second) << e.name << " twice";
    const auto it = expected.find(e.name);
    EXPECT_TRUE(it != expected.end() && it->second == e.field) << e.name << " is not the auto-mode field of its name";
    EXPECT_EQ(findExtractorParam(e.name), &e);
  }
  EXPECT_EQ(names.size(), expected.size());
  EXPECT_EQ(findExtractorParam("mode"), nullptr);
}

TEST(ExtractorParams, AValueOutOfRangeIsRefusedByName) {
  CanopyExtractorParams p;
  const ExtractorParamInfo& e = *findExtractorParam("seed_separation");
  try {
    setExtractorParam(p, e, -1);
    FAIL() << "seed_separation -1 accepted";
  } catch (const std::invalid_argument& err) {
    EXPECT_EQ(std::string(err.what()), "seed_separation: must be in (0, inf), got -1");
  }
  EXPECT_EQ(p.seed_separation, CanopyExtractorParams{}.seed_separation) << "a refused value must not be set";
  EXPECT_THROW(setExtractorParam(p, *findExtractorParam("radius_percentile"), 1.5), std::invalid_argument);
  EXPECT_THROW(setExtractorParam(p, *findExtractorParam("hue_min_value"), 256), std::invalid_argument);
  EXPECT_THROW(setExtractorParam(p, *findExtractorParam("blur_m"), std::nan("")), std::invalid_argument);
  setExtractorParam(p, e, 1.2);
  EXPECT_EQ(p.seed_separation, 1.2);

  p.opening_m = -0.5;  // set directly: the extraction checks the whole struct by the table
  try {
    checkExtractorParams(p);
    FAIL() << "opening_m -0.5 accepted";
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(std::string(err.what()).find("opening_m: must be in [0, inf), got -0.5"), std::string::npos);
  }
}
