// Configuration of the plant simulator (config/plant.yaml, SPEC 4):
//
//   robot: ...        # the TRUE arm (robot_config.hpp format); by default it
//                     # differs from config/robot.yaml (stiffness +20 %,
//                     # damping +30 %, actuator_gain -10 %, masses +10 %)
//   surfaces: ...     # optional obstacles, the format the controller reads
//                     # (impedance_config.hpp); absent = free space
//   plant:
//     period: 0.001               # sim period = controller period [s]
//     seed: 1                     # of every noise source (--seed overrides)
//     initial:                    # optional
//       q: 0.0                    # [rad], one number or n
//       dq: 0.0                   # [rad/s], one number or n
//       pressures: 50.0           # chamber pressures [kPa], one number or 2n
//     integrator:                 # CVODE on [q, dq]; the pressures are exact (valve_lag.hpp)
//       rtol: 1.0e-6
//       atol: 1.0e-5              # on q [rad] and dq [rad/s]
//       max_step: 0.0             # [s], 0 = CVODE's choice
//       max_steps: 100000         # internal steps per output interval
//       linear_solver: schur      # Newton systems: schur (n x n Schur complement of
//                                 # the [q, dq] structure, the fast one) | dense
//                                 # (SUNDIALS' dense LU of the 2n x 2n matrix)
//     valves:
//       time_constant: 0.02       # first-order lag [s], one number or 2n
//       p_min: 0.0                # commands are clamped into [p_min, p_max] [kPa]
//       p_max: 150.0
//       input: command            # command: <prefix>VALVE_CMD through the lag above |
//                                 # terminal: <prefix><terminal_channel> (terminal_pressures_t,
//                                 # the valve-terminal emulator's outlet pressures) as the
//                                 # chamber pressures, no lag, no clamp; wall clock only
//       terminal_channel: TERMINAL_PRESSURES   # channel suffix (input: terminal)
//       tubing: [0, 1, 2, ...]    # chamber j is fed by valve tubing[j]: 2n distinct
//                                 # valve indices >= 0 (default identity)
//     friction:                   # of the mass points on the plane
//       viscous: 0.0              # [N s/m], one number or n
//       coulomb: 0.0              # Coulomb coefficient (x mass x normal_acceleration)
//       normal_acceleration: 9.81 # what presses the arm on the plane [m/s^2]
//       regularization_velocity: 1.0e-3   # [m/s]
//     contact:
//       points: tip               # tip | all_tips
//       stiffness: 2000.0         # k_n [N/m]
//       damping: 5.0              # d_n [N s/m]
//       friction: 0.2             # mu
//       regularization_velocity: 1.0e-3   # [m/s]
//     mocap:
//       rate: 250.0               # [Hz]
//       latency: 0.004            # capture -> publish [s]
//       position_noise: 2.0e-4    # sigma per axis [m]
//       angle_noise: 2.0e-3       # sigma of the in-plane angle [rad]
//       dropout: 0.0              # probability that a whole frame is missing
//       occlusion: 0.0            # probability per body per frame (tracked = false)
//       body_ids: [-1, 1, 2, 3, 4, 5]   # frames 0..n; -1 = frame not published
//       plane: xy                 # xy | yz | zx (mocap_estimator.hpp's convention)
//       plane_offset: 0.0         # position along the plane normal [m]
//     contact_sensor:
//       rate: 1000.0              # [Hz]
//       latency: 0.0              # [s]
//       noise: 0.01               # sigma per axis [N]
//       threshold: 0.05           # |force| above it sets in_contact [N]
//     sim:                        # lockstep (--clock sim)
//       reply_timeout: 1.0        # [s] wall time for the valve command of a tick
//       startup_timeout: 10.0     # [s] for the first reply (seq 0 is re-sent meanwhile)
//     lcm:
//       url: "udpm://239.255.76.67:7667?ttl=0"
//       channel_prefix: SOFTARM_  # channels <prefix>MOCAP, <prefix>VALVE_CMD, ...
//
// Every key of `plant` except period has a default (the values above).
// Every error is a ConfigError naming its dotted key.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "softarm/config_error.hpp"
#include "softarm/mocap_estimator.hpp"
#include "softarm/robot_config.hpp"
#include "softarm/surface.hpp"

namespace YAML {
class Node;
}

namespace softarm::plant {

// How CVODE's Newton systems (I - gamma J) x = b are solved; both are direct
// LU solvers with partial pivoting on the same matrix, so they agree to rounding.
enum class LinearSolverKind {
  kSchur,  // n x n Schur complement of the [q, dq] block structure (second_order_*.hpp)
  kDense,  // SUNDIALS' SUNLinSol_Dense on the full 2n x 2n matrix (the reference)
};

struct IntegratorSettings {
  double rtol = 1e-6;
  double atol = 1e-5;  // q [rad], dq [rad/s]
  double max_step = 0.0;        // 0 = unlimited
  int max_steps = 100000;
  LinearSolverKind linear_solver = LinearSolverKind::kSchur;
};

// Where the chamber pressures come from (plant.valves.input).
enum class ValveInput {
  kCommand,   // the valve command, through the first-order lag (valve_lag.hpp)
  kTerminal,  // the valve terminal's outlet pressures as given (terminal_coupling.hpp)
};

struct ValveSettings {
  Eigen::VectorXd time_constant;  // (2n) [s]
  double p_min = 0.0;             // [kPa]
  double p_max = 150.0;           // [kPa]
  ValveInput input = ValveInput::kCommand;
  std::string terminal_channel = "TERMINAL_PRESSURES";  // suffix after lcm.channel_prefix
  std::vector<int> tubing;        // (2n) chamber j <- valve tubing[j]
};

struct FrictionSettings {
  Eigen::VectorXd viscous;          // (n) [N s/m]
  double coulomb = 0.0;             // coefficient
  double normal_acceleration = 9.81;
  double regularization_velocity = 1e-3;
  bool enabled() const { return coulomb > 0.0 || (viscous.size() > 0 && viscous.maxCoeff() > 0.0); }
};

enum class ContactPoints { kTip, kAllTips };

struct ContactSettings {
  ContactPoints points = ContactPoints::kTip;
  double stiffness = 2000.0;  // k_n [N/m]
  double damping = 5.0;       // d_n [N s/m]
  double friction = 0.2;      // mu
  double regularization_velocity = 1e-3;
};

struct NamedObstacle {
  std::string name;
  Surface surface;
};

struct MocapSettings {
  double rate = 250.0;
  double latency = 0.004;
  double position_noise = 2e-4;
  double angle_noise = 2e-3;
  double dropout = 0.0;
  double occlusion = 0.0;
  std::vector<int32_t> body_ids;  // (n+1), -1 = not published
  RobotPlane plane = RobotPlane::kXY;
  double plane_offset = 0.0;
};

struct ContactSensorSettings {
  double rate = 1000.0;
  double latency = 0.0;
  double noise = 0.01;
  double threshold = 0.05;
};

struct SimSettings {
  double reply_timeout = 1.0;
  double startup_timeout = 10.0;
};

struct LcmSettings {
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  std::string channel_prefix = "SOFTARM_";
};

struct PlantConfig {
  std::string source;
  RobotConfig robot;  // true parameters
  std::vector<NamedObstacle> surfaces;
  double period = 1e-3;
  uint64_t seed = 1;
  Eigen::VectorXd initial_q, initial_dq, initial_pressures;  // (n), (n), (2n)
  IntegratorSettings integrator;
  ValveSettings valves;
  FrictionSettings friction;
  ContactSettings contact;
  MocapSettings mocap;
  ContactSensorSettings contact_sensor;
  SimSettings sim;
  LcmSettings lcm;

  int n() const { return static_cast<int>(robot.model.lengths.size()); }
};

PlantConfig loadPlantConfig(const std::string& path);
PlantConfig parsePlantConfig(const YAML::Node& document, const std::string& source);
// YAML (or JSON) text, e.g. a config built in Python; `source` names it in errors.
PlantConfig parsePlantConfigText(const std::string& text, const std::string& source);

}  // namespace softarm::plant
