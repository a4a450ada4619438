#include "config_printer.hpp"

#include <Eigen/Core>
#include <charconv>
#include <sstream>

namespace softarm::daemon {
namespace {

// Shortest text that reads back as the same double (std::to_chars): the output
// round-trips exactly and shows 0.1 as 0.1.
std::string number(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

template <class Vector>
std::string list(const Vector& v) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + number(v[i]);
  return s + "]";
}

std::string quoted(const std::string& text) {
  std::string s = "\"";
  for (const char ch : text) {
    if (ch == '"' || ch == '\\') s += '\\';
    s += ch;
  }
  return s + "\"";
}

void writeSurface(std::ostringstream& out, const NamedSurface& s) {
  out << "  - ";
  if (!s.name.empty()) out << "name: " << quoted(s.name) << "\n    ";
  const auto& p = s.surface.points();
  switch (s.surface.kind()) {
    case Surface::Kind::kLine:
      out << "type: line\n    a: " << list(p[0]) << "\n    b: " << list(p[1]) << "\n";
      break;
    case Surface::Kind::kCircle:
      out << "type: circle\n    center: " << list(p[0]) << "\n    radius: "
          << number(s.surface.radius()) << "\n";
      break;
    case Surface::Kind::kPolyline:
      out << "type: polyline\n    points: [";
      for (size_t i = 0; i < p.size(); ++i) out << (i ? ", " : "") << list(p[i]);
      out << "]\n";
      break;
  }
}

}  // namespace

std::string effectiveConfigYaml(const DaemonConfig& config) {
  const ControllerConfig& c = config.controller;
  const ModelParameters& m = c.robot.model;
  const int n = static_cast<int>(m.lengths.size());
  std::ostringstream out;
  out << "# softarm-controller effective configuration (--print-config) of " << c.source << "\n";

  const Eigen::VectorXd inertias = m.inertias.size() == n ? m.inertias : Eigen::VectorXd::Zero(n);
  out << "robot:\n"
      << "  segments: " << n << "\n"
      << "  lengths: " << list(m.lengths) << "\n"
      << "  masses: " << list(m.masses) << "\n"
      << "  inertias: " << list(inertias) << "\n"
      << "  stiffness: " << list(m.stiffness) << "\n"
      << "  damping: " << list(m.damping) << "\n"
      << "  actuator_gain: " << list(c.robot.actuator_gain) << "\n"
      << "  gravity: " << list(m.gravity) << "\n"
      << "  base: " << list(m.base) << "\n";

  out << "surfaces:\n";
  for (const NamedSurface& s : c.surfaces) writeSurface(out, s);

  const EstimatorConfig& e = c.estimator;
  out << "controller:\n"
      << "  rate: " << number(c.rate) << "\n"
      << "  status_rate: " << number(c.status_rate) << "\n"
      << "  curvature_limit: " << number(c.curvature_limit) << "\n"
      << "  estimator:\n    body_ids: [";
  for (size_t i = 0; i < e.body_ids.size(); ++i) out << (i ? ", " : "") << e.body_ids[i];
  out << "]\n"
      << "    base_pose: " << list(e.base_pose) << "\n"
      << "    plane: " << toString(e.plane) << "\n"
      << "    quaternion_tolerance: " << number(e.quaternion_tolerance) << "\n"
      << "    measurement_noise: " << number(e.measurement_noise) << "\n"
      << "    process_noise: " << number(e.process_noise) << "\n";

  out << "  curvature:\n"
      << "    integral_gain: " << list(c.curvature.integral_gain) << "\n"
      << "    integral_limit: " << list(c.curvature.integral_limit) << "\n";

  const ImpedanceGains& g = c.impedance;
  const Eigen::VectorXd posture = g.posture.size() == n ? g.posture : Eigen::VectorXd::Zero(n);
  out << "  impedance:\n"
      << "    stiffness: " << list(g.stiffness) << "\n"
      << "    damping: " << list(g.damping) << "\n"
      << "    integral_gain: " << number(g.integral_gain) << "\n"
      << "    integral_limit: " << number(g.integral_limit) << "\n"
      << "    null_space:\n"
      << "      enabled: " << (g.null_space ? "true" : "false") << "\n"
      << "      posture: " << list(posture) << "\n"
      << "      stiffness: " << number(g.null_stiffness) << "\n"
      << "      damping: " << number(g.null_damping) << "\n";

  const ContactConfig& k = c.contact;
  out << "  contact:\n";
  if (!c.surfaces.front().name.empty()) out << "    surface: " << quoted(c.surfaces.front().name) << "\n";
  out << "    source: " << toString(k.source) << "\n"
      << "    x0: " << list(k.x0) << "\n"
      << "    x_target: " << list(k.x_target) << "\n"
      << "    delta: " << number(k.delta) << "\n"
      << "    approach_delta: " << number(k.approach_delta) << "\n"
      << "    epsilon: " << number(k.epsilon) << "\n"
      << "    settle_time: " << number(k.settle_time) << "\n"
      << "    settle_speed: " << number(k.settle_speed) << "\n"
      << "    contact_lost_time: " << number(k.contact_lost_time) << "\n"
      << "    force_on: " << number(k.force_on) << "\n"
      << "    force_off: " << number(k.force_off) << "\n"
      << "    distance_on: " << number(k.distance_on) << "\n"
      << "    distance_off: " << number(k.distance_off) << "\n";

  out << "  filter:\n"
      << "    omega_n: " << list(c.filter.omega_n) << "\n"
      << "    zeta: " << list(c.filter.zeta) << "\n";

  const PressureLimits& a = c.actuation;
  out << "  actuation:\n"
      << "    p_bias: " << number(a.p_bias) << "\n"
      << "    p_min: " << number(a.p_min) << "\n"
      << "    p_max: " << number(a.p_max) << "\n"
      << "    slew_rate: " << number(a.slew_rate) << "\n";

  const SafetyConfig& s = c.safety;
  out << "  safety:\n"
      << "    mocap_timeout: " << number(s.mocap_timeout) << "\n"
      << "    contact_timeout: " << number(s.contact_timeout) << "\n"
      << "    max_clock_skew: " << number(s.max_clock_skew) << "\n"
      << "    task_timeout: " << number(s.task_timeout) << "\n"
      << "    action: " << (s.action == SafeAction::kHold ? "hold" : "vent") << "\n"
      << "    recovery: " << (s.recovery == FaultRecovery::kAutomatic ? "automatic" : "reset") << "\n";

  const ValveMonitorConfig& v = c.valves;
  out << "  valves:\n"
      << "    monitor: " << (v.monitor ? "true" : "false") << "\n"
      << "    timeout: " << number(v.timeout) << "\n"
      << "    tolerance: " << number(v.tolerance) << "\n"
      << "    tolerance_time: " << number(v.tolerance_time) << "\n";

  out << "lcm:\n"
      << "  url: " << quoted(config.lcm.url) << "\n"
      << "  channel_prefix: " << quoted(config.lcm.channel_prefix) << "\n";
  return out.str();
}

}  // namespace softarm::daemon
