#pragma once

#include <pybind11/pybind11.h>

#include <utility>

namespace canopy_mcl::bindings {

// Runs the core's work with the GIL released (its inputs are views that Python keeps alive for
// the call), so that other Python threads run meanwhile; returns what it returns.
template <class Work>
auto withoutGil(Work&& work) {
  pybind11::gil_scoped_release release;
  return std::forward<Work>(work)();
}

}  // namespace canopy_mcl::bindings
