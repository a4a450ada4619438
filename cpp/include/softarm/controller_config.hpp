// The controller's configuration: the `robot` section (the nominal model, or
// `robot_file:` naming a robot config) and the `controller` section of a YAML
// file (config/controller.yaml). Every error names its key (ConfigError).
#pragma once

#include <string>
#include <vector>

#include "softarm/config_error.hpp"
#include "softarm/contact_state_machine.hpp"
#include "softarm/curvature_controller.hpp"
#include "softarm/impedance_controller.hpp"
#include "softarm/mocap_estimator.hpp"
#include "softarm/pressure_mapping.hpp"
#include "softarm/robot_config.hpp"
#include "softarm/surface.hpp"
#include "softarm/torque_filter.hpp"

namespace softarm {

enum class SafeAction { kHold, kVent };
enum class FaultRecovery { kAutomatic, kOnReset };

struct SafetyConfig {
  double mocap_timeout = 0.05;    // [s] without an accepted frame → FAULT (closed-loop tasks)
  double contact_timeout = 0.1;   // [s] without a sensor reading → sensor invalid (no contact)
  // Inputs stamped further ahead of the controller's clock are rejected [s];
  // below mocap_timeout / 2, so one accepted early stamp cannot starve mocap.
  double max_clock_skew = 0.01;
  double task_timeout = 1.0;      // [s] a task stamped longer ago is rejected (too old)
  SafeAction action = SafeAction::kVent;
  FaultRecovery recovery = FaultRecovery::kAutomatic;
};

// controller.valves (optional): watching the valve bridge (softarm-valves,
// SPEC 11) through its <prefix>VALVE_STATE. With monitor on, a bridge silent
// (or reading no pressure back) for `timeout`, or a chamber whose actual
// pressure is more than `tolerance` from the setpoint the bridge wrote for
// longer than `tolerance_time`, is a FAULT while a closed-loop or pressure
// task runs; those tasks are refused while the bridge is not fresh.
struct ValveMonitorConfig {
  bool monitor = false;
  double timeout = 0.1;          // [s] from the receipt of the last state with a read-back
  double tolerance = 20.0;       // [kPa] |actual - setpoint|
  double tolerance_time = 0.3;   // [s] continuously beyond tolerance -> FAULT
};

struct NamedSurface {
  std::string name;
  Surface surface;
};

struct ControllerConfig {
  std::string source;             // the file it came from
  RobotConfig robot;              // the controller's nominal model
  double rate = 1000.0;           // [Hz]
  double status_rate = 50.0;      // [Hz]
  double curvature_limit = 3.14159265358979323846;  // |q̄_i| accepted in a task [rad]
  EstimatorConfig estimator;
  CurvatureGains curvature;
  ImpedanceGains impedance;
  ContactConfig contact;          // including the default x_0 and x_t
  std::vector<NamedSurface> surfaces;  // at least one; the first is the default
  TorqueFilterConfig filter;
  PressureLimits actuation;
  SafetyConfig safety;
  ValveMonitorConfig valves;
};

ControllerConfig loadControllerConfig(const std::string& path);

}  // namespace softarm
