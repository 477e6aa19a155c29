// The per-step CSVs of runs and campaigns (canopy_mcl.experiments.runner.write_columns_csv): equal-
// length columns, floats as printf's %.9g, NaN as an empty field, integers and booleans as
// integers. std::to_chars formats a float as printf does, several times faster than Python's
// % operator: a default campaign writes 5 million rows.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace canopy_mcl {

inline pybind11::bytes formatColumnsCsv(const std::vector<std::string>& names,
                                        const std::vector<pybind11::array>& columns) {
  namespace py = pybind11;
  if (names.size() != columns.size())
    throw std::invalid_argument("columns CSV: " + std::to_string(names.size()) + " names for " +
                                std::to_string(columns.size()) + " columns");
  struct Column {
    py::array_t<double, py::array::c_style | py::array::forcecast> real;
    py::array_t<int64_t, py::array::c_style | py::array::forcecast> whole;
    bool is_real;
  };
  std::vector<Column> cols;
  py::ssize_t rows = -1;
  for (size_t c = 0; c < columns.size(); ++c) {
    const py::array& a = columns[c];
    if (a.ndim() != 1)
      throw std::invalid_argument("columns CSV: column '" + names[c] + "' is not one-dimensional");
    if (rows >= 0 && a.shape(0) != rows)
      throw std::invalid_argument("columns CSV: column '" + names[c] + "' has " + std::to_string(a.shape(0)) +
                                  " rows, the first " + std::to_string(rows));
    rows = a.shape(0);
    Column col;
    col.is_real = a.dtype().kind() == 'f';
    if (col.is_real) col.real = a;
    else col.whole = a;
    cols.push_back(std::move(col));
  }
  std::string out;
  for (size_t c = 0; c < names.size(); ++c) out += (c ? "," : "") + names[c];
  out += '\n';
  char buf[64];
  out.reserve(out.size() + static_cast<size_t>(std::max<py::ssize_t>(rows, 0)) * cols.size() * 12);
  for (py::ssize_t r = 0; r < rows; ++r) {
    for (size_t c = 0; c < cols.size(); ++c) {
      if (c) out += ',';
      const Column& col = cols[c];
      if (col.is_real) {
        const double v = col.real.data()[r];
        if (std::isnan(v)) continue;
        out.append(buf, std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 9).ptr);
      } else {
        out.append(buf, std::to_chars(buf, buf + sizeof buf, col.whole.data()[r]).ptr);
      }
    }
    out += '\n';
  }
  return py::bytes(out);
}

}  // namespace canopy_mcl
