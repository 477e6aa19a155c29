// The LocalizationNodelet's parameters beyond the localizer's (frames, tf, topics, the start),
// and ROS amcl's parameters with what each means here: the same, different (how), or not
// applicable (why). The nodelet reads its own through nodeParameters(), warns once about a key
// that is neither ours nor amcl's, and docs/parameters.md's amcl column is generated from
// amclParameters().
#pragma once

#include <string>
#include <vector>

#include "canopy_mcl/localizer_params.h"

namespace canopy_mcl {

struct NodeParamInfo {
  const char* name;
  ParamValue default_value;   // its type is the parameter's
  const char* unit;           // "" when none
  bool amcl;                  // true when ROS amcl has this parameter with this meaning
  const char* description;
};

// The nodelet's own parameters, in the order of the docs.
const std::vector<NodeParamInfo>& nodeParameters();
const NodeParamInfo& nodeParameter(const std::string& name);  // throws std::invalid_argument

struct AmclParamInfo {
  enum class Status { kSame, kDifferent, kNotApplicable };
  const char* name;
  const char* amcl_default;  // as amcl's documentation gives it
  Status status;             // of the meaning; a default of ours that differs is in our tables
  const char* note;          // kDifferent: how; kNotApplicable: why; kSame: ""
};

// Every parameter of ROS amcl (navigation 1.16/1.17), in amcl's documentation's order.
const std::vector<AmclParamInfo>& amclParameters();
const char* toString(AmclParamInfo::Status s);

// What a key in the nodelet's namespace is.
enum class ParamOwner { kLocalizer, kNode, kAmclOnly, kUnknown };
ParamOwner ownerOf(const std::string& name);

}  // namespace canopy_mcl
