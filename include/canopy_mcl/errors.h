// The core's exceptions, by what went wrong (the Python binding maps each to its kind):
//   std::invalid_argument  bad arguments or file contents    -> ValueError
//   FileError              a file that cannot be read or written -> OSError (_core.FileError)
//   std::runtime_error     a request that cannot be met (no path to a goal) -> RuntimeError
#pragma once

#include <stdexcept>
#include <string>

namespace canopy_mcl {

struct FileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace canopy_mcl
