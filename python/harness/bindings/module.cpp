// The softarm._core extension: the C++ core library reached from Python.
#include <pybind11/pybind11.h>

#include "softarm/config_error.hpp"

namespace py = pybind11;

namespace softarm {
void bindModel(py::module_& m);
void bindEstimator(py::module_& m);
void bindCurvature(py::module_& m);
void bindImpedance(py::module_& m);
void bindPlant(py::module_& m);
void bindController(py::module_& m);
void bindCommissioning(py::module_& m);
void bindClosedLoop(py::module_& m);
void bindLogColumns(py::module_& m);
}

PYBIND11_MODULE(_core, m) {
  m.doc() = "Bindings to the softarm C++ core (model, control, estimation).";
  // Config errors name their key; they are ValueErrors to Python.
  static py::exception<softarm::ConfigError> config_error(m, "ConfigError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const softarm::ConfigError& e) {
      config_error(e.what());
    }
  });
  softarm::bindModel(m);
  softarm::bindEstimator(m);
  softarm::bindCurvature(m);
  softarm::bindImpedance(m);
  softarm::bindPlant(m);
  softarm::bindController(m);
  softarm::bindCommissioning(m);
  softarm::bindClosedLoop(m);
  softarm::bindLogColumns(m);
}
