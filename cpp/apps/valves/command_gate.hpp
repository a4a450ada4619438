// What the bridge accepts from the bus (SPEC 11, docs/VALVES.md): a
// valve_command_t is valid when it is a well-formed message of the configured
// chamber count with every pressure finite and within [0, max_pressure] of
// its chamber; anything else is rejected, counted, and never reaches the
// terminal. The newest valid command wins until command_timeout passes
// without another (then: vent). SOFTARM_ESTOP STOP latches: vent, every
// command ignored until a RESET (which also drops the command in force, so a
// stale command never resumes).
//
// Messages are parsed from their bytes into preallocated storage: no
// allocation, whatever arrives.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "bridge_counters.hpp"
#include "valves_config.hpp"

namespace softarm::valves {

// What decides a cycle's setpoints: valve_state_t's SOURCE_* values.
enum class Source : int8_t { kCommand = 0, kVentStartup = 1, kVentTimeout = 2, kVentEstop = 3, kExhaust = 4 };

class CommandGate {
 public:
  CommandGate(const ValvesConfig& config, BridgeCounters& counters);

  // A SOFTARM_VALVE_CMD datagram, received at monotonic `received_ns`.
  void onCommand(const void* data, size_t size, int64_t received_ns);
  // A SOFTARM_ESTOP datagram.
  void onEstop(const void* data, size_t size);

  // The source of the cycle at monotonic `now_ns` (counts a timeout once).
  Source decide(int64_t now_ns);

  bool estopLatched() const { return estop_; }
  bool hasCommand() const { return has_command_; }
  const double* requested() const { return pressures_.data(); }  // of the command in force
  int64_t seq() const { return seq_; }
  int64_t utime() const { return utime_; }

 private:
  BridgeCounters& counters_;
  std::vector<double> max_pressure_;
  std::vector<double> pressures_, incoming_;
  int64_t timeout_ns_;
  bool estop_ = false;
  bool has_command_ = false;
  bool ever_ = false;      // any valid command since start / reset
  bool timed_out_ = false;
  int64_t seq_ = -1, utime_ = 0, received_ns_ = 0;
};

}  // namespace softarm::valves
