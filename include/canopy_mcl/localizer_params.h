// The localizer's parameters, each defined once.
//
// LocalizerParams holds them (its member initializers are the defaults: the paper's amcl.launch
// values); localizerParamTable() describes each one (its amcl name, kind, unit, range and a
// one-line description). The nodelet reads its ROS parameters through the table, the Python
// binding converts dicts through it, the campaign config is checked by it and
// docs/parameters.md is generated from it.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "canopy_mcl/likelihood_field.h"
#include "canopy_mcl/motion_model.h"

namespace canopy_mcl {

enum class KldResampler {
  kAmcl,   // ours: amcl's order (weight, then resample) and draw, recovery mixed into the draw
  kMrpt,   // MRPT's pfStandardProposal KLD step (resample, then weight), kept as the reference
};

enum class LaserModel {
  kLikelihoodField,      // amcl's likelihood_field: 1 + sum of p^3 (a precomputed uint8 field)
  kMrptLikelihoodField,  // MRPT's lmLikelihoodField_Thrun: product of beam likelihoods
};

// The paper's one change to amcl's defaults: global-localization and recovery particles take
// headings within +-5 deg (its vehicle never turns and the UAV images are north-up). The
// "paper" preset (heading "narrow" in the tools and launch files); amcl's +-pi is the default.
inline constexpr double kPaperHeadingRange = 0.087;  // rad

struct LocalizerParams {
  int min_particles = 1000;              // also known as amcl's min_particles
  int max_particles = 20000;             // max_particles
  double kld_err = 0.01;                 // kld_err
  double kld_z = 0.99;                   // kld_z: used as the normal quantile itself, as amcl does
  double kld_bin_xy = 0.5;               // m; amcl's kd-tree bin, fixed there
  double kld_bin_phi = 10 * M_PI / 180;  // rad; likewise
  double update_min_d = 0.2;             // update_min_d, m
  double update_min_a = M_PI / 6;        // update_min_a, rad
  int resample_interval = 2;             // resample_interval
  double recovery_alpha_slow = 0.001;    // recovery_alpha_slow (0 disables recovery)
  double recovery_alpha_fast = 0.1;      // recovery_alpha_fast
  // Not in amcl. The recovery averages start once the particles' position std falls below this
  // (m), i.e. when the filter has first settled: started during the global search, the slow
  // average would stay pinned to the search's low likelihood for ~1/alpha_slow updates and a
  // kidnapping would go unnoticed. After an injection they keep running (not reset, unlike amcl).
  double recovery_start_std = 1.0;
  // Not in amcl. Random particles only once the fast average has dropped more than this fraction
  // below the slow one: w_diff = max(0, 1 - w_fast / ((1 - drop) w_slow)). A place whose canopies
  // fit a little worse than the last one (another aisle) is not a lost robot.
  double recovery_min_drop = 0.2;
  // Not in amcl. Until the filter has first settled, this share of each resampling's draws are
  // random free poses: the global search keeps sampling the map. With it, "settled" is judged on
  // the heaviest cluster (nearly all the non-random weight, std below recovery_start_std).
  double search_random_share = 0;
  // Not in amcl. At the first scan after global localization, this many candidate poses per KLD
  // bin (kld_bin_xy^2 x kld_bin_phi) of the free space and heading range, uniform, are weighed
  // with that scan, and max_particles of them drawn by weight (at least max_particles and at most
  // kMaxGlobalCandidatesFactor x max_particles candidates). amcl's start, max_particles uniform
  // poses, leaves on average 1-2 particles near the truth on a 600 m^2 map with a +-pi heading,
  // often none (bench/global_start_diagnosis.py). 10 leaves a bin without a candidate with
  // probability e^-10; 0: amcl's start.
  double global_candidates_per_bin = 10;
  double initial_heading_min = -M_PI;    // rad: global/recovery particles' heading range
  double initial_heading_max = M_PI;     // (amcl's; the paper narrowed it: kPaperHeadingRange)
  LaserModel laser_model = LaserModel::kLikelihoodField;  // laser_model_type
  KldResampler resampler = KldResampler::kAmcl;           // kld_resampler
  bool selective_resampling = false;     // selective_resampling: resample only when N_eff < N / 2
  LikelihoodFieldParams laser;           // laser_z_hit, laser_z_rand, laser_sigma_hit, ...,
                                         // do_beamskip, beam_skip_*
  MotionParams odom;                     // odom_model_type, odom_alpha1..5
  uint64_t seed = 1;                     // seed of the filter's random draws
  // Not in amcl. Threads that move and weigh the particles (OpenMP); the result is the same bits
  // for any count (particle_blocks.h). Campaigns run one per Dask worker.
  int threads = 1;
};

// The most candidates of a global start, as a multiple of max_particles (memory: 32 bytes each).
constexpr int kMaxGlobalCandidatesFactor = 50;

// A parameter's value as it arrives from a YAML, the parameter server or a Python dict.
using ParamValue = std::variant<int64_t, double, std::string, bool>;

struct LocalizerParamInfo {
  enum class Kind { kInteger, kReal, kChoice, kBool };
  using Field = std::variant<int*, double*, uint64_t*, LaserModel*, KldResampler*, OdomModel*, bool*>;

  const char* name;         // ROS parameter and dict key: amcl's name where the meaning is amcl's
  Kind kind;
  Field (*field)(LocalizerParams&);
  double min, max;          // numbers: the allowed range
  bool min_open, max_open;  // whether min / max themselves are excluded
  std::vector<std::string> choices;  // kChoice: the accepted names, in the enum's order
  const char* unit;         // "" when none
  bool amcl;                // true when ROS amcl has this parameter with this meaning
  const char* description;
};

// Every field of LocalizerParams (nested ones included), in the order of the docs.
const std::vector<LocalizerParamInfo>& localizerParamTable();
// The entry of this name; throws std::invalid_argument for an unknown name.
const LocalizerParamInfo& localizerParamInfo(const std::string& name);

// Sets one parameter by name. Integers accept integral reals (2e4), reals accept integers,
// choices take one of their names, booleans only true or false. Throws std::invalid_argument naming the parameter for an
// unknown name, a value of the wrong kind or one outside the range; `p` is then unchanged.
void setParam(LocalizerParams& p, const std::string& name, const ParamValue& value);
ParamValue getParam(const LocalizerParams& p, const std::string& name);
std::string toString(const ParamValue& v);

// Throws std::invalid_argument naming the first bad parameter: a value outside its range (the
// table's), or values that only clash together (max_particles below min_particles, ...).
void validate(const LocalizerParams& p);

}  // namespace canopy_mcl
