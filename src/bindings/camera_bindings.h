// The camera model's bindings (camera_ground.h), added to the _core module.
#pragma once

#include <pybind11/pybind11.h>

namespace canopy_mcl::bindings {

void bindCamera(pybind11::module_& m);

}  // namespace canopy_mcl::bindings
