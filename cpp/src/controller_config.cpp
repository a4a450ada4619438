#include "softarm/controller_config.hpp"

#include <limits>

#include "actuation_config.hpp"
#include "impedance_config.hpp"
#include "mocap_estimator_config.hpp"
#include "yaml_reader.hpp"

namespace softarm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string directoryOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

SafetyConfig parseSafety(const detail::YamlSection& s) {
  s.rejectUnknownKeys({"mocap_timeout", "contact_timeout", "max_clock_skew", "task_timeout", "action",
                       "recovery"});
  SafetyConfig c;
  c.mocap_timeout = s.number("mocap_timeout", 1e-4, 10.0);
  c.contact_timeout = s.numberOr("contact_timeout", c.contact_timeout, 1e-4, 10.0);
  // Strictly below half the mocap timeout (SPEC 3): an accepted frame stamped
  // max_clock_skew early holds off the next ones by at most that much.
  c.max_clock_skew = s.numberOr("max_clock_skew", c.max_clock_skew, 0.0, 10.0);
  if (!(c.max_clock_skew < 0.5 * c.mocap_timeout)) {
    s.fail("max_clock_skew", "must be below half of mocap_timeout (" +
                                 std::to_string(0.5 * c.mocap_timeout) + " s)");
  }
  c.task_timeout = s.numberOr("task_timeout", c.task_timeout, 1e-3, 3600.0);
  c.action = s.choice("action", {"hold", "vent"}) == "hold" ? SafeAction::kHold : SafeAction::kVent;
  c.recovery = s.choice("recovery", {"automatic", "reset"}) == "automatic"
                   ? FaultRecovery::kAutomatic
                   : FaultRecovery::kOnReset;
  return c;
}

ValveMonitorConfig parseValveMonitor(const detail::YamlSection& s, const SafetyConfig& safety) {
  s.rejectUnknownKeys({"monitor", "timeout", "tolerance", "tolerance_time"});
  ValveMonitorConfig c;
  c.monitor = s.booleanOr("monitor", c.monitor);
  c.timeout = s.numberOr("timeout", c.timeout, 1e-3, 10.0);
  // As for mocap (SPEC 3): an accepted state stamped max_clock_skew early
  // holds off the next ones by at most that much, which must stay well
  // inside the staleness timeout.
  if (!(safety.max_clock_skew < 0.5 * c.timeout)) {
    s.fail("timeout", "must be above twice controller.safety.max_clock_skew (" +
                          std::to_string(2.0 * safety.max_clock_skew) + " s)");
  }
  c.tolerance = s.numberOr("tolerance", c.tolerance, 1e-3, 1e4);
  c.tolerance_time = s.numberOr("tolerance_time", c.tolerance_time, 1e-3, 60.0);
  return c;
}

}  // namespace

ControllerConfig loadControllerConfig(const std::string& path) {
  const YAML::Node doc = detail::loadYamlFile(path);
  const detail::YamlSection root(doc, "", path);
  root.rejectUnknownKeys({"robot", "robot_file", "surfaces", "controller", "lcm"});
  ControllerConfig c;
  c.source = path;

  // The nominal model: inline, or the robot config file (as written by
  // `softarm identify`), relative to this file.
  if (root.has("robot") == root.has("robot_file")) {
    root.fail("robot", "give exactly one of `robot` (inline) and `robot_file`");
  }
  if (root.has("robot")) {
    c.robot = parseRobotConfig(doc, path);
  } else {
    std::string file = root.string("robot_file");
    if (file.empty()) root.fail("robot_file", "is empty");
    if (file[0] != '/') file = directoryOf(path) + "/" + file;
    c.robot = loadRobotConfig(file);
  }
  const int n = static_cast<int>(c.robot.model.lengths.size());

  const detail::YamlSection ctl = root.section("controller");
  ctl.rejectUnknownKeys({"rate", "status_rate", "curvature_limit", "estimator", "curvature",
                         "impedance", "contact", "filter", "actuation", "safety", "valves"});
  c.rate = ctl.number("rate", 1.0, 100000.0);
  c.status_rate = ctl.number("status_rate", 0.1, c.rate);
  c.curvature_limit = ctl.numberOr("curvature_limit", c.curvature_limit, 1e-3, kInf);
  c.estimator = parseEstimatorConfig(ctl.section("estimator"), n);
  c.curvature = parseCurvatureGains(ctl.section("curvature"), n);
  c.filter = parseTorqueFilterConfig(ctl.section("filter"), n);
  c.actuation = parsePressureLimits(ctl.section("actuation"), n, c.robot.actuator_gain);
  c.safety = parseSafety(ctl.section("safety"));
  if (ctl.has("valves")) c.valves = parseValveMonitor(ctl.section("valves"), c.safety);

  const ImpedanceTaskConfig task = parseImpedanceTask(doc, path, n);
  c.impedance = task.gains;
  c.contact = task.contact;
  // Every surface of the file is available to tasks by name; the contact
  // section's surface is the default (first).
  for (auto& [name, surface] : parseSurfaces(root)) {
    NamedSurface s{name, surface};
    if (name == task.surface_name) c.surfaces.insert(c.surfaces.begin(), s);
    else c.surfaces.push_back(s);
  }
  // The torque filter is discretised at the loop rate: its poles must be
  // well inside Nyquist or the exact discretisation aliases.
  for (int i = 0; i < n; ++i) {
    if (c.filter.omega_n[i] * 2.0 >= 3.14159265358979323846 * c.rate) {
      throw ConfigError(path, "controller.filter.omega_n[" + std::to_string(i) + "]",
                        "must be below the Nyquist rate pi * rate / 2");
    }
  }
  return c;
}

}  // namespace softarm
