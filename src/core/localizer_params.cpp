#include "canopy_mcl/localizer_params.h"

#include <limits>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace canopy_mcl {

namespace {

using Info = LocalizerParamInfo;
using Kind = Info::Kind;
constexpr double kInf = std::numeric_limits<double>::infinity();

#define CANOPY_FIELD(member) [](LocalizerParams& p) -> Info::Field { return &p.member; }

// name, kind, field, min, max, min_open, max_open, choices, unit, amcl, description
const std::vector<Info> kTable = {
    {"min_particles", Kind::kInteger, CANOPY_FIELD(min_particles), 1, kInf, false, false, {}, "", true,
     "Fewest particles KLD sampling keeps."},
    {"max_particles", Kind::kInteger, CANOPY_FIELD(max_particles), 1, kInf, false, false, {}, "", true,
     "Most particles; global localization starts with this many."},
    {"kld_err", Kind::kReal, CANOPY_FIELD(kld_err), 0, 1, true, true, {}, "", true,
     "KLD sampling: largest error between the true and the estimated distribution."},
    {"kld_z", Kind::kReal, CANOPY_FIELD(kld_z), 0, kInf, true, false, {}, "", true,
     "KLD sampling: upper standard normal quantile, used as the quantile itself (as amcl)."},
    {"kld_bin_xy", Kind::kReal, CANOPY_FIELD(kld_bin_xy), 0, kInf, true, false, {}, "m", false,
     "KLD bin and cluster cell size in x and y (fixed at 0.5 in amcl's kd-tree)."},
    {"kld_bin_phi", Kind::kReal, CANOPY_FIELD(kld_bin_phi), 0, 2 * M_PI, true, false, {}, "rad", false,
     "KLD bin and cluster cell size in heading (fixed at 10 deg in amcl's kd-tree)."},
    {"update_min_d", Kind::kReal, CANOPY_FIELD(update_min_d), 0, kInf, false, false, {}, "m", true,
     "Translation that triggers a filter update."},
    {"update_min_a", Kind::kReal, CANOPY_FIELD(update_min_a), 0, kInf, false, false, {}, "rad", true,
     "Rotation that triggers a filter update."},
    {"resample_interval", Kind::kInteger, CANOPY_FIELD(resample_interval), 1, kInf, false, false, {}, "", true,
     "Filter updates between resamplings."},
    {"recovery_alpha_slow", Kind::kReal, CANOPY_FIELD(recovery_alpha_slow), 0, 1, false, false, {}, "", true,
     "Rate of the slow likelihood average for recovery; 0 disables recovery."},
    {"recovery_alpha_fast", Kind::kReal, CANOPY_FIELD(recovery_alpha_fast), 0, 1, false, false, {}, "", true,
     "Rate of the fast likelihood average; must exceed recovery_alpha_slow when recovery is on."},
    {"recovery_start_std", Kind::kReal, CANOPY_FIELD(recovery_start_std), 0, kInf, true, false, {}, "m", false,
     "The recovery averages start once the particles' position std is below this (first settled)."},
    {"recovery_min_drop", Kind::kReal, CANOPY_FIELD(recovery_min_drop), 0, 1, false, true, {}, "", false,
     "Random particles only once the fast average is this fraction below the slow one."},
    {"search_random_share", Kind::kReal, CANOPY_FIELD(search_random_share), 0, 1, false, true, {}, "", false,
     "Share of random free poses in each resampling until the filter first settles (0: none)."},
    {"global_candidates_per_bin", Kind::kReal, CANOPY_FIELD(global_candidates_per_bin), 0, kInf, false, false, {},
     "", false,
     "Global start: candidate poses per KLD bin weighed with the first scan, max_particles drawn (0: amcl's)."},
    {"initial_heading_min", Kind::kReal, CANOPY_FIELD(initial_heading_min), -2 * M_PI, 2 * M_PI, false, false,
     {}, "rad", false, "Lowest heading of global-localization and recovery particles (amcl's; the paper's preset: -0.087)."},
    {"initial_heading_max", Kind::kReal, CANOPY_FIELD(initial_heading_max), -2 * M_PI, 2 * M_PI, false, false,
     {}, "rad", false, "Highest heading of global-localization and recovery particles (amcl's; the paper's preset: 0.087)."},
    {"kld_resampler", Kind::kChoice, CANOPY_FIELD(resampler), 0, 0, false, false, {"amcl", "mrpt"}, "", false,
     "amcl: amcl's order and draw (weight, then resample); mrpt: MRPT's KLD step, the reference."},
    {"selective_resampling", Kind::kBool, CANOPY_FIELD(selective_resampling), 0, 0, false, false, {}, "", true,
     "Resample only when the effective sample size is below half the particles (kld_resampler amcl)."},
    {"laser_model_type", Kind::kChoice, CANOPY_FIELD(laser_model), 0, 0, false, false,
     {"likelihood_field", "mrpt_likelihood_field"}, "", true,
     "likelihood_field: amcl's (1 + sum of p^3); mrpt_likelihood_field: MRPT's product of beams."},
    {"laser_max_beams", Kind::kInteger, CANOPY_FIELD(laser.max_beams), 2, kInf, false, false, {}, "", true,
     "Beams of each scan the laser model uses, evenly spread."},
    {"laser_min_range", Kind::kReal, CANOPY_FIELD(laser.min_range), -1, kInf, false, false, {}, "m", true,
     "Readings below this are no return; -1: the scan's range_min."},
    {"laser_max_range", Kind::kReal, CANOPY_FIELD(laser.max_range), -1, kInf, false, false, {}, "m", true,
     "Readings at or beyond this are no return (z_rand's range); -1: the scan's range_max."},
    {"laser_z_hit", Kind::kReal, CANOPY_FIELD(laser.z_hit), 0, 1, false, false, {}, "", true,
     "Weight of the Gaussian hit term."},
    {"laser_z_rand", Kind::kReal, CANOPY_FIELD(laser.z_rand), 0, 1, false, false, {}, "", true,
     "Weight of the uniform random term."},
    {"laser_sigma_hit", Kind::kReal, CANOPY_FIELD(laser.sigma_hit), 0, kInf, true, false, {}, "m", true,
     "Standard deviation of the hit term."},
    {"laser_likelihood_max_dist", Kind::kReal, CANOPY_FIELD(laser.max_dist), 0, kInf, true, false, {}, "m", true,
     "Distance from the canopies' edge (outside or inside) beyond which the field is flat."},
    {"do_beamskip", Kind::kBool, CANOPY_FIELD(laser.do_beamskip), 0, 0, false, false, {}, "", true,
     "Leave out beams that little of the particles' weight agrees with (the map lacks what they hit)."},
    {"beam_skip_distance", Kind::kReal, CANOPY_FIELD(laser.beam_skip_distance), 0, kInf, true, false, {}, "m", true,
     "Beam skipping: a particle agrees with a beam whose end point is this near an outline."},
    {"beam_skip_threshold", Kind::kReal, CANOPY_FIELD(laser.beam_skip_threshold), 0, 1, false, false, {}, "", true,
     "Beam skipping: a beam is used when more than this share of the weight agrees with it."},
    {"beam_skip_error_threshold", Kind::kReal, CANOPY_FIELD(laser.beam_skip_error_threshold), 0, 1, false, false,
     {}, "", true, "Beam skipping: when this share of the beams or more would be left out, all are used."},
    {"odom_model_type", Kind::kChoice, CANOPY_FIELD(odom.type), 0, 0, false, false,
     {"diff", "omni", "diff-corrected", "omni-corrected"}, "", true,
     "amcl's motion models: diff drive or omni; -corrected: alpha sums are variances (the paper: omni-corrected)."},
    {"odom_alpha1", Kind::kReal, CANOPY_FIELD(odom.alpha1), 0, kInf, false, false, {}, "", true,
     "diff: rotation noise from rotation; omni: translation and strafe noise from rotation."},
    {"odom_alpha2", Kind::kReal, CANOPY_FIELD(odom.alpha2), 0, kInf, false, false, {}, "", true,
     "Rotation noise from translation (both models)."},
    {"odom_alpha3", Kind::kReal, CANOPY_FIELD(odom.alpha3), 0, kInf, false, false, {}, "", true,
     "Translation noise from translation (both models)."},
    {"odom_alpha4", Kind::kReal, CANOPY_FIELD(odom.alpha4), 0, kInf, false, false, {}, "", true,
     "diff: translation noise from rotation; omni: rotation noise from rotation."},
    {"odom_alpha5", Kind::kReal, CANOPY_FIELD(odom.alpha5), 0, kInf, false, false, {}, "", true,
     "omni only: strafe noise from translation."},
    {"seed", Kind::kInteger, CANOPY_FIELD(seed), 0, 9223372036854775807.0, false, false, {}, "", false,
     "Seed of the filter's random draws: the same seed and input give the same run."},
    {"threads", Kind::kInteger, CANOPY_FIELD(threads), 1, 64, false, false, {}, "", false,
     "Threads that move and weigh the particles; any count gives the same result, bit for bit."},
};

#undef CANOPY_FIELD

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string rangeText(const Info& e) {
  std::string lo = e.min == -kInf ? "(-inf" : (e.min_open ? "(" : "[") + number(e.min);
  std::string hi = e.max == kInf ? "inf)" : number(e.max) + (e.max_open ? ")" : "]");
  return lo + ", " + hi;
}

[[noreturn]] void fail(const Info& e, const std::string& why) {
  throw std::invalid_argument(std::string(e.name) + ": " + why);
}

void checkRange(const Info& e, double v) {
  const bool ok = std::isfinite(v) && (e.min_open ? v > e.min : v >= e.min) &&
                  (e.max_open ? v < e.max : v <= e.max);
  if (!ok) fail(e, "must be in " + rangeText(e) + ", got " + number(v));
}

// The value as the entry's kind, refused when of another kind or out of range.
double asNumber(const Info& e, const ParamValue& v) {
  double x;
  if (const auto* i = std::get_if<int64_t>(&v)) {
    x = static_cast<double>(*i);
  } else if (const auto* d = std::get_if<double>(&v)) {
    x = *d;
    if (e.kind == Kind::kInteger && std::isfinite(x) && x != std::floor(x))
      fail(e, "must be an integer, got " + number(x));
  } else {
    fail(e, "must be a number, got '" + std::get<std::string>(v) + "'");
  }
  checkRange(e, x);
  return x;
}

template <class Enum>
Enum asChoice(const Info& e, const ParamValue& v) {
  std::string names;
  for (const auto& c : e.choices) names += (names.empty() ? "" : ", ") + c;
  const auto* s = std::get_if<std::string>(&v);
  if (!s) fail(e, "must be one of " + names + ", got " + toString(v));
  for (size_t k = 0; k < e.choices.size(); ++k)
    if (*s == e.choices[k]) return static_cast<Enum>(k);
  fail(e, "must be one of " + names + ", got '" + *s + "'");
}

void assign(const Info& e, LocalizerParams& p, const ParamValue& v) {
  if (std::holds_alternative<bool>(v) != (e.kind == Kind::kBool))
    fail(e, e.kind == Kind::kBool ? "must be true or false, got " + toString(v)
                                  : "must be a number or a name, got " + toString(v));
  std::visit(
      [&](auto* field) {
        using T = std::remove_pointer_t<decltype(field)>;
        if constexpr (std::is_same_v<T, bool>) {
          *field = std::get<bool>(v);
        } else if constexpr (std::is_enum_v<T>) {
          *field = asChoice<T>(e, v);
        } else {
          const double x = asNumber(e, v);
          // integers as given, not through a double (seeds above 2^53)
          const auto* i = std::get_if<int64_t>(&v);
          *field = i && std::is_integral_v<T> ? static_cast<T>(*i) : static_cast<T>(x);
        }
      },
      e.field(p));
}

ParamValue read(const Info& e, const LocalizerParams& p) {
  return std::visit(
      [&](auto* field) -> ParamValue {
        using T = std::remove_pointer_t<decltype(field)>;
        if constexpr (std::is_enum_v<T>) {
          const auto k = static_cast<size_t>(*field);
          if (k >= e.choices.size()) fail(e, "holds no valid choice");
          return e.choices[k];
        }
        else if constexpr (std::is_same_v<T, bool>) return *field;
        else if constexpr (std::is_floating_point_v<T>) return static_cast<double>(*field);
        else return static_cast<int64_t>(*field);
      },
      e.field(const_cast<LocalizerParams&>(p)));  // read only
}

// Checks the table's ranges of the entries whose field lies inside `part` (the whole struct or
// one of its nested parameter structs).
template <class Part>
void checkRanges(const LocalizerParams& all, const Part& part) {
  const char* lo = reinterpret_cast<const char*>(&part);
  for (const Info& e : kTable) {
    const void* at = std::visit([](auto* f) -> const void* { return f; },
                                e.field(const_cast<LocalizerParams&>(all)));
    const char* c = static_cast<const char*>(at);
    if (c < lo || c >= lo + sizeof(Part)) continue;
    if (e.kind == Kind::kChoice) {
      read(e, all);  // throws for an enum value out of range
    } else if (e.kind == Kind::kBool) {
      continue;
    } else {
      const ParamValue v = read(e, all);
      const double x = std::holds_alternative<double>(v) ? std::get<double>(v)
                                                         : static_cast<double>(std::get<int64_t>(v));
      checkRange(e, x);
    }
  }
}

}  // namespace

const std::vector<LocalizerParamInfo>& localizerParamTable() { return kTable; }

const LocalizerParamInfo& localizerParamInfo(const std::string& name) {
  for (const Info& e : kTable)
    if (name == e.name) return e;
  throw std::invalid_argument("unknown localizer parameter '" + name + "'");
}

void setParam(LocalizerParams& p, const std::string& name, const ParamValue& value) {
  assign(localizerParamInfo(name), p, value);
}

ParamValue getParam(const LocalizerParams& p, const std::string& name) {
  return read(localizerParamInfo(name), p);
}

std::string toString(const ParamValue& v) {
  if (const auto* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  if (const auto* i = std::get_if<int64_t>(&v)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&v)) return number(*d);
  return "'" + std::get<std::string>(v) + "'";
}

void validate(const LikelihoodFieldParams& laser) {
  LocalizerParams all;
  all.laser = laser;
  checkRanges(all, all.laser);
  if (laser.z_hit + laser.z_rand <= 0)
    throw std::invalid_argument("laser_z_hit and laser_z_rand must not both be 0");
  if (laser.min_range != -1 && laser.min_range < 0)
    throw std::invalid_argument("laser_min_range must be -1 (the scan's) or >= 0");
  if (laser.max_range != -1 && !(laser.max_range > 0))
    throw std::invalid_argument("laser_max_range must be -1 (the scan's) or > 0");
  if (laser.max_range > 0 && laser.min_range >= laser.max_range)
    throw std::invalid_argument("laser_min_range must be below laser_max_range");
}

void validate(const MotionParams& odom) {
  LocalizerParams all;
  all.odom = odom;
  checkRanges(all, all.odom);
}

void validate(const LocalizerParams& p) {
  checkRanges(p, p);
  if (p.max_particles < p.min_particles)
    throw std::invalid_argument("max_particles (" + std::to_string(p.max_particles) +
                                ") must be >= min_particles (" + std::to_string(p.min_particles) + ")");
  if (p.recovery_alpha_slow > 0 && !(p.recovery_alpha_fast > p.recovery_alpha_slow))
    throw std::invalid_argument("recovery_alpha_fast must exceed recovery_alpha_slow (or set "
                                "recovery_alpha_slow 0 to disable recovery)");
  if (p.initial_heading_min > p.initial_heading_max)
    throw std::invalid_argument("initial_heading_min must not exceed initial_heading_max");
  validate(p.laser);
}

}  // namespace canopy_mcl
