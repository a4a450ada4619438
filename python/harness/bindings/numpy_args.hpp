// Checked conversion of Python arguments to Eigen: float64, the expected shape,
// finite. A violation raises ValueError naming the argument.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <cmath>
#include <string>

namespace softarm::py_args {

namespace py = pybind11;

inline py::array_t<double, py::array::c_style | py::array::forcecast> asArray(
    const py::object& obj, const char* name) {
  // ensure() returns a null array (error cleared) when obj cannot convert.
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a) throw py::value_error(std::string(name) + ": must be an array of numbers");
  return a;
}

inline void requireFinite(const double* x, py::ssize_t size, const char* name) {
  for (py::ssize_t i = 0; i < size; ++i) {
    if (!std::isfinite(x[i])) {
      throw py::value_error(std::string(name) + ": entry " + std::to_string(i) + " is not finite");
    }
  }
}

// A 1-D array of exactly `size` entries (size < 0: any length >= 1).
inline Eigen::VectorXd vector(const py::object& obj, Eigen::Index size, const char* name) {
  if (obj.is_none()) throw py::value_error(std::string(name) + ": is required");
  auto a = asArray(obj, name);
  if (a.ndim() != 1) {
    throw py::value_error(std::string(name) + ": must be 1-D, got " + std::to_string(a.ndim()) +
                          "-D");
  }
  if (size >= 0 && a.shape(0) != size) {
    throw py::value_error(std::string(name) + ": must have length " + std::to_string(size) +
                          ", got " + std::to_string(a.shape(0)));
  }
  if (size < 0 && a.shape(0) < 1) throw py::value_error(std::string(name) + ": must not be empty");
  requireFinite(a.data(), a.size(), name);
  return Eigen::Map<const Eigen::VectorXd>(a.data(), a.shape(0));
}

}  // namespace softarm::py_args
