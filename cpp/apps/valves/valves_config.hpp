// softarm-valves' configuration (docs/VALVES.md "The bridge's config"): the
// terminal (address, profile and its register map), the chamber -> valve map,
// the bridge's own limits, the safety timings and the `lcm` section. Every key
// is checked where it is read with the core's strict YAML reader; a bad one is
// a ConfigError naming it ("terminal.festo_cpx.output_offset"), which the app
// prints as one line before exiting 2.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "common/lcm_config.hpp"

namespace softarm::valves {

enum class Profile { kFestoCpx, kFestoVtem, kGeneric };
const char* toString(Profile p);

// Register map of one profile, with its defaults (docs/VALVES.md). Addresses
// are protocol addresses as sent on the wire.
struct FestoCpxConfig {
  int output_address = 40001;
  int output_offset = 2;
  int write_function = 16;  // 16: one FC16 of N words; 6: one FC6 per valve
  int input_address = 45392;
  int input_offset = 3;
  int read_function = 4;    // 3: holding registers, 4: input registers
};

struct FestoVtemConfig {
  int output_address = 40001;
  int output_offset = 0;
  int input_address = 45392;
  int input_offset = 0;
  int write_function = 16;
  int read_function = 4;
  int app_id = 3;
  int app_start_control = 3;
  int acknowledge_mode = 62;
  int end_mode = 61;
  int running_state = 3;
  double start_timeout = 2.0;        // [s]
  double acknowledge_timeout = 1.0;  // [s]
  double exhaust_time = 0.5;         // [s]
};

struct GenericConfig {
  int write_function = 16;
  int setpoint_address = -1;  // required
  int setpoint_stride = 1;
  int read_function = 4;
  int actual_address = -1;    // required
  int actual_stride = 1;
  int diagnostic_offset = -1;  // -1: no diagnostic word
};

struct TerminalConfig {
  std::string host;  // required: no default address in code
  int port = 502;
  int unit_id = 1;
  Profile profile = Profile::kFestoCpx;
  double rate = 200.0;              // [Hz]
  double response_timeout = 0.02;   // [s]
  double scale = 10.0;              // terminal units per kPa
  double offset = 0.0;
  std::array<double, 2> range{0.0, 600.0};  // [kPa], of the chosen profile
  FestoCpxConfig festo_cpx;
  FestoVtemConfig festo_vtem;
  GenericConfig generic;
};

struct LimitsConfig {
  std::vector<double> max_pressure;  // per chamber [kPa]
  std::vector<double> slew_rate;     // per chamber [kPa/s]
  double vent_pressure = 50.0;       // [kPa]
};

struct SafetyConfig {
  double command_timeout = 0.1;    // [s]
  double reconnect_initial = 0.1;  // [s]
  double reconnect_max = 2.0;      // [s]
};

struct ValvesConfig {
  std::string source;  // the file it was read from
  TerminalConfig terminal;
  std::vector<int> valves;  // chamber j -> valve index (a permutation of 0..N-1)
  LimitsConfig limits;
  SafetyConfig safety;
  apps::LcmConfig lcm;

  int chambers() const { return static_cast<int>(valves.size()); }
};

// Reads and checks every key; throws ConfigError naming the first bad one.
ValvesConfig loadValvesConfig(const std::string& path);

// The effective configuration, defaults included, as YAML (--print-config):
// it reads back through loadValvesConfig to the same values.
std::string effectiveConfigYaml(const ValvesConfig& config);

}  // namespace softarm::valves
