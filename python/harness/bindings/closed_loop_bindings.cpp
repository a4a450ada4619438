// The in-process closed loop (softarm.closed_loop wraps this): the daemon's
// per-tick code and the plant's lockstep in one process (cpp/src/loop/closed_loop.hpp).
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "closed_loop.hpp"

namespace py = pybind11;

namespace softarm {
namespace {

py::dict run(const std::string& controller_config, const std::string& plant_config, uint64_t seed,
             double duration, const std::vector<std::pair<int64_t, py::bytes>>& tasks, const std::string& log,
             bool keep_events) {
  loop::ClosedLoopOptions options;
  options.controller_config = controller_config;
  options.plant_config = plant_config;
  options.seed = seed;
  options.duration = duration;
  options.log_path = log;
  options.keep_events = keep_events;
  for (const auto& [utime, message] : tasks) {
    const std::string bytes = message;
    options.tasks.push_back(loop::TaskEvent{utime, std::vector<uint8_t>(bytes.begin(), bytes.end())});
  }
  loop::ClosedLoopResult result;
  {
    py::gil_scoped_release release;  // a sweep may run loops in threads
    result = loop::runClosedLoop(options);
  }
  py::dict r;
  r["ticks"] = result.ticks;
  r["sim_seconds"] = result.sim_seconds;
  r["wall_seconds"] = result.wall_seconds;
  r["non_finite_commands"] = result.non_finite_commands;
  py::dict s;
  s["steps"] = result.plant.steps;
  s["rhs_evaluations"] = result.plant.rhs_evaluations;
  s["jacobian_evaluations"] = result.plant.jacobian_evaluations;
  s["restarts"] = result.plant.restarts;
  s["command_restarts"] = result.plant.command_restarts;
  s["contact_events"] = result.plant.contact_events;
  r["plant_stats"] = s;
  py::list events;
  for (const loop::LoggedEvent& e : result.events) {
    events.append(py::make_tuple(e.channel, e.utime,
                                 py::bytes(reinterpret_cast<const char*>(e.data.data()), e.data.size())));
  }
  r["events"] = events;
  return r;
}

}  // namespace

void bindClosedLoop(py::module_& m) {
  m.def("run_closed_loop", &run, py::arg("controller_config"), py::arg("plant_config"), py::arg("seed"),
        py::arg("duration"), py::arg("tasks"), py::arg("log") = "", py::arg("keep_events") = false,
        R"doc(The sim-clock lockstep of softarm-plant and softarm-controller in one process
(softarm.closed_loop wraps this): the configs as the binaries take them (--config), the
plant's seed and duration, tasks as (scenario utime [us], encoded task_command_t) in time
order (the plant's --tasks). log: an LCM log of the plant's channels and the daemon's
status ("" for none); keep_events: the same events as (channel, utime, bytes) in "events".
Returns ticks, sim_seconds, wall_seconds (the loop alone), plant_stats.)doc");
}

}  // namespace softarm
