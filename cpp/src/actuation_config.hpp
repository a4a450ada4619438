// YAML sections of the curvature law, the torque filter and the actuation
// (SPEC 3). The caller hands each parser its section (e.g. controller.filter);
// every error is a ConfigError naming the dotted key (controller.filter.omega_n[2]).
// Per-segment values may be one number for every segment.
//
//   curvature:
//     integral_gain: 1.0      # I_q [N m / (rad s)], >= 0
//     integral_limit: 0.5     # clamp of ∫(q̄ − q)dt [rad s], >= 0
//   filter:
//     omega_n: 62.83          # [rad/s], > 0
//     zeta: 0.7               # > 0
//   actuation:
//     p_bias: 50.0            # [kPa], in [p_min, p_max]
//     p_min: 0.0              # [kPa]
//     p_max: 150.0            # [kPa], > p_min
//     slew_rate: 0.0          # [kPa/s] per chamber, optional, 0 = off
#pragma once

#include <Eigen/Core>

#include "softarm/curvature_controller.hpp"
#include "softarm/pressure_mapping.hpp"
#include "softarm/torque_filter.hpp"
#include "yaml_reader.hpp"

namespace softarm {

CurvatureGains parseCurvatureGains(const detail::YamlSection& section, int n);

TorqueFilterConfig parseTorqueFilterConfig(const detail::YamlSection& section, int n);

// α comes from the robot section (robot.actuator_gain): one source of truth.
PressureLimits parsePressureLimits(const detail::YamlSection& section, int n,
                                   const Eigen::VectorXd& alpha_from_robot);

}  // namespace softarm
