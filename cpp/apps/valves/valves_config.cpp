#include "valves_config.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "common/yaml_text.hpp"
#include "yaml_reader.hpp"

namespace softarm::valves {
namespace {

using detail::YamlSection;

// Modbus limits of one request (the protocol's, not ours).
constexpr int kMaxWriteWords = 123;  // FC16
constexpr int kMaxReadWords = 125;   // FC3 / FC4
constexpr int kMaxAddress = 65535;

int integerOr(const YamlSection& s, const char* name, int fallback, int min, int max) {
  return s.has(name) ? s.integer(name, min, max) : fallback;
}

int functionCode(const YamlSection& s, const char* name, int fallback, int a, int b) {
  const int code = integerOr(s, name, fallback, 0, 255);
  if (code != a && code != b) {
    s.fail(name, "must be " + std::to_string(a) + " or " + std::to_string(b) + ", got " + std::to_string(code));
  }
  return code;
}

std::array<double, 2> readRange(const YamlSection& s, std::array<double, 2> fallback) {
  if (!s.has("range")) return fallback;
  const Eigen::VectorXd r = s.vector("range", 2, 0.0, 1e5, false);
  if (!(r[0] < r[1])) s.fail("range", "must be [min, max] with min < max");
  return {r[0], r[1]};
}

// A block of `words` registers from `first` must fit the 16-bit address space.
void checkBlock(const YamlSection& s, const char* key, long first, long words) {
  if (first + words - 1 > kMaxAddress) {
    s.fail(key, "puts the last register at " + std::to_string(first + words - 1) + ", beyond 65535");
  }
}

void checkWords(const YamlSection& s, const char* key, int words, int max, const char* what) {
  if (words > max) {
    s.fail(key, std::string("makes one ") + what + " of " + std::to_string(words) +
                    " registers, more than Modbus allows (" + std::to_string(max) + ")");
  }
}

FestoCpxConfig readCpx(const YamlSection& s, int n, std::array<double, 2>& range) {
  FestoCpxConfig c;
  s.rejectUnknownKeys({"output_address", "output_offset", "write_function", "input_address", "input_offset",
                       "read_function", "range"});
  c.output_address = integerOr(s, "output_address", c.output_address, 0, kMaxAddress);
  c.output_offset = integerOr(s, "output_offset", c.output_offset, 0, kMaxAddress);
  c.write_function = functionCode(s, "write_function", c.write_function, 16, 6);
  c.input_address = integerOr(s, "input_address", c.input_address, 0, kMaxAddress);
  c.input_offset = integerOr(s, "input_offset", c.input_offset, 0, kMaxAddress);
  c.read_function = functionCode(s, "read_function", c.read_function, 3, 4);
  range = readRange(s, range);
  checkBlock(s, "output_offset", static_cast<long>(c.output_address) + c.output_offset, n);
  checkBlock(s, "input_offset", static_cast<long>(c.input_address) + c.input_offset, 3L * n);
  if (c.write_function == 16) checkWords(s, "write_function", n, kMaxWriteWords, "FC16 write");
  checkWords(s, "read_function", 3 * n, kMaxReadWords, "read");
  return c;
}

FestoVtemConfig readVtem(const YamlSection& s, int n, std::array<double, 2>& range) {
  FestoVtemConfig c;
  s.rejectUnknownKeys({"output_address", "output_offset", "input_address", "input_offset", "write_function",
                       "read_function", "app_id", "app_start_control", "acknowledge_mode", "end_mode",
                       "running_state", "start_timeout", "acknowledge_timeout", "exhaust_time", "range"});
  c.output_address = integerOr(s, "output_address", c.output_address, 0, kMaxAddress);
  c.output_offset = integerOr(s, "output_offset", c.output_offset, 0, kMaxAddress);
  c.input_address = integerOr(s, "input_address", c.input_address, 0, kMaxAddress);
  c.input_offset = integerOr(s, "input_offset", c.input_offset, 0, kMaxAddress);
  // A slot's command word and setpoints go together: one FC16 (FC6 would
  // write the command before its setpoints).
  c.write_function = functionCode(s, "write_function", c.write_function, 16, 16);
  c.read_function = functionCode(s, "read_function", c.read_function, 3, 4);
  c.app_id = integerOr(s, "app_id", c.app_id, 0, 63);             // bits 0-5
  c.app_start_control = integerOr(s, "app_start_control", c.app_start_control, 0, 3);  // bits 6-7
  c.acknowledge_mode = integerOr(s, "acknowledge_mode", c.acknowledge_mode, 0, 63);
  c.end_mode = integerOr(s, "end_mode", c.end_mode, 0, 63);
  c.running_state = integerOr(s, "running_state", c.running_state, 0, 3);
  c.start_timeout = s.numberOr("start_timeout", c.start_timeout, 0.01, 600.0);
  c.acknowledge_timeout = s.numberOr("acknowledge_timeout", c.acknowledge_timeout, 0.01, 600.0);
  c.exhaust_time = s.numberOr("exhaust_time", c.exhaust_time, 0.0, 600.0);
  range = readRange(s, range);
  const int slots = (n + 1) / 2;
  checkBlock(s, "output_offset", static_cast<long>(c.output_address) + c.output_offset, 3L * slots);
  checkBlock(s, "input_offset", static_cast<long>(c.input_address) + c.input_offset, 3L * slots);
  checkWords(s, "write_function", 3 * slots, kMaxWriteWords, "FC16 write");
  checkWords(s, "read_function", 3 * slots, kMaxReadWords, "read");
  return c;
}

GenericConfig readGeneric(const YamlSection& s, int n, std::array<double, 2>& range) {
  GenericConfig c;
  s.rejectUnknownKeys({"write_function", "setpoint_address", "setpoint_stride", "read_function",
                       "actual_address", "actual_stride", "diagnostic_offset", "range"});
  c.write_function = functionCode(s, "write_function", c.write_function, 16, 6);
  c.setpoint_address = s.integer("setpoint_address", 0, kMaxAddress);
  c.setpoint_stride = integerOr(s, "setpoint_stride", c.setpoint_stride, 1, 1000);
  c.read_function = functionCode(s, "read_function", c.read_function, 3, 4);
  c.actual_address = s.integer("actual_address", 0, kMaxAddress);
  c.actual_stride = integerOr(s, "actual_stride", c.actual_stride, 1, 1000);
  c.diagnostic_offset = integerOr(s, "diagnostic_offset", c.diagnostic_offset, -1, 1000);
  range = readRange(s, range);
  if (c.write_function == 16 && c.setpoint_stride != 1) {
    s.fail("setpoint_stride", "must be 1 with write_function 16 (one request of contiguous words)");
  }
  if (c.write_function == 16) checkWords(s, "write_function", n, kMaxWriteWords, "FC16 write");
  checkBlock(s, "setpoint_address", c.setpoint_address, static_cast<long>(n - 1) * c.setpoint_stride + 1);
  if (c.diagnostic_offset >= c.actual_stride) {
    s.fail("diagnostic_offset", "must be below actual_stride (" + std::to_string(c.actual_stride) + ")");
  }
  const int read_words = (n - 1) * c.actual_stride + 1 + std::max(0, c.diagnostic_offset);
  checkWords(s, "actual_stride", read_words, kMaxReadWords, "read");
  checkBlock(s, "actual_address", c.actual_address, read_words);
  return c;
}

std::vector<int> readValves(const YamlSection& chambers) {
  chambers.rejectUnknownKeys({"valves"});
  const YAML::Node node = chambers.raw("valves");
  const std::string key = "valves";
  if (!node.IsSequence() || node.size() == 0) chambers.fail(key, "must be a non-empty list of valve indices");
  if (node.size() % 2 != 0) chambers.fail(key, "must have 2 entries per segment (an even number)");
  const int n = static_cast<int>(node.size());
  std::vector<int> valves(static_cast<size_t>(n));
  std::vector<bool> seen(static_cast<size_t>(n), false);
  for (int j = 0; j < n; ++j) {
    const std::string item = key + "[" + std::to_string(j) + "]";
    int v = -1;
    try {
      v = node[j].as<int>();
    } catch (const YAML::Exception&) {
      chambers.fail(item, "must be an integer");
    }
    if (v < 0 || v >= n || seen[static_cast<size_t>(v)]) {
      chambers.fail(item, "must be one of the valves 0.." + std::to_string(n - 1) +
                              ", each once (shift the profile's offsets to use other valves), got " +
                              std::to_string(v));
    }
    seen[static_cast<size_t>(v)] = true;
    valves[static_cast<size_t>(j)] = v;
  }
  return valves;
}

std::vector<double> toStd(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

}  // namespace

const char* toString(Profile p) {
  switch (p) {
    case Profile::kFestoCpx: return "festo_cpx";
    case Profile::kFestoVtem: return "festo_vtem";
    case Profile::kGeneric: return "generic";
  }
  return "?";
}

ValvesConfig loadValvesConfig(const std::string& path) {
  ValvesConfig c;
  c.source = path;
  const YamlSection root(detail::loadYamlFile(path), "", path);
  root.rejectUnknownKeys({"terminal", "chambers", "limits", "safety", "lcm"});

  // The chamber count first: the profile's checks and the limits need it.
  c.valves = readValves(root.section("chambers"));
  const int n = c.chambers();

  const YamlSection t = root.section("terminal");
  t.rejectUnknownKeys({"host", "port", "unit_id", "profile", "rate", "response_timeout", "scale", "offset",
                       "festo_cpx", "festo_vtem", "generic"});
  TerminalConfig& term = c.terminal;
  term.host = t.string("host");
  if (term.host.empty()) t.fail("host", "must be the terminal's address (no default)");
  term.port = integerOr(t, "port", term.port, 1, 65535);
  term.unit_id = integerOr(t, "unit_id", term.unit_id, 0, 255);
  const std::string profile = t.has("profile") ? t.choice("profile", {"festo_cpx", "festo_vtem", "generic"})
                                               : std::string("festo_cpx");
  term.rate = t.numberOr("rate", term.rate, 1.0, 5000.0);
  term.response_timeout = t.numberOr("response_timeout", term.response_timeout, 0.0001, 10.0);
  term.scale = t.numberOr("scale", term.scale, 1e-6, 1e6);
  term.offset = t.numberOr("offset", term.offset, -65535.0, 65535.0);
  // Only the chosen profile's section: another one is most likely a mistake.
  for (const char* other : {"festo_cpx", "festo_vtem", "generic"}) {
    if (other != profile && t.has(other)) {
      t.fail(other, "is not the chosen profile (terminal.profile: " + profile + ")");
    }
  }
  const auto profileSection = [&](const char* name) {
    return t.has(name) ? t.section(name) : YamlSection(YAML::Node(YAML::NodeType::Map), t.childKey(name), path);
  };
  if (profile == "festo_cpx") {
    term.profile = Profile::kFestoCpx;
    term.festo_cpx = readCpx(profileSection("festo_cpx"), n, term.range);
  } else if (profile == "festo_vtem") {
    term.profile = Profile::kFestoVtem;
    term.festo_vtem = readVtem(profileSection("festo_vtem"), n, term.range);
  } else {
    term.profile = Profile::kGeneric;
    if (!t.has("generic")) t.fail("generic", "is missing (the generic profile has no default registers)");
    term.generic = readGeneric(t.section("generic"), n, term.range);
  }
  // Every word the range converts to must be a 16-bit unsigned word.
  const std::string range_key = std::string(toString(term.profile)) + ".range";
  for (const double p : term.range) {
    const double word = std::round(p * term.scale + term.offset);
    if (word < 0.0 || word > 65535.0) {
      t.fail(range_key, "converts to the word " + std::to_string(static_cast<long long>(word)) +
                            " with scale and offset: outside 0..65535");
    }
  }

  const YamlSection l = root.section("limits");
  l.rejectUnknownKeys({"max_pressure", "slew_rate", "vent_pressure"});
  c.limits.max_pressure = toStd(l.vector("max_pressure", n, 1e-3, 1e5, true));
  c.limits.slew_rate = toStd(l.vector("slew_rate", n, 1e-3, 1e9, true));
  c.limits.vent_pressure = l.number("vent_pressure", 0.0, 1e5);
  for (int j = 0; j < n; ++j) {
    if (c.limits.vent_pressure > c.limits.max_pressure[static_cast<size_t>(j)]) {
      l.fail("vent_pressure", "is above max_pressure of chamber " + std::to_string(j));
    }
  }
  if (c.limits.vent_pressure < term.range[0] || c.limits.vent_pressure > term.range[1]) {
    l.fail("vent_pressure", "is outside the terminal's range (" + range_key + ")");
  }

  if (root.has("safety")) {
    const YamlSection s = root.section("safety");
    s.rejectUnknownKeys({"command_timeout", "reconnect_initial", "reconnect_max"});
    c.safety.command_timeout = s.numberOr("command_timeout", c.safety.command_timeout, 1e-4, 3600.0);
    c.safety.reconnect_initial = s.numberOr("reconnect_initial", c.safety.reconnect_initial, 1e-3, 3600.0);
    c.safety.reconnect_max = s.numberOr("reconnect_max", c.safety.reconnect_max, 1e-3, 3600.0);
    if (c.safety.reconnect_max < c.safety.reconnect_initial) {
      s.fail("reconnect_max", "must be at least reconnect_initial");
    }
  }
  c.lcm = apps::readLcmSection(root);
  return c;
}

namespace {

using apps::yamlList;
using apps::yamlNumber;
using apps::yamlQuoted;

}  // namespace

std::string effectiveConfigYaml(const ValvesConfig& c) {
  const TerminalConfig& t = c.terminal;
  std::ostringstream out;
  out << "# softarm-valves effective configuration (--print-config) of " << c.source << "\n"
      << "terminal:\n"
      << "  host: " << yamlQuoted(t.host) << "\n"
      << "  port: " << t.port << "\n"
      << "  unit_id: " << t.unit_id << "\n"
      << "  profile: " << toString(t.profile) << "\n"
      << "  rate: " << yamlNumber(t.rate) << "\n"
      << "  response_timeout: " << yamlNumber(t.response_timeout) << "\n"
      << "  scale: " << yamlNumber(t.scale) << "\n"
      << "  offset: " << yamlNumber(t.offset) << "\n"
      << "  " << toString(t.profile) << ":\n";
  switch (t.profile) {
    case Profile::kFestoCpx: {
      const FestoCpxConfig& p = t.festo_cpx;
      out << "    output_address: " << p.output_address << "\n    output_offset: " << p.output_offset
          << "\n    write_function: " << p.write_function << "\n    input_address: " << p.input_address
          << "\n    input_offset: " << p.input_offset << "\n    read_function: " << p.read_function << "\n";
      break;
    }
    case Profile::kFestoVtem: {
      const FestoVtemConfig& p = t.festo_vtem;
      out << "    output_address: " << p.output_address << "\n    output_offset: " << p.output_offset
          << "\n    input_address: " << p.input_address << "\n    input_offset: " << p.input_offset
          << "\n    write_function: " << p.write_function << "\n    read_function: " << p.read_function
          << "\n    app_id: " << p.app_id << "\n    app_start_control: " << p.app_start_control
          << "\n    acknowledge_mode: " << p.acknowledge_mode << "\n    end_mode: " << p.end_mode
          << "\n    running_state: " << p.running_state << "\n    start_timeout: " << yamlNumber(p.start_timeout)
          << "\n    acknowledge_timeout: " << yamlNumber(p.acknowledge_timeout)
          << "\n    exhaust_time: " << yamlNumber(p.exhaust_time) << "\n";
      break;
    }
    case Profile::kGeneric: {
      const GenericConfig& p = t.generic;
      out << "    write_function: " << p.write_function << "\n    setpoint_address: " << p.setpoint_address
          << "\n    setpoint_stride: " << p.setpoint_stride << "\n    read_function: " << p.read_function
          << "\n    actual_address: " << p.actual_address << "\n    actual_stride: " << p.actual_stride
          << "\n    diagnostic_offset: " << p.diagnostic_offset << "\n";
      break;
    }
  }
  out << "    range: " << yamlList(t.range) << "\n"
      << "chambers:\n  valves: [";
  for (size_t j = 0; j < c.valves.size(); ++j) out << (j ? ", " : "") << c.valves[j];
  out << "]\n"
      << "limits:\n"
      << "  max_pressure: " << yamlList(c.limits.max_pressure) << "\n"
      << "  slew_rate: " << yamlList(c.limits.slew_rate) << "\n"
      << "  vent_pressure: " << yamlNumber(c.limits.vent_pressure) << "\n"
      << "safety:\n"
      << "  command_timeout: " << yamlNumber(c.safety.command_timeout) << "\n"
      << "  reconnect_initial: " << yamlNumber(c.safety.reconnect_initial) << "\n"
      << "  reconnect_max: " << yamlNumber(c.safety.reconnect_max) << "\n"
      << "lcm:\n"
      << "  url: " << yamlQuoted(c.lcm.url) << "\n"
      << "  channel_prefix: " << yamlQuoted(c.lcm.channel_prefix) << "\n";
  return out.str();
}

}  // namespace softarm::valves
