// A YAML file read whole, its failures as the core's errors (errors.h).
#pragma once

#include <yaml-cpp/yaml.h>

#include <stdexcept>
#include <string>

#include "canopy_mcl/errors.h"

namespace canopy_mcl {

// what names the file for the messages ("map YAML"): FileError when it cannot be read,
// std::invalid_argument when it is not YAML.
inline YAML::Node loadYamlFile(const std::string& path, const std::string& what) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw FileError("cannot read " + what + " " + path);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(path + ": not YAML (" + e.msg + ")");
  }
}

}  // namespace canopy_mcl
