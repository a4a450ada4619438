#include "softarm/plant/plant_config.hpp"

#include <yaml-cpp/yaml.h>

#include <limits>

#include "impedance_config.hpp"
#include "yaml_reader.hpp"

namespace softarm::plant {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTiny = std::numeric_limits<double>::min();  // "> 0" as a closed bound

// Optional sub-map: an absent key reads as an empty map, so every default applies.
detail::YamlSection optionalSection(const detail::YamlSection& parent, const char* name) {
  if (parent.has(name)) return parent.section(name);
  return detail::YamlSection(YAML::Node(YAML::NodeType::Map), parent.childKey(name),
                             parent.source());
}

Eigen::VectorXd vectorOr(const detail::YamlSection& s, const char* name, int size, double fallback,
                         double min, double max) {
  return s.has(name) ? s.vector(name, size, min, max, true) : Eigen::VectorXd::Constant(size, fallback);
}

uint64_t parseSeed(const detail::YamlSection& s, const char* name) {
  const YAML::Node node = s.raw(name);
  if (!node.IsScalar()) s.fail(name, "must be a non-negative integer");
  try {
    return node.as<uint64_t>();
  } catch (const YAML::Exception&) {
    s.fail(name, "must be a non-negative integer, got '" + node.Scalar() + "'");
  }
}

std::vector<int32_t> parseBodyIds(const detail::YamlSection& s, const char* name, int frames) {
  const YAML::Node list = s.raw(name);
  if (!list.IsSequence()) s.fail(name, "must be a list of " + std::to_string(frames) + " integers");
  if (static_cast<int>(list.size()) != frames) {
    s.fail(name, "has " + std::to_string(list.size()) + " entries, expected " +
                     std::to_string(frames) + " (frames 0..n)");
  }
  std::vector<int32_t> ids;
  for (int k = 0; k < frames; ++k) {
    const std::string item = std::string(name) + "[" + std::to_string(k) + "]";
    int32_t id = 0;
    try {
      id = list[k].as<int32_t>();
    } catch (const YAML::Exception&) {
      s.fail(item, "must be an integer");
    }
    if (id < -1) s.fail(item, "must be >= 0, or -1 for a frame that is not published");
    for (int j = 0; j < k; ++j) {
      if (id >= 0 && ids[static_cast<size_t>(j)] == id) {
        s.fail(item, "repeats the id of frame " + std::to_string(j));
      }
    }
    ids.push_back(id);
  }
  return ids;
}

// plant.valves.tubing: 2n distinct valve indices (a permutation or a subset
// of the terminal's valves); default identity.
std::vector<int> parseTubing(const detail::YamlSection& s, const char* name, int chambers) {
  std::vector<int> tubing;
  if (!s.has(name)) {
    for (int j = 0; j < chambers; ++j) tubing.push_back(j);
    return tubing;
  }
  const YAML::Node list = s.raw(name);
  if (!list.IsSequence()) s.fail(name, "must be a list of " + std::to_string(chambers) + " valve indices");
  if (static_cast<int>(list.size()) != chambers) {
    s.fail(name, "has " + std::to_string(list.size()) + " entries, expected " +
                     std::to_string(chambers) + " (one valve per chamber, 2 per segment)");
  }
  constexpr int kMaxValve = 1023;
  for (int j = 0; j < chambers; ++j) {
    const std::string item = std::string(name) + "[" + std::to_string(j) + "]";
    int valve = -1;
    try {
      valve = list[j].as<int>();
    } catch (const YAML::Exception&) {
      s.fail(item, "must be an integer valve index");
    }
    if (valve < 0 || valve > kMaxValve) s.fail(item, "must be in [0, " + std::to_string(kMaxValve) + "]");
    for (int i = 0; i < j; ++i) {
      if (tubing[static_cast<size_t>(i)] == valve) {
        s.fail(item, "repeats valve " + std::to_string(valve) + " of chamber " + std::to_string(i) +
                         " (one valve feeds one chamber)");
      }
    }
    tubing.push_back(valve);
  }
  return tubing;
}

RobotPlane parsePlane(const detail::YamlSection& s, const char* name) {
  if (!s.has(name)) return RobotPlane::kXY;
  const std::string v = s.choice(name, {"xy", "yz", "zx"});
  if (v == "yz") return RobotPlane::kYZ;
  if (v == "zx") return RobotPlane::kZX;
  return RobotPlane::kXY;
}

void parsePlantSection(const detail::YamlSection& p, PlantConfig& c) {
  const int n = c.n();
  p.rejectUnknownKeys({"period", "seed", "initial", "integrator", "valves", "friction", "contact",
                       "mocap", "contact_sensor", "sim", "lcm"});
  c.period = p.number("period", 1e-6, 10.0);
  c.seed = p.has("seed") ? parseSeed(p, "seed") : 1;

  const detail::YamlSection valves = optionalSection(p, "valves");
  valves.rejectUnknownKeys({"time_constant", "p_min", "p_max", "input", "terminal_channel", "tubing"});
  c.valves.time_constant = vectorOr(valves, "time_constant", 2 * n, 0.02, 1e-6, kInf);
  c.valves.p_min = valves.numberOr("p_min", 0.0, -kInf, kInf);
  c.valves.p_max = valves.numberOr("p_max", 150.0, -kInf, kInf);
  if (!(c.valves.p_max > c.valves.p_min)) valves.fail("p_max", "must be > p_min");
  if (valves.has("input")) {
    c.valves.input = valves.choice("input", {"command", "terminal"}) == "terminal"
                         ? ValveInput::kTerminal
                         : ValveInput::kCommand;
  }
  c.valves.terminal_channel = valves.stringOr("terminal_channel", c.valves.terminal_channel);
  if (c.valves.terminal_channel.empty()) valves.fail("terminal_channel", "is empty");
  c.valves.tubing = parseTubing(valves, "tubing", 2 * n);

  const detail::YamlSection initial = optionalSection(p, "initial");
  initial.rejectUnknownKeys({"q", "dq", "pressures"});
  c.initial_q = vectorOr(initial, "q", n, 0.0, -kInf, kInf);
  c.initial_dq = vectorOr(initial, "dq", n, 0.0, -kInf, kInf);
  c.initial_pressures = vectorOr(initial, "pressures", 2 * n,
                                 std::max(c.valves.p_min, std::min(50.0, c.valves.p_max)),
                                 c.valves.p_min, c.valves.p_max);

  const detail::YamlSection integ = optionalSection(p, "integrator");
  integ.rejectUnknownKeys({"rtol", "atol", "max_step", "max_steps", "linear_solver"});
  c.integrator.rtol = integ.numberOr("rtol", 1e-6, 1e-14, 1e-1);
  c.integrator.atol = integ.numberOr("atol", 1e-5, kTiny, 1.0);
  c.integrator.max_step = integ.numberOr("max_step", 0.0, 0.0, kInf);
  c.integrator.max_steps = integ.has("max_steps") ? integ.integer("max_steps", 10, 100000000)
                                                  : 100000;
  if (integ.has("linear_solver")) {
    c.integrator.linear_solver = integ.choice("linear_solver", {"schur", "dense"}) == "schur"
                                     ? LinearSolverKind::kSchur
                                     : LinearSolverKind::kDense;
  }

  const detail::YamlSection fr = optionalSection(p, "friction");
  fr.rejectUnknownKeys({"viscous", "coulomb", "normal_acceleration", "regularization_velocity"});
  c.friction.viscous = vectorOr(fr, "viscous", n, 0.0, 0.0, kInf);
  c.friction.coulomb = fr.numberOr("coulomb", 0.0, 0.0, kInf);
  c.friction.normal_acceleration = fr.numberOr("normal_acceleration", 9.81, 0.0, kInf);
  c.friction.regularization_velocity = fr.numberOr("regularization_velocity", 1e-3, kTiny, kInf);

  const detail::YamlSection ct = optionalSection(p, "contact");
  ct.rejectUnknownKeys({"points", "stiffness", "damping", "friction", "regularization_velocity"});
  if (ct.has("points")) {
    c.contact.points =
        ct.choice("points", {"tip", "all_tips"}) == "tip" ? ContactPoints::kTip : ContactPoints::kAllTips;
  }
  c.contact.stiffness = ct.numberOr("stiffness", 2000.0, kTiny, kInf);
  c.contact.damping = ct.numberOr("damping", 5.0, 0.0, kInf);
  c.contact.friction = ct.numberOr("friction", 0.2, 0.0, kInf);
  c.contact.regularization_velocity = ct.numberOr("regularization_velocity", 1e-3, kTiny, kInf);

  const detail::YamlSection mc = optionalSection(p, "mocap");
  mc.rejectUnknownKeys({"rate", "latency", "position_noise", "angle_noise", "dropout", "occlusion",
                        "body_ids", "plane", "plane_offset"});
  c.mocap.rate = mc.numberOr("rate", 250.0, 1e-3, 1e6);
  c.mocap.latency = mc.numberOr("latency", 0.004, 0.0, 10.0);
  c.mocap.position_noise = mc.numberOr("position_noise", 2e-4, 0.0, kInf);
  c.mocap.angle_noise = mc.numberOr("angle_noise", 2e-3, 0.0, kInf);
  c.mocap.dropout = mc.numberOr("dropout", 0.0, 0.0, 1.0);
  c.mocap.occlusion = mc.numberOr("occlusion", 0.0, 0.0, 1.0);
  if (mc.has("body_ids")) {
    c.mocap.body_ids = parseBodyIds(mc, "body_ids", n + 1);
  } else {
    c.mocap.body_ids.assign(static_cast<size_t>(n + 1), -1);  // base untracked, tips 1..n
    for (int k = 1; k <= n; ++k) c.mocap.body_ids[static_cast<size_t>(k)] = k;
  }
  c.mocap.plane = parsePlane(mc, "plane");
  c.mocap.plane_offset = mc.numberOr("plane_offset", 0.0, -kInf, kInf);

  const detail::YamlSection cs = optionalSection(p, "contact_sensor");
  cs.rejectUnknownKeys({"rate", "latency", "noise", "threshold"});
  c.contact_sensor.rate = cs.numberOr("rate", 1000.0, 1e-3, 1e6);
  c.contact_sensor.latency = cs.numberOr("latency", 0.0, 0.0, 10.0);
  c.contact_sensor.noise = cs.numberOr("noise", 0.01, 0.0, kInf);
  c.contact_sensor.threshold = cs.numberOr("threshold", 0.05, 0.0, kInf);

  const detail::YamlSection sim = optionalSection(p, "sim");
  sim.rejectUnknownKeys({"reply_timeout", "startup_timeout"});
  c.sim.reply_timeout = sim.numberOr("reply_timeout", 1.0, 1e-3, 3600.0);
  c.sim.startup_timeout = sim.numberOr("startup_timeout", 10.0, 1e-3, 3600.0);

  const detail::YamlSection lcm = optionalSection(p, "lcm");
  lcm.rejectUnknownKeys({"url", "channel_prefix"});
  c.lcm.url = lcm.stringOr("url", c.lcm.url);
  c.lcm.channel_prefix = lcm.stringOr("channel_prefix", c.lcm.channel_prefix);
}

}  // namespace

PlantConfig parsePlantConfig(const YAML::Node& document, const std::string& source) {
  PlantConfig c;
  c.source = source;
  c.robot = parseRobotConfig(document, source);
  const detail::YamlSection root(document, "", source);
  if (root.has("surfaces")) {
    for (auto& [name, surface] : parseSurfaces(root, "surfaces")) {
      c.surfaces.push_back(NamedObstacle{name, surface});
    }
  }
  parsePlantSection(root.section("plant"), c);
  return c;
}

PlantConfig loadPlantConfig(const std::string& path) {
  return parsePlantConfig(detail::loadYamlFile(path), path);
}

PlantConfig parsePlantConfigText(const std::string& text, const std::string& source) {
  YAML::Node document;
  try {
    document = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(source, "(document)", std::string("is not valid YAML: ") + e.what());
  }
  return parsePlantConfig(document, source);
}

}  // namespace softarm::plant
