// The plant simulator offline (softarm.simulate): the same C++ Plant and
// runOffline that `softarm-plant --clock offline` runs, results as numpy arrays.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "numpy_args.hpp"
#include "softarm/plant/offline_run.hpp"
#include "softarm/plant/plant.hpp"
#include "softarm/plant/plant_config.hpp"
#include "softarm/plant/pressure_schedule.hpp"

namespace py = pybind11;

namespace softarm {
namespace {

using plant::ContactEvent;
using plant::ContactSample;
using plant::MocapSample;
using plant::PlantTruth;

// Everything the run produces, appended as it comes.
class Collector : public plant::OfflineSink {
 public:
  explicit Collector(int n) : n_(n) {}

  void command(int64_t t_ns, int64_t, const Eigen::VectorXd& p) override {
    command_t.push_back(static_cast<double>(t_ns) * 1e-9);
    command_p.insert(command_p.end(), p.data(), p.data() + p.size());
  }
  void mocap(const MocapSample& s) override {
    if (mocap_ids.empty()) {
      for (const auto& b : s.bodies) mocap_ids.push_back(b.id);
    }
    mocap_capture.push_back(static_cast<double>(s.capture_ns) * 1e-9);
    mocap_publish.push_back(static_cast<double>(s.publish_ns) * 1e-9);
    for (const auto& b : s.bodies) {
      mocap_position.insert(mocap_position.end(), b.position.data(), b.position.data() + 3);
      mocap_orientation.insert(mocap_orientation.end(), b.orientation.data(),
                               b.orientation.data() + 4);
      mocap_tracked.push_back(b.tracked ? 1 : 0);
    }
  }
  void contact(const ContactSample& s) override {
    sensor_t.push_back(static_cast<double>(s.sample_ns) * 1e-9);
    sensor_publish.push_back(static_cast<double>(s.publish_ns) * 1e-9);
    sensor_force.push_back(s.force.x());
    sensor_force.push_back(s.force.y());
    sensor_in_contact.push_back(s.in_contact ? 1 : 0);
  }
  void event(const ContactEvent& e) override {
    event_t.push_back(e.time);
    event_kind.emplace_back(plant::toString(e.kind));
    event_frame.push_back(e.frame);
    event_surface.push_back(e.surface);
  }
  void state(int64_t, const PlantTruth& t) override {
    time.push_back(static_cast<double>(t.t_ns) * 1e-9);
    q.insert(q.end(), t.q.data(), t.q.data() + n_);
    dq.insert(dq.end(), t.dq.data(), t.dq.data() + n_);
    tip.insert(tip.end(), t.tip.data(), t.tip.data() + 3);
    force.insert(force.end(), t.contact_force.data(), t.contact_force.data() + 2);
    tip_force.insert(tip_force.end(), t.tip_contact_force.data(), t.tip_contact_force.data() + 2);
    in_contact.push_back(t.in_contact ? 1 : 0);
    penetration.push_back(t.penetration);
    pressures.insert(pressures.end(), t.pressures.data(), t.pressures.data() + 2 * n_);
    commands.insert(commands.end(), t.commands.data(), t.commands.data() + 2 * n_);
  }

  int n_;
  std::vector<double> time, q, dq, tip, force, tip_force, penetration, pressures, commands;
  std::vector<uint8_t> in_contact;
  std::vector<double> command_t, command_p;
  std::vector<int32_t> mocap_ids;
  std::vector<double> mocap_capture, mocap_publish, mocap_position, mocap_orientation;
  std::vector<uint8_t> mocap_tracked;
  std::vector<double> sensor_t, sensor_publish, sensor_force;
  std::vector<uint8_t> sensor_in_contact;
  std::vector<double> event_t;
  std::vector<std::string> event_kind;
  std::vector<int> event_frame, event_surface;
};

template <class T>
py::array_t<T> array(const std::vector<T>& v, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::array_t<bool> boolArray(const std::vector<uint8_t>& v, std::vector<py::ssize_t> shape) {
  py::array_t<bool> a(shape);
  bool* out = a.mutable_data();
  for (size_t i = 0; i < v.size(); ++i) out[i] = v[i] != 0;
  return a;
}

plant::PressureSchedule scheduleFrom(const py::object& pressures, int n) {
  if (py::isinstance<py::str>(pressures)) {
    return plant::loadPressureCsv(pressures.cast<std::string>(), n);
  }
  auto a = py_args::asArray(pressures, "pressures");
  if (a.ndim() != 2) {
    throw py::value_error("pressures: must be a 2-D array of rows (time, " + std::to_string(2 * n) +
                          " chamber pressures)");
  }
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
      table(a.data(), a.shape(0), a.shape(1));
  return plant::pressureScheduleFromTable(table, n, "pressures");
}

py::dict simulate(const std::string& config, bool config_is_text, const py::object& pressures,
                  std::optional<double> duration, std::optional<uint64_t> seed) {
  const plant::PlantConfig c = config_is_text ? plant::parsePlantConfigText(config, "<config>")
                                              : plant::loadPlantConfig(config);
  const int n = c.n();
  const plant::PressureSchedule schedule = scheduleFrom(pressures, n);
  const double d = duration ? *duration : schedule.lastTime();
  if (!(std::isfinite(d) && d >= 0.0)) throw py::value_error("duration: must be finite and >= 0");
  Collector out(n);
  plant::PlantStats stats;
  {
    py::gil_scoped_release release;  // the run is pure C++
    plant::Plant p(c, seed ? *seed : c.seed);
    plant::runOffline(p, schedule, std::llround(d * 1e9), out);
    stats = p.stats();
  }
  const auto K = static_cast<py::ssize_t>(out.time.size());
  const auto N = static_cast<py::ssize_t>(n);
  const auto M = static_cast<py::ssize_t>(out.mocap_capture.size());
  const auto B = static_cast<py::ssize_t>(out.mocap_ids.size());
  const auto S = static_cast<py::ssize_t>(out.sensor_t.size());
  const auto C = static_cast<py::ssize_t>(out.command_t.size());
  py::dict r;
  r["n"] = n;
  r["period"] = c.period;
  r["time"] = array(out.time, {K});
  r["q"] = array(out.q, {K, N});
  r["dq"] = array(out.dq, {K, N});
  r["tip"] = array(out.tip, {K, 3});
  r["contact_force"] = array(out.force, {K, 2});
  r["tip_contact_force"] = array(out.tip_force, {K, 2});
  r["in_contact"] = boolArray(out.in_contact, {K});
  r["penetration"] = array(out.penetration, {K});
  r["pressures"] = array(out.pressures, {K, 2 * N});
  r["commands"] = array(out.commands, {K, 2 * N});
  r["command_time"] = array(out.command_t, {C});
  r["command_pressures"] = array(out.command_p, {C, 2 * N});
  // The body ids of the published frames, also when every frame dropped out.
  std::vector<int32_t> ids;
  for (int32_t id : c.mocap.body_ids) {
    if (id >= 0) ids.push_back(id);
  }
  r["mocap_body_ids"] = array(ids, {static_cast<py::ssize_t>(ids.size())});
  r["mocap_capture_time"] = array(out.mocap_capture, {M});
  r["mocap_publish_time"] = array(out.mocap_publish, {M});
  r["mocap_position"] = array(out.mocap_position, {M, B, 3});
  r["mocap_orientation"] = array(out.mocap_orientation, {M, B, 4});
  r["mocap_tracked"] = boolArray(out.mocap_tracked, {M, B});
  r["sensor_time"] = array(out.sensor_t, {S});
  r["sensor_publish_time"] = array(out.sensor_publish, {S});
  r["sensor_force"] = array(out.sensor_force, {S, 2});
  r["sensor_in_contact"] = boolArray(out.sensor_in_contact, {S});
  r["event_time"] = array(out.event_t, {static_cast<py::ssize_t>(out.event_t.size())});
  r["event_kind"] = out.event_kind;
  r["event_frame"] = array(out.event_frame, {static_cast<py::ssize_t>(out.event_frame.size())});
  r["event_surface"] =
      array(out.event_surface, {static_cast<py::ssize_t>(out.event_surface.size())});
  py::dict s;
  s["steps"] = stats.steps;
  s["rhs_evaluations"] = stats.rhs_evaluations;
  s["jacobian_evaluations"] = stats.jacobian_evaluations;
  s["root_evaluations"] = stats.root_evaluations;
  s["restarts"] = stats.restarts;
  s["command_restarts"] = stats.command_restarts;
  s["contact_events"] = stats.contact_events;
  s["mocap_captured"] = stats.mocap_captured;
  s["mocap_dropped"] = stats.mocap_dropped;
  s["mocap_occluded"] = stats.mocap_occluded;
  r["stats"] = s;
  return r;
}

}  // namespace

void bindPlant(py::module_& m) {
  m.def("simulate_plant", &simulate, py::arg("config"), py::arg("config_is_text"),
        py::arg("pressures"), py::arg("duration") = py::none(), py::arg("seed") = py::none(),
        R"doc(Offline plant run (softarm.simulate wraps this): config is a path, or YAML/JSON
text when config_is_text; pressures a (rows, 1 + 2n) array of time and chamber pressures or
a CSV path. Returns a dict of numpy arrays.)doc");
}

}  // namespace softarm
