// The localizer's parameter table: complete (every field of LocalizerParams has its entry), and
// the one place where names, kinds and ranges are checked.
#include <gtest/gtest.h>

#include <set>
#include <stdexcept>
#include <string>
#include <utility>

#include "canopy_mcl/localizer_params.h"

using namespace canopy_mcl;

namespace {

// Aggregate field counting, as Boost.PFR does: the most initializers T{...} accepts.
struct AnyValue {
  template <class U>
  constexpr operator U() const noexcept { return U{}; }
};

template <class T, class Seq, class = void>
struct BraceInitializable : std::false_type {};
template <class T, size_t... I>
struct BraceInitializable<T, std::index_sequence<I...>,
                          std::void_t<decltype(T{(void(I), AnyValue{})...})>> : std::true_type {};

template <class T, size_t N = 0>
constexpr size_t fieldCount() {
  if constexpr (N < 64 && BraceInitializable<T, std::make_index_sequence<N + 1>>::value)
    return fieldCount<T, N + 1>();
  else
    return N;
}

const void* address(const LocalizerParamInfo& e, LocalizerParams& p) {
  return std::visit([](auto* f) -> const void* { return f; }, e.field(p));
}

}  // namespace

TEST(LocalizerParamTable, HasOneEntryPerFieldOfLocalizerParams) {
  // LocalizerParams holds two parameter structs (laser, odom) besides its own fields.
  const size_t leaves = fieldCount<LocalizerParams>() - 2 + fieldCount<LikelihoodFieldParams>() +
                        fieldCount<MotionParams>();
  EXPECT_EQ(localizerParamTable().size(), leaves)
      << "a field of LocalizerParams (or of its laser / odom structs) has no entry in "
         "localizerParamTable(), or an entry has no field";
  LocalizerParams p;
  std::set<const void*> fields;
  std::set<std::string> names;
  for (const auto& e : localizerParamTable()) {
    EXPECT_TRUE(fields.insert(address(e, p)).second) << e.name << " shares its field";
    EXPECT_TRUE(names.insert(e.name).second) << e.name << " is listed twice";
    EXPECT_GT(std::string(e.description).size(), 10u) << e.name << " has no description";
  }
}

TEST(LocalizerParamTable, DefaultsAreTheStructsAndValid) {
  const LocalizerParams p;
  EXPECT_NO_THROW(validate(p));
  EXPECT_EQ(std::get<int64_t>(getParam(p, "max_particles")), 20000);
  EXPECT_EQ(std::get<std::string>(getParam(p, "laser_model_type")), "likelihood_field");
  EXPECT_DOUBLE_EQ(std::get<double>(getParam(p, "odom_alpha3")), 0.10);
  EXPECT_EQ(std::get<int64_t>(getParam(p, "seed")), 1);
}

TEST(LocalizerParamTable, EverySettingReachesItsField) {
  // A value inside each range, set by name, must come back by name and change the struct.
  for (const auto& e : localizerParamTable()) {
    LocalizerParams p;
    const ParamValue before = getParam(p, e.name);
    ParamValue other;
    if (e.kind == LocalizerParamInfo::Kind::kChoice) {
      other = e.choices.back() == std::get<std::string>(before) ? e.choices.front() : e.choices.back();
    } else if (e.kind == LocalizerParamInfo::Kind::kBool) {
      other = !std::get<bool>(before);
    } else if (e.kind == LocalizerParamInfo::Kind::kInteger) {
      other = std::get<int64_t>(before) + 1;
    } else {
      const double v = std::get<double>(before);
      other = v > e.min + 1e-3 ? (v + e.min) / 2 : v + 1e-3;
    }
    setParam(p, e.name, other);
    EXPECT_EQ(getParam(p, e.name), other) << e.name;
    EXPECT_NE(getParam(p, e.name), before) << e.name;
  }
}

TEST(LocalizerParamTable, RefusesBadValuesByName) {
  LocalizerParams p;
  auto message = [&](const std::string& name, const ParamValue& v) {
    try {
      setParam(p, name, v);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message("max_particles", std::string("lots")), "max_particles: must be a number, got 'lots'");
  EXPECT_EQ(message("min_particles", 2.9), "min_particles: must be an integer, got 2.9");
  EXPECT_EQ(message("laser_z_hit", 2.0), "laser_z_hit: must be in [0, 1], got 2");
  EXPECT_EQ(message("kld_resampler", std::string("fast")), "kld_resampler: must be one of amcl, mrpt, got 'fast'");
  EXPECT_EQ(message("laser_model_type", int64_t{1}),
            "laser_model_type: must be one of likelihood_field, mrpt_likelihood_field, got 1");
  EXPECT_EQ(message("amcl_thing", 1.0), "unknown localizer parameter 'amcl_thing'");
  EXPECT_EQ(message("do_beamskip", int64_t{1}), "do_beamskip: must be true or false, got 1");
  EXPECT_EQ(message("max_particles", true), "max_particles: must be a number or a name, got true");
  EXPECT_NE(message("laser_sigma_hit", std::nan("")), "accepted");
  EXPECT_NE(message("kld_err", 0.0), "accepted");
  // refused values leave the parameters as they were
  EXPECT_EQ(std::get<int64_t>(getParam(p, "max_particles")), 20000);
  // integers given as integral reals (YAML 2e4) and reals given as integers are fine
  setParam(p, "max_particles", 3e4);
  setParam(p, "laser_sigma_hit", int64_t{1});
  EXPECT_EQ(p.max_particles, 30000);
  EXPECT_DOUBLE_EQ(p.laser.sigma_hit, 1.0);
}

TEST(LocalizerParamTable, ValidateChecksRangesAndCombinations) {
  LocalizerParams p;
  p.laser.max_beams = 1;
  EXPECT_THROW(validate(p), std::invalid_argument);
  EXPECT_THROW(validate(p.laser), std::invalid_argument);
  p = {};
  p.odom.alpha2 = -0.1;
  EXPECT_THROW(validate(p.odom), std::invalid_argument);
  p = {};
  p.min_particles = 5000, p.max_particles = 4000;
  EXPECT_THROW(validate(p), std::invalid_argument);
  p = {};
  p.recovery_alpha_fast = p.recovery_alpha_slow;
  EXPECT_THROW(validate(p), std::invalid_argument);
  p.recovery_alpha_slow = 0;  // recovery off: any fast rate
  EXPECT_NO_THROW(validate(p));
  p = {};
  p.initial_heading_min = 1, p.initial_heading_max = 0;
  EXPECT_THROW(validate(p), std::invalid_argument);
}
