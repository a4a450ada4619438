// softarm.Controller: the composed controller the daemon runs, for Python
// tools and tests (the same object as tests/cpp/controller_test.cpp).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>

#include "mocap_args.hpp"
#include "numpy_args.hpp"
#include "softarm/controller.hpp"

namespace py = pybind11;

namespace softarm {
namespace {

struct PyController {
  explicit PyController(const ControllerConfig& c) : controller(c) {
    frame.bodies.reserve(c.estimator.body_ids.size() + 4);
  }

  // mocap: (utime, ids, positions, orientations[, tracked]);
  // contact: (utime, force (2,), in_contact).
  Eigen::VectorXd tick(int64_t now, const py::object& mocap, const py::object& contact) {
    const MocapFrame* f = nullptr;
    if (!mocap.is_none()) {
      const py::tuple t = py::reinterpret_borrow<py::tuple>(mocap);
      if (!py::isinstance<py::tuple>(mocap) || (t.size() != 4 && t.size() != 5)) {
        throw py::value_error(
            "mocap: must be (utime, ids, positions, orientations[, tracked])");
      }
      py_args::fillMocapFrame(frame, t[0].cast<int64_t>(), t[1], t[2], t[3],
                              t.size() == 5 ? py::object(t[4]) : py::object(py::none()));
      f = &frame;
    }
    const ContactReading* r = nullptr;
    if (!contact.is_none()) {
      const py::tuple t = py::reinterpret_borrow<py::tuple>(contact);
      if (!py::isinstance<py::tuple>(contact) || t.size() != 3) {
        throw py::value_error("contact: must be (utime, force, in_contact)");
      }
      reading.utime = t[0].cast<int64_t>();
      // Non-finite forces are the controller's to reject and count.
      const auto force = py_args::rowsOf(t[1], 2, -1, "contact force");
      reading.force = {force.at(0), force.at(1)};
      reading.in_contact = t[2].cast<bool>();
      r = &reading;
    }
    return controller.tick(now, f, r).pressures;
  }

  py::object submit(const Task& task, int64_t now) {
    const char* reason = controller.submitTask(task, now);
    return reason ? py::object(py::str(reason)) : py::object(py::none());
  }

  Controller controller;
  MocapFrame frame;
  ContactReading reading;
};

const char* commandModeName(CommandMode m) {
  switch (m) {
    case CommandMode::kIdle: return "IDLE";
    case CommandMode::kControl: return "CONTROL";
    case CommandMode::kPressure: return "PRESSURE";
    case CommandMode::kHold: return "HOLD";
    case CommandMode::kVent: return "VENT";
  }
  return "?";
}

py::dict statusDict(const Controller& c) {
  const ControllerStatus& s = c.status();
  py::dict d;
  d["utime"] = s.utime;
  d["tick"] = s.tick;
  d["state"] = toString(s.state);
  d["task_mode"] = toString(s.task_mode);
  d["fault_reason"] = s.fault_reason;
  d["last_rejection"] = s.last_rejection;
  d["q"] = s.q;
  d["dq"] = s.dq;
  d["q_ref"] = s.q_ref;
  d["dq_ref"] = s.dq_ref;
  d["tau"] = s.tau;
  d["tau_filtered"] = s.tau_filtered;
  d["integral_q"] = s.integral_q;
  d["saturated"] = Eigen::Array<bool, Eigen::Dynamic, 1>(s.saturated);
  d["pressures"] = s.pressures;
  d["x"] = s.x;
  d["x_d"] = s.x_d;
  d["n_par"] = s.n_par;
  d["n_perp"] = s.n_perp;
  d["integral_c"] = s.integral_c;
  d["in_contact"] = s.in_contact;
  d["contact_force"] = s.contact_force;
  d["mocap_age"] = s.mocap_age;
  d["valve_age"] = s.valve_age;
  d["valve_deviation_time"] = s.valve_deviation_time;
  py::dict inputs;
  for (int k = 0; k < static_cast<int>(Input::kCount); ++k) {
    const InputReport& r = s.inputs[static_cast<size_t>(k)];
    py::dict one;
    one["accepted"] = r.accepted;
    one["rejected"] = r.rejected;
    one["last_rejection"] = r.last_rejection;
    one["last_rejection_utime"] = r.last_rejection_utime;
    one["offset_last"] = r.offset_last;
    one["offset_min"] = r.offset_min;
    one["offset_max"] = r.offset_max;
    inputs[toString(static_cast<Input>(k))] = one;
  }
  d["inputs"] = inputs;
  py::dict counters;
  for (int k = 0; k < static_cast<int>(Counter::kCount); ++k) {
    counters[counterName(static_cast<Counter>(k))] = s.counters[static_cast<size_t>(k)];
  }
  d["counters"] = counters;
  d["command_mode"] = commandModeName(c.command().mode);
  return d;
}

}  // namespace

void bindController(py::module_& m) {
  py::class_<PyController>(m, "Controller", R"doc(
The controller of softarm-controller: estimator, curvature and impedance laws,
contact state machine, torque filter, pressure mapping and safety, ticked at
its configured rate. Times are integer microseconds.

tick(now, mocap=None, contact=None) -> chamber pressures (2n,)
  mocap:   (utime, ids, positions (k,3), orientations (k,4) w,x,y,z[, tracked])
  contact: (utime, force (2,), in_contact)
submit_*(now, ...) -> None when accepted, else the reason (str); the mode does
not change on rejection.
ingest_valve_state(now, utime, setpoints (2n,), actual (2n,)) -> accepted
  a SOFTARM_VALVE_STATE of the valve bridge (controller.valves.monitor; NaN
  actual: not read back), judged at now, used by the next tick.)doc")
      // watch_valves=False: a task checker (softarm.client, the harness). Whether
      // the valve bridge is fresh is the running daemon's to judge; this
      // Controller never hears the bridge and would refuse every driving task.
      .def(py::init([](const std::string& path, bool watch_valves) {
             ControllerConfig config = loadControllerConfig(path);
             if (!watch_valves) config.valves.monitor = false;
             return new PyController(config);
           }),
           py::arg("config"), py::arg("watch_valves") = true)
      .def_property_readonly("n", [](const PyController& c) { return c.controller.model().n(); })
      .def_property_readonly("period", [](const PyController& c) { return c.controller.period(); })
      .def_property_readonly("state", [](const PyController& c) {
        return std::string(toString(c.controller.state()));
      })
      .def_property_readonly("command_mode", [](const PyController& c) {
        return std::string(commandModeName(c.controller.command().mode));
      })
      .def_property_readonly("surfaces", [](const PyController& c) {
        std::vector<std::string> names;
        for (const auto& s : c.controller.config().surfaces) names.push_back(s.name);
        return names;
      })
      .def_property_readonly("actuator_gain", [](const PyController& c) {
        return c.controller.config().robot.actuator_gain;
      })
      .def_property_readonly("valves",
                             [](const PyController& c) {
                               const ValveMonitorConfig& v = c.controller.config().valves;
                               py::dict d;
                               d["monitor"] = v.monitor;
                               d["timeout"] = v.timeout;
                               d["tolerance"] = v.tolerance;
                               d["tolerance_time"] = v.tolerance_time;
                               return d;
                             },
                             "controller.valves of the config")
      .def("ingest_valve_state",
           [](PyController& c, int64_t now, int64_t utime, const py::object& setpoints,
              const py::object& actual) {
             // Sizes and values are the Controller's to judge (wrong size, non-finite: counted).
             const auto sp = py_args::rowsOf(setpoints, -1, -1, "setpoints");
             const auto ac = py_args::rowsOf(actual, -1, -1, "actual");
             return c.controller.ingestValveState(
                 Eigen::Map<const Eigen::VectorXd>(sp.data(), sp.shape(0)),
                 Eigen::Map<const Eigen::VectorXd>(ac.data(), ac.shape(0)), utime, now);
           },
           py::arg("now"), py::arg("utime"), py::arg("setpoints"), py::arg("actual"))
      .def("tick", &PyController::tick, py::arg("now"), py::arg("mocap") = py::none(),
           py::arg("contact") = py::none())
      .def("status", [](const PyController& c) { return statusDict(c.controller); })
      .def("transitions",
           [](const PyController& c) {
             py::list out;
             for (size_t i = 0; i < c.controller.transitionsKept(); ++i) {
               const ControllerTransition& t = c.controller.transition(i);
               out.append(py::make_tuple(t.utime, toString(t.from), toString(t.to), t.reason));
             }
             return out;
           },
           "The most recent state transitions: (utime, from, to, reason), oldest first.")
      .def("submit_idle",
           [](PyController& c, int64_t now) {
             Task t;
             t.mode = TaskMode::kIdle;
             return c.submit(t, now);
           },
           py::arg("now"))
      .def("submit_hold",
           [](PyController& c, int64_t now) {
             Task t;
             t.mode = TaskMode::kHold;
             return c.submit(t, now);
           },
           py::arg("now"))
      .def("submit_curvature",
           [](PyController& c, int64_t now, const CurvatureReference& reference,
              bool use_integral) {
             Task t;
             t.mode = TaskMode::kCurvature;
             t.reference = std::make_shared<CurvatureReference>(reference);
             t.use_integral = use_integral;
             return c.submit(t, now);
           },
           py::arg("now"), py::arg("reference"), py::arg("use_integral") = true)
      .def("submit_impedance",
           [](PyController& c, int64_t now, const std::string& surface,
              const py::object& x_approach, const py::object& x_target, bool use_integral) {
             Task t;
             t.mode = TaskMode::kImpedance;
             t.surface = surface;
             t.use_integral = use_integral;
             if (x_approach.is_none() != x_target.is_none()) {
               throw py::value_error("x_approach, x_target: give both or neither");
             }
             if (!x_approach.is_none()) {
               t.has_targets = true;
               t.x_approach = py_args::vector(x_approach, 2, "x_approach");
               t.x_target = py_args::vector(x_target, 2, "x_target");
             }
             return c.submit(t, now);
           },
           py::arg("now"), py::arg("surface") = "", py::arg("x_approach") = py::none(),
           py::arg("x_target") = py::none(), py::arg("use_integral") = true)
      .def("submit_pressure",
           [](PyController& c, int64_t now, const py::object& pressures) {
             Task t;
             t.mode = TaskMode::kPressure;
             const auto a = py_args::rowsOf(pressures, -1, -1, "pressures");
             t.pressures = Eigen::Map<const Eigen::VectorXd>(a.data(), a.shape(0));
             return c.submit(t, now);
           },
           py::arg("now"), py::arg("pressures"))
      .def("reset_fault",
           [](PyController& c, int64_t now) {
             const char* reason = c.controller.resetFault(now);
             return reason ? py::object(py::str(reason)) : py::object(py::none());
           },
           py::arg("now"));
}

}  // namespace softarm
