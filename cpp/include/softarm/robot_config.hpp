// The `robot` section of a YAML config: the arm's physical parameters.
//
//   robot:
//     segments: 5
//     lengths: [0.1, 0.1, 0.1, 0.1, 0.1]   # or one number for every segment
//     masses: 0.05
//     inertias: 0.0          # optional, default 0
//     stiffness: 0.4
//     damping: 0.03
//     actuator_gain: 0.004   # alpha_i [N m / kPa]
//     gravity: [0.0, 0.0]    # optional, default [0, 0]
//     base: [0.0, 0.0, 0.0]  # optional, default [0, 0, 0]
#pragma once

#include <string>

#include "softarm/config_error.hpp"
#include "softarm/model.hpp"

namespace YAML {
class Node;
}

namespace softarm {

struct RobotConfig {
  ModelParameters model;
  Eigen::VectorXd actuator_gain;  // alpha_i > 0: tau_i = alpha_i (p_a - p_b)
};

// Reads the `robot` section of `path` (other top-level sections are left to
// their own loaders). Throws ConfigError naming the key.
RobotConfig loadRobotConfig(const std::string& path);

// The same from an already parsed document; `source` names it in errors.
RobotConfig parseRobotConfig(const YAML::Node& document, const std::string& source);

}  // namespace softarm
