// numpy <-> cv::Mat for the Python bindings (8-bit images only, which is all the core takes).
#pragma once

#include <opencv2/core.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>

namespace canopy_mcl::bindings {

namespace py = pybind11;

// A cv::Mat header over the array's memory (no copy): valid while `array` lives.
inline cv::Mat matView(const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& array,
                       const char* what) {
  const auto info = array.request();
  if (info.ndim == 2)
    return cv::Mat(static_cast<int>(info.shape[0]), static_cast<int>(info.shape[1]), CV_8UC1,
                   info.ptr);
  if (info.ndim == 3 && info.shape[2] >= 1 && info.shape[2] <= 4)
    return cv::Mat(static_cast<int>(info.shape[0]), static_cast<int>(info.shape[1]),
                   CV_8UC(static_cast<int>(info.shape[2])), info.ptr);
  throw std::invalid_argument(std::string(what) +
                              ": expected an (H, W) or (H, W, C) uint8 array, got ndim " +
                              std::to_string(info.ndim));
}

inline py::array_t<uint8_t> toArray(const cv::Mat& m) {
  CV_Assert(m.depth() == CV_8U);
  cv::Mat c = m.isContinuous() ? m : m.clone();
  if (c.channels() == 1)
    return py::array_t<uint8_t>({c.rows, c.cols}, c.data);  // copies
  return py::array_t<uint8_t>({c.rows, c.cols, c.channels()}, c.data);
}

}  // namespace canopy_mcl::bindings
