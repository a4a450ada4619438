#include "softarm/robot_config.hpp"

#include <limits>

#include "yaml_reader.hpp"

namespace softarm {

RobotConfig parseRobotConfig(const YAML::Node& document, const std::string& source) {
  const detail::YamlSection root(document, "", source);
  const detail::YamlSection robot = root.section("robot");
  robot.rejectUnknownKeys({"segments", "lengths", "masses", "inertias", "stiffness", "damping",
                           "actuator_gain", "gravity", "base"});
  constexpr double kInf = std::numeric_limits<double>::infinity();
  constexpr double kTiny = std::numeric_limits<double>::min();  // "> 0" as a closed bound
  const int n = robot.integer("segments", 1, 1024);
  RobotConfig c;
  c.model.lengths = robot.vector("lengths", n, kTiny, kInf, true);
  c.model.masses = robot.vector("masses", n, kTiny, kInf, true);
  c.model.inertias = robot.has("inertias") ? robot.vector("inertias", n, 0.0, kInf, true)
                                           : Eigen::VectorXd::Zero(n);
  c.model.stiffness = robot.vector("stiffness", n, 0.0, kInf, true);
  c.model.damping = robot.vector("damping", n, 0.0, kInf, true);
  c.actuator_gain = robot.vector("actuator_gain", n, kTiny, kInf, true);
  if (robot.has("gravity")) c.model.gravity = robot.vector("gravity", 2, -kInf, kInf, false);
  if (robot.has("base")) c.model.base = robot.vector("base", 3, -kInf, kInf, false);
  try {
    Model check(c.model);  // the model's own validation, reported as a config key
  } catch (const InvalidParameter& e) {
    throw ConfigError(source, "robot." + e.parameter(), e.what());
  }
  return c;
}

RobotConfig loadRobotConfig(const std::string& path) {
  return parseRobotConfig(detail::loadYamlFile(path), path);
}

}  // namespace softarm
