#include "canopy_mcl/amcl_interface.h"

#include <cmath>
#include <stdexcept>

namespace canopy_mcl {

namespace {

constexpr double kUnset = NAN;  // a start pose that is not given

// name, default, unit, amcl, description
const std::vector<NodeParamInfo> kNodeTable = {
    {"global_frame_id", std::string("map"), "", true, "The map frame (REP 105)."},
    {"odom_frame_id", std::string("odom"), "", true, "The odometry frame."},
    {"base_frame_id", std::string("base_link"), "", true, "The robot's frame; scans in other frames are mounted by tf."},
    {"transform_tolerance", 0.1, "s", true, "The map -> odom transform is stamped this far ahead."},
    {"tf_broadcast", true, "", true, "Broadcast map -> odom."},
    {"use_map_topic", false, "", true, "Take the map from the map topic; false: once from the static_map service."},
    {"first_map_only", false, "", true, "With use_map_topic: keep the first map, ignore later ones."},
    {"save_pose_rate", 0.5, "Hz", true,
     "Store the last estimate as initial_pose_* and initial_cov_* at this rate (a restart resumes); -1: never."},
    {"gui_publish_rate", -1.0, "Hz", true, "Most particlecloud messages per second; -1: every resampling."},
    {"initial_pose_x", kUnset, "m", false,
     "Start from this pose (refused when the first scans fit a place elsewhere better); unset: global localization (amcl: 0)."},
    {"initial_pose_y", kUnset, "m", false, "With initial_pose_x."},
    {"initial_pose_a", kUnset, "rad", false, "With initial_pose_x (unset: 0)."},
    {"initial_cov_xx", 0.25, "m^2", true, "The start pose's variance in x."},
    {"initial_cov_yy", 0.25, "m^2", true, "The start pose's variance in y."},
    {"initial_cov_aa", 0.0076, "rad^2", false, "The start pose's variance in heading (amcl: (pi/12)^2)."},
    {"use_odom_topic", false, "", false, "Odometry from nav_msgs/Odometry on odom instead of tf."},
    {"odom_max_speed", 10.0, "m/s", false,
     "Odometry moving faster than this between scans (plus 1 m) is a jump: warned, and a global search; 0: off."},
    {"expected_beams", int64_t{0}, "", false, "Refuse scans with another beam count; 0: any count."},
    {"scan_queue_size", int64_t{100}, "", false, "Scans queued while the filter is busy (amcl: 100, fixed)."},
};

using S = AmclParamInfo::Status;

const std::vector<AmclParamInfo> kAmclTable = {
    {"min_particles", "100", S::kSame, ""},
    {"max_particles", "5000", S::kSame, ""},
    {"kld_err", "0.01", S::kSame, ""},
    {"kld_z", "0.99", S::kSame, ""},
    {"update_min_d", "0.2", S::kSame, ""},
    {"update_min_a", "pi/6", S::kSame, ""},
    {"resample_interval", "2", S::kSame, ""},
    {"transform_tolerance", "0.1", S::kSame, ""},
    {"recovery_alpha_slow", "0 (off)", S::kDifferent,
     "the averages start once the filter has settled (recovery_start_std), and random particles come only when "
     "the fast average is recovery_min_drop below the slow one: a place that fits a little worse is not a lost "
     "robot (docs/localization.md)"},
    {"recovery_alpha_fast", "0 (off)", S::kDifferent, "as recovery_alpha_slow"},
    {"initial_pose_x", "0", S::kDifferent,
     "unset: global localization (amcl starts at 0, 0, 0); a pose the first scans contradict is refused for a global search"},
    {"initial_pose_y", "0", S::kDifferent, "as initial_pose_x"},
    {"initial_pose_a", "0", S::kDifferent, "as initial_pose_x"},
    {"initial_cov_xx", "0.25", S::kSame, ""},
    {"initial_cov_yy", "0.25", S::kSame, ""},
    {"initial_cov_aa", "(pi/12)^2", S::kDifferent, "default 0.0076 rad^2, the paper's (amcl: (pi/12)^2)"},
    {"gui_publish_rate", "-1", S::kSame, ""},
    {"save_pose_rate", "0.5", S::kSame, ""},
    {"use_map_topic", "false", S::kSame, ""},
    {"first_map_only", "false", S::kSame, ""},
    {"selective_resampling", "false", S::kSame, ""},
    {"laser_min_range", "-1", S::kSame, ""},
    {"laser_max_range", "-1", S::kSame, ""},
    {"laser_max_beams", "30", S::kSame, ""},
    {"laser_z_hit", "0.95", S::kSame, ""},
    {"laser_z_short", "0.1", S::kNotApplicable, "the beam model's: not implemented (laser_model_type)"},
    {"laser_z_max", "0.05", S::kNotApplicable, "the beam model's"},
    {"laser_z_rand", "0.05", S::kSame, ""},
    {"laser_sigma_hit", "0.2", S::kSame, ""},
    {"laser_lambda_short", "0.1", S::kNotApplicable, "the beam model's"},
    {"laser_likelihood_max_dist", "2.0", S::kSame, ""},
    {"laser_model_type", "likelihood_field", S::kDifferent,
     "likelihood_field (amcl's) or mrpt_likelihood_field (MRPT's product of beams); likelihood_field_prob is "
     "taken as likelihood_field, whose beam skipping is do_beamskip here; beam is refused: a virtual canopy scan "
     "has no short readings or max-range returns for its terms to model"},
    {"do_beamskip", "false", S::kDifferent, "default true, and in likelihood_field (amcl: false, likelihood_field_prob only)"},
    {"beam_skip_distance", "0.5", S::kSame, ""},
    {"beam_skip_threshold", "0.3", S::kSame, ""},
    {"beam_skip_error_threshold", "0.9", S::kSame, ""},
    {"odom_model_type", "diff", S::kSame, ""},
    {"odom_alpha1", "0.2", S::kSame, ""},
    {"odom_alpha2", "0.2", S::kSame, ""},
    {"odom_alpha3", "0.2", S::kSame, ""},
    {"odom_alpha4", "0.2", S::kSame, ""},
    {"odom_alpha5", "0.2", S::kSame, ""},
    {"odom_frame_id", "odom", S::kSame, ""},
    {"base_frame_id", "base_link", S::kSame, ""},
    {"global_frame_id", "map", S::kSame, ""},
    {"tf_broadcast", "true", S::kSame, ""},
    {"restore_defaults", "false", S::kNotApplicable,
     "amcl's dynamic_reconfigure switch: every parameter here is reconfigurable, set the defaults' values instead"},
};

}  // namespace

const std::vector<NodeParamInfo>& nodeParameters() { return kNodeTable; }

const NodeParamInfo& nodeParameter(const std::string& name) {
  for (const auto& p : kNodeTable)
    if (name == p.name) return p;
  throw std::invalid_argument("unknown node parameter '" + name + "'");
}

const std::vector<AmclParamInfo>& amclParameters() { return kAmclTable; }

const char* toString(AmclParamInfo::Status s) {
  switch (s) {
    case S::kSame: return "same";
    case S::kDifferent: return "different";
    case S::kNotApplicable: return "not applicable";
  }
  return "?";
}

ParamOwner ownerOf(const std::string& name) {
  for (const auto& p : localizerParamTable())
    if (name == p.name) return ParamOwner::kLocalizer;
  for (const auto& p : kNodeTable)
    if (name == p.name) return ParamOwner::kNode;
  for (const auto& p : kAmclTable)
    if (name == p.name) return ParamOwner::kAmclOnly;
  return ParamOwner::kUnknown;
}

}  // namespace canopy_mcl
