// A softarm.Model passed to another binding (a controller built on it): its
// parameters, read from the wrapper model_bindings.cpp defines.
#pragma once

#include <pybind11/pybind11.h>

#include "softarm/model.hpp"

namespace softarm::py_args {

// Throws TypeError naming `model` when the object is not a softarm.Model.
ModelParameters modelParametersOf(const pybind11::object& model);

}  // namespace softarm::py_args
