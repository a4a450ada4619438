#include "impedance_config.hpp"

#include <cmath>
#include <limits>

#include "softarm/model.hpp"

namespace softarm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// InvalidParameter's what() is "<parameter>: <problem>"; the key already names
// the parameter, so only the problem goes into the ConfigError.
std::string problemOf(const InvalidParameter& e) {
  const std::string what = e.what();
  const std::string prefix = e.parameter() + ": ";
  return what.compare(0, prefix.size(), prefix) == 0 ? what.substr(prefix.size()) : what;
}

Eigen::Vector2d point2(const detail::YamlSection& s, const char* name) {
  return s.vector(name, 2, -kInf, kInf, false);
}

// One [x, y] item of a list of points; `item` is its key relative to `s`.
Eigen::Vector2d pointItem(const detail::YamlSection& s, const YAML::Node& node,
                          const std::string& item) {
  if (!node.IsSequence() || node.size() != 2) s.fail(item, "must be a list of 2 numbers [x, y]");
  Eigen::Vector2d p;
  for (int k = 0; k < 2; ++k) {
    const std::string coordinate = item + "[" + std::to_string(k) + "]";
    if (!node[k].IsScalar()) s.fail(coordinate, "must be a number");
    try {
      p[k] = node[k].as<double>();
    } catch (const YAML::Exception&) {
      s.fail(coordinate, "must be a number, got '" + node[k].Scalar() + "'");
    }
    if (!std::isfinite(p[k])) s.fail(coordinate, "must be finite");
  }
  return p;
}

}  // namespace

Surface parseSurface(const detail::YamlSection& entry) {
  const std::string type = entry.choice("type", {"line", "circle", "polyline"});
  try {
    if (type == "line") {
      entry.rejectUnknownKeys({"name", "type", "a", "b"});
      return Surface::line(point2(entry, "a"), point2(entry, "b"));
    }
    if (type == "circle") {
      entry.rejectUnknownKeys({"name", "type", "center", "radius"});
      return Surface::circle(point2(entry, "center"),
                             entry.number("radius", std::numeric_limits<double>::min(), kInf));
    }
    entry.rejectUnknownKeys({"name", "type", "points"});
    const YAML::Node list = entry.raw("points");
    if (!list.IsSequence() || list.size() < 2) {
      entry.fail("points", "must be a list of at least 2 points [x, y]");
    }
    std::vector<Eigen::Vector2d> points;
    points.reserve(list.size());
    for (size_t i = 0; i < list.size(); ++i) {
      points.push_back(pointItem(entry, list[i], "points[" + std::to_string(i) + "]"));
    }
    return Surface::polyline(points);
  } catch (const InvalidParameter& e) {
    entry.fail(e.parameter(), problemOf(e));
  }
}

std::vector<std::pair<std::string, Surface>> parseSurfaces(const detail::YamlSection& parent,
                                                          const char* name) {
  const YAML::Node list = parent.raw(name);
  if (!list.IsSequence() || list.size() == 0) {
    parent.fail(name, "must be a non-empty list of surfaces");
  }
  std::vector<std::pair<std::string, Surface>> surfaces;
  for (size_t i = 0; i < list.size(); ++i) {
    const detail::YamlSection entry(list[i], parent.childKey(name) + "[" + std::to_string(i) + "]",
                                    parent.source());
    const std::string entry_name = entry.stringOr("name", "");
    for (const auto& s : surfaces) {
      if (!entry_name.empty() && s.first == entry_name) {
        entry.fail("name", "'" + entry_name + "' is used by an earlier surface");
      }
    }
    surfaces.emplace_back(entry_name, parseSurface(entry));
  }
  return surfaces;
}

ImpedanceGains parseImpedanceGains(const detail::YamlSection& impedance, int n) {
  impedance.rejectUnknownKeys(
      {"stiffness", "damping", "integral_gain", "integral_limit", "null_space"});
  ImpedanceGains g;
  g.stiffness = impedance.vector("stiffness", 2, 0.0, kInf, true);
  g.damping = impedance.vector("damping", 2, 0.0, kInf, true);
  g.integral_gain = impedance.number("integral_gain", 0.0, kInf);
  g.integral_limit = impedance.number("integral_limit", 0.0, kInf);
  g.posture = Eigen::VectorXd::Zero(n);
  if (impedance.has("null_space")) {
    const detail::YamlSection ns = impedance.section("null_space");
    ns.rejectUnknownKeys({"enabled", "posture", "stiffness", "damping"});
    g.null_space = ns.boolean("enabled");
    if (ns.has("posture")) g.posture = ns.vector("posture", n, -kInf, kInf, true);
    g.null_stiffness = ns.numberOr("stiffness", 0.0, 0.0, kInf);
    g.null_damping = ns.numberOr("damping", 0.0, 0.0, kInf);
  }
  try {
    validate(g, n);
  } catch (const InvalidParameter& e) {
    impedance.fail(e.parameter(), problemOf(e));
  }
  return g;
}

ContactConfig parseContactConfig(const detail::YamlSection& contact) {
  contact.rejectUnknownKeys({"surface", "source", "x0", "x_target", "delta", "approach_delta",
                             "epsilon", "settle_time", "settle_speed", "contact_lost_time",
                             "force_on", "force_off", "distance_on", "distance_off"});
  ContactConfig c;
  c.source = contact.choice("source", {"force_sensor", "geometry"}) == "geometry"
                 ? ContactSource::kGeometry
                 : ContactSource::kForceSensor;
  c.x0 = point2(contact, "x0");
  c.x_target = point2(contact, "x_target");
  c.delta = contact.numberOr("delta", c.delta, 0.0, kInf);
  c.approach_delta = contact.numberOr("approach_delta", c.approach_delta, 0.0, kInf);
  c.epsilon = contact.numberOr("epsilon", c.epsilon, std::numeric_limits<double>::min(), kInf);
  c.settle_time = contact.numberOr("settle_time", c.settle_time, 0.0, kInf);
  c.settle_speed = contact.numberOr("settle_speed", c.settle_speed,
                                    std::numeric_limits<double>::min(), kInf);
  c.contact_lost_time = contact.numberOr("contact_lost_time", c.contact_lost_time, 0.0, kInf);
  c.force_on = contact.numberOr("force_on", c.force_on, std::numeric_limits<double>::min(), kInf);
  c.force_off = contact.numberOr("force_off", c.force_off, 0.0, kInf);
  c.distance_on = contact.numberOr("distance_on", c.distance_on, -kInf, kInf);
  c.distance_off = contact.numberOr("distance_off", c.distance_off, -kInf, kInf);
  try {
    validate(c);  // the cross-field rules (hysteresis order)
  } catch (const InvalidParameter& e) {
    contact.fail(e.parameter(), problemOf(e));
  }
  return c;
}

ImpedanceTaskConfig parseImpedanceTask(const YAML::Node& document, const std::string& source,
                                       int n) {
  const detail::YamlSection root(document, "", source);
  const detail::YamlSection controller = root.section("controller");
  ImpedanceGains gains = parseImpedanceGains(controller.section("impedance"), n);
  const detail::YamlSection contact = controller.section("contact");
  ContactConfig contact_config = parseContactConfig(contact);
  const auto surfaces = parseSurfaces(root, "surfaces");
  size_t chosen = 0;
  if (contact.has("surface")) {
    const std::string wanted = contact.string("surface");
    chosen = surfaces.size();
    for (size_t i = 0; i < surfaces.size(); ++i) {
      if (surfaces[i].first == wanted) chosen = i;
    }
    if (chosen == surfaces.size()) {
      contact.fail("surface", "'" + wanted + "' names no entry of surfaces");
    }
  } else if (surfaces.size() != 1) {
    contact.fail("surface", "is required when there are several surfaces");
  }
  return ImpedanceTaskConfig{std::move(gains), contact_config, surfaces[chosen].first,
                             surfaces[chosen].second};
}

ImpedanceTaskConfig loadImpedanceTask(const std::string& path, int n) {
  return parseImpedanceTask(detail::loadYamlFile(path), path, n);
}

}  // namespace softarm
