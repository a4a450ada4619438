#include "mocap_estimator_config.hpp"

#include <limits>
#include <string>

#include "softarm/model.hpp"

namespace softarm {

EstimatorConfig parseEstimatorConfig(const detail::YamlSection& section, int n) {
  section.rejectUnknownKeys({"body_ids", "base_pose", "plane", "quaternion_tolerance",
                             "measurement_noise", "process_noise"});
  constexpr double kInf = std::numeric_limits<double>::infinity();
  EstimatorConfig c;

  const YAML::Node ids = section.raw("body_ids");
  const size_t frames = static_cast<size_t>(n < 0 ? 0 : n) + 1;
  if (!ids.IsSequence()) {
    section.fail("body_ids", "must be a list of " + std::to_string(frames) + " body ids");
  }
  if (ids.size() != frames) {
    section.fail("body_ids", "has " + std::to_string(ids.size()) + " entries, expected " +
                                 std::to_string(frames) + " (frames 0..n)");
  }
  c.body_ids.resize(frames);
  for (size_t i = 0; i < frames; ++i) {
    const std::string item = "body_ids[" + std::to_string(i) + "]";
    if (!ids[i].IsScalar()) section.fail(item, "must be an integer");
    try {
      c.body_ids[i] = ids[i].as<int32_t>();
    } catch (const YAML::Exception&) {
      section.fail(item, "must be an integer, got '" + ids[i].Scalar() + "'");
    }
  }

  if (section.has("base_pose")) c.base_pose = section.vector("base_pose", 3, -kInf, kInf, false);
  if (section.has("plane")) {
    const std::string plane = section.choice("plane", {"xy", "yz", "zx"});
    c.plane = plane == "xy" ? RobotPlane::kXY : plane == "yz" ? RobotPlane::kYZ : RobotPlane::kZX;
  }
  // Ranges are left to the estimator's own validation below, so YAML and C++
  // callers get the same rule and the same message.
  c.quaternion_tolerance =
      section.numberOr("quaternion_tolerance", c.quaternion_tolerance, -kInf, kInf);
  c.measurement_noise = section.numberOr("measurement_noise", c.measurement_noise, -kInf, kInf);
  c.process_noise = section.numberOr("process_noise", c.process_noise, -kInf, kInf);

  try {
    MocapEstimator::validate(n, c);
  } catch (const InvalidParameter& e) {
    // what() is "<parameter>: <problem>"; the key is reported once, in full.
    const std::string what = e.what();
    const size_t prefix = e.parameter().size() + 2;
    section.fail(e.parameter(), what.size() > prefix ? what.substr(prefix) : what);
  }
  return c;
}

EstimatorConfig loadEstimatorConfig(const std::string& path, int n) {
  const detail::YamlSection root(detail::loadYamlFile(path), "", path);
  return parseEstimatorConfig(root.section("controller").section("estimator"), n);
}

}  // namespace softarm
