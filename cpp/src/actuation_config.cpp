#include "actuation_config.hpp"

#include <limits>
#include <string>

namespace softarm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTiny = std::numeric_limits<double>::min();  // "> 0" as a closed bound

}  // namespace

CurvatureGains parseCurvatureGains(const detail::YamlSection& section, int n) {
  section.rejectUnknownKeys({"integral_gain", "integral_limit"});
  CurvatureGains g;
  g.integral_gain = section.vector("integral_gain", n, 0.0, kInf, true);
  g.integral_limit = section.vector("integral_limit", n, 0.0, kInf, true);
  return g;
}

TorqueFilterConfig parseTorqueFilterConfig(const detail::YamlSection& section, int n) {
  section.rejectUnknownKeys({"omega_n", "zeta"});
  TorqueFilterConfig c;
  c.omega_n = section.vector("omega_n", n, kTiny, kInf, true);
  c.zeta = section.vector("zeta", n, kTiny, kInf, true);
  return c;
}

PressureLimits parsePressureLimits(const detail::YamlSection& section, int n,
                                   const Eigen::VectorXd& alpha_from_robot) {
  section.rejectUnknownKeys({"p_bias", "p_min", "p_max", "slew_rate"});
  PressureLimits l;
  if (alpha_from_robot.size() != n) {
    // A programming error of the caller, but reported as the key it stems from.
    throw ConfigError(section.source(), "robot.actuator_gain",
                      "has " + std::to_string(alpha_from_robot.size()) + " entries, expected " +
                          std::to_string(n));
  }
  l.alpha = alpha_from_robot;
  l.p_min = section.number("p_min");
  l.p_max = section.number("p_max");
  if (!(l.p_max > l.p_min)) section.fail("p_max", "must be > p_min");
  l.p_bias = section.number("p_bias", l.p_min, l.p_max);
  l.slew_rate = section.numberOr("slew_rate", 0.0, 0.0, kInf);
  try {
    validatePressureLimits(l);  // the mapping's own checks (α), reported as config keys
  } catch (const InvalidParameter& e) {
    // Only α can fail here (the rest was range-checked above); "alpha[2]" is
    // robot.actuator_gain[2] in the config.
    const std::string& p = e.parameter();
    const std::string index = p.rfind("alpha", 0) == 0 ? p.substr(5) : std::string();
    throw ConfigError(section.source(), "robot.actuator_gain" + index, e.what());
  }
  return l;
}

}  // namespace softarm
