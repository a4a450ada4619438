// A mocap frame passed from Python as arrays rather than as bound structs:
//   (utime, ids (k,), positions (k, 3), orientations (k, 4) [w, x, y, z],
//    tracked (k,) = all True)
// The arrays may hold NaN or infinity (that is what the estimator rejects and
// counts); shapes and dtypes are checked and raise ValueError naming the
// argument. The frame is copied into a MocapFrame owned by the caller, so
// repeated calls with the same body count reuse its storage.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <climits>
#include <string>

#include "softarm/mocap_estimator.hpp"

namespace softarm::py_args {

namespace py = pybind11;

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A float64 array of the given shape (rows < 0: any number of rows). Unlike
// py_args::vector, non-finite entries pass: the estimator judges them.
inline DoubleArray rowsOf(const py::object& obj, py::ssize_t rows, py::ssize_t cols, const char* name) {
  const DoubleArray a = DoubleArray::ensure(obj);  // null (error cleared) if not convertible
  if (!a) throw py::value_error(std::string(name) + ": must be an array of numbers");
  const std::string want = "(" + (rows < 0 ? std::string("k") : std::to_string(rows)) +
                           (cols < 0 ? std::string(",)") : ", " + std::to_string(cols) + ")");
  const bool rows_ok = a.ndim() >= 1 && (rows < 0 || a.shape(0) == rows);
  const bool ok = rows_ok && (cols < 0 ? a.ndim() == 1 : a.ndim() == 2 && a.shape(1) == cols);
  if (!ok) {
    std::string got = "(";
    for (py::ssize_t d = 0; d < a.ndim(); ++d) got += (d ? ", " : "") + std::to_string(a.shape(d));
    throw py::value_error(std::string(name) + ": must have shape " + want + ", got " + got +
                          (a.ndim() == 1 ? ",)" : ")"));
  }
  return a;
}

inline void fillMocapFrame(MocapFrame& frame, int64_t utime, const py::object& ids_obj,
                           const py::object& positions_obj, const py::object& orientations_obj,
                           const py::object& tracked_obj) {
  // Integers only (a float id would be truncated silently); an empty list
  // (numpy's float64 by default) is an empty frame.
  const py::array raw = py::array::ensure(ids_obj);
  if (!raw || raw.ndim() != 1 ||
      (raw.size() > 0 && raw.dtype().kind() != 'i' && raw.dtype().kind() != 'u')) {
    throw py::value_error("ids: must be a 1-D array of integers");
  }
  const auto ids = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(raw);
  if (!ids) throw py::value_error("ids: must be a 1-D array of integers");
  const py::ssize_t k = ids.shape(0);
  const DoubleArray positions = rowsOf(positions_obj, k, 3, "positions");
  const DoubleArray orientations = rowsOf(orientations_obj, k, 4, "orientations");
  using BoolArray = py::array_t<bool, py::array::c_style | py::array::forcecast>;
  const BoolArray tracked = tracked_obj.is_none() ? BoolArray() : BoolArray::ensure(tracked_obj);
  if (!tracked_obj.is_none()) {
    if (!tracked || tracked.ndim() != 1 || tracked.shape(0) != k) {
      throw py::value_error("tracked: must be a 1-D array of " + std::to_string(k) + " booleans");
    }
  }
  frame.utime = utime;
  frame.bodies.resize(static_cast<size_t>(k));
  const auto id = ids.unchecked<1>();
  const auto p = positions.unchecked<2>();
  const auto o = orientations.unchecked<2>();
  for (py::ssize_t b = 0; b < k; ++b) {
    MocapBody& body = frame.bodies[static_cast<size_t>(b)];
    if (id(b) < INT32_MIN || id(b) > INT32_MAX) {
      throw py::value_error("ids: entry " + std::to_string(b) + " is not a 32-bit id");
    }
    body.id = static_cast<int32_t>(id(b));
    body.position = Eigen::Vector3d(p(b, 0), p(b, 1), p(b, 2));
    body.orientation = Eigen::Vector4d(o(b, 0), o(b, 1), o(b, 2), o(b, 3));
    body.tracked = tracked_obj.is_none() || tracked.at(b);
  }
}

}  // namespace softarm::py_args
