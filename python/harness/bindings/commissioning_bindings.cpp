// softarm.config_hash / softarm.commissioning_problem: the daemon's own check of a
// commissioning record (cpp/src/commissioning.cpp), for softarm commission and
// softarm run --hardware.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "softarm/commissioning.hpp"

namespace py = pybind11;

namespace softarm {

void bindCommissioning(py::module_& m) {
  m.def("config_hash", &configHash, py::arg("controller_config"),
        "The content hash a commissioning record names its config by (config + robot file).");
  m.def("commissioning_problem", &commissioningProblem, py::arg("record"), py::arg("controller_config"),
        "Why the record does not permit closed loop for the config ('' when it does).");
}

}  // namespace softarm
