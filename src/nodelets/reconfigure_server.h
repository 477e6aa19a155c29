// dynamic_reconfigure's protocol (rqt_reconfigure, dynparam) for the localizer's parameter table,
// served from the table itself: no generated .cfg, so each parameter stays defined once
// (localizer_params.h). ROS layer only.
//
// Publishes   ~parameter_descriptions (dynamic_reconfigure/ConfigDescription, latched)
//             ~parameter_updates (dynamic_reconfigure/Config, latched)
// Services    ~set_parameters (dynamic_reconfigure/Reconfigure)
#pragma once

#include <dynamic_reconfigure/Config.h>
#include <dynamic_reconfigure/ConfigDescription.h>
#include <dynamic_reconfigure/Reconfigure.h>
#include <ros/ros.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>

#include "canopy_mcl/localizer_params.h"

namespace canopy_mcl {

class ReconfigureServer {
 public:
  // apply(next, error): takes the new parameters (already validated); false and `error` keep the
  // current ones.
  using Apply = std::function<bool(const LocalizerParams&, std::string& error)>;

  ReconfigureServer(ros::NodeHandle& pnh, const LocalizerParams& current, Apply apply)
      : current_(current), apply_(std::move(apply)) {
    descriptions_ = pnh.advertise<dynamic_reconfigure::ConfigDescription>("parameter_descriptions", 1, true);
    updates_ = pnh.advertise<dynamic_reconfigure::Config>("parameter_updates", 1, true);
    descriptions_.publish(describe());
    updates_.publish(toConfig(current_));
    service_ = pnh.advertiseService("set_parameters", &ReconfigureServer::onSet, this);
  }

  // The parameters changed elsewhere (a new map keeps them; a restart): tell the clients.
  void changed(const LocalizerParams& p) {
    current_ = p;
    updates_.publish(toConfig(current_));
  }

 private:
  static constexpr double kBig = std::numeric_limits<double>::max();

  static dynamic_reconfigure::Config toConfig(const LocalizerParams& p) {
    dynamic_reconfigure::Config c;
    for (const auto& e : localizerParamTable()) {
      const ParamValue v = getParam(p, e.name);
      if (const auto* b = std::get_if<bool>(&v)) {
        dynamic_reconfigure::BoolParameter x;
        x.name = e.name, x.value = *b;
        c.bools.push_back(x);
      } else if (const auto* i = std::get_if<int64_t>(&v)) {
        dynamic_reconfigure::IntParameter x;
        x.name = e.name, x.value = static_cast<int>(std::clamp<int64_t>(*i, INT_MIN, INT_MAX));
        c.ints.push_back(x);
      } else if (const auto* d = std::get_if<double>(&v)) {
        dynamic_reconfigure::DoubleParameter x;
        x.name = e.name, x.value = *d;
        c.doubles.push_back(x);
      } else {
        dynamic_reconfigure::StrParameter x;
        x.name = e.name, x.value = std::get<std::string>(v);
        c.strs.push_back(x);
      }
    }
    dynamic_reconfigure::GroupState g;
    g.name = "Default", g.state = true, g.id = 0, g.parent = 0;
    c.groups.push_back(g);
    return c;
  }

  // The table as dynamic_reconfigure describes parameters: its kinds, ranges and defaults.
  static dynamic_reconfigure::ConfigDescription describe() {
    dynamic_reconfigure::ConfigDescription d;
    dynamic_reconfigure::Group group;
    group.name = "Default", group.type = "", group.id = 0, group.parent = 0;
    LocalizerParams lo, hi;
    for (const auto& e : localizerParamTable()) {
      dynamic_reconfigure::ParamDescription p;
      p.name = e.name, p.level = 0, p.description = e.description;
      using Kind = LocalizerParamInfo::Kind;
      p.type = e.kind == Kind::kBool ? "bool" : e.kind == Kind::kInteger ? "int" : e.kind == Kind::kReal ? "double" : "str";
      if (e.kind == Kind::kInteger || e.kind == Kind::kReal) {
        const double min = std::isfinite(e.min) ? e.min : -kBig, max = std::isfinite(e.max) ? e.max : kBig;
        setBound(lo, e, min), setBound(hi, e, max);
      }
      group.parameters.push_back(p);
    }
    d.groups.push_back(group);
    d.dflt = toConfig(LocalizerParams{});
    d.min = toConfig(lo);
    d.max = toConfig(hi);
    return d;
  }

  static void setBound(LocalizerParams& p, const LocalizerParamInfo& e, double v) {
    // the table refuses out-of-range values, so bounds go straight into the fields
    std::visit([&](auto* field) {
      using T = std::remove_pointer_t<decltype(field)>;
      if constexpr (std::is_same_v<T, int>) *field = static_cast<int>(std::clamp<double>(v, INT_MIN, INT_MAX));
      else if constexpr (std::is_same_v<T, double>) *field = v;
      else if constexpr (std::is_same_v<T, uint64_t>) *field = static_cast<uint64_t>(std::clamp<double>(v, 0, INT_MAX));
    }, e.field(p));
  }

  bool onSet(dynamic_reconfigure::Reconfigure::Request& req, dynamic_reconfigure::Reconfigure::Response& res) {
    LocalizerParams next = current_;
    std::string error;
    try {
      for (const auto& b : req.config.bools) setParam(next, b.name, static_cast<bool>(b.value));
      for (const auto& i : req.config.ints) setParam(next, i.name, static_cast<int64_t>(i.value));
      for (const auto& d : req.config.doubles) setParam(next, d.name, d.value);
      for (const auto& s : req.config.strs) setParam(next, s.name, s.value);
      validate(next);
      if (apply_(next, error)) current_ = next;
      else ROS_ERROR("reconfigure refused: %s", error.c_str());
    } catch (const std::invalid_argument& e) {
      ROS_ERROR("reconfigure refused: %s; the parameters are unchanged", e.what());
    }
    res.config = toConfig(current_);
    updates_.publish(res.config);
    return true;
  }

  LocalizerParams current_;
  Apply apply_;
  ros::Publisher descriptions_, updates_;
  ros::ServiceServer service_;
};

}  // namespace canopy_mcl
