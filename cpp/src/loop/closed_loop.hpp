// The sim-clock lockstep of softarm-plant and softarm-controller in one
// process, without LCM (SPEC 14): the plant's side (sim_lockstep.hpp: the
// clock of each tick with the scenario's tasks, the command applied, one
// period, the sensor messages and the ground truth) and the daemon's side
// (controller_step.hpp: the same Controller from the same config, its inputs
// in the daemon's order, the command and the status) — the very code the two
// binaries run, handing each other the encoded messages they would publish.
// The daemon decodes what it receives (the clock with its tasks, mocap,
// contact) and the plant the valve command, as from the wire, so every value
// takes the path it takes between the processes: the plant's log of a
// lockstep run and this loop's log are the same, payload for payload.
//
// What the bus adds and this loop does not: re-sent clocks (transport, never
// in the plant's log), the daemon's timing figures (wall time; zero here), the
// daemon's safe command at shutdown (never applied). The daemon's last status
// at its shutdown is logged (the harness's metrics read it).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "softarm/plant/plant.hpp"

namespace softarm::loop {

struct TaskEvent {
  int64_t utime = 0;             // scenario time [µs] (a --tasks log's event timestamp)
  std::vector<uint8_t> message;  // an encoded task_command_t
};

struct LoggedEvent {
  std::string channel;
  int64_t utime = 0;  // the log timestamp (the plant's, on the sim clock)
  std::vector<uint8_t> data;
};

struct ClosedLoopOptions {
  std::string controller_config;  // the daemon's config file (--config)
  std::string plant_config;       // the plant's (--config)
  uint64_t seed = 0;              // the plant's noise seed (--seed)
  double duration = 0.0;          // simulated seconds (--duration)
  std::vector<TaskEvent> tasks;   // the schedule (--tasks), in time order
  std::string log_path;           // an LCM log of the run ("" for none)
  bool keep_events = false;       // the same events in memory (ClosedLoopResult::events)
};

struct ClosedLoopResult {
  int64_t ticks = 0;
  double sim_seconds = 0.0;
  double wall_seconds = 0.0;  // of the loop alone
  long non_finite_commands = 0;
  plant::PlantStats plant;
  std::vector<LoggedEvent> events;  // with keep_events
};

// Runs the loop for options.duration. ConfigError for a bad config (naming
// the key, as the binaries report it), std::invalid_argument for configs that
// disagree or a schedule that is not one, std::runtime_error if CVODE fails.
ClosedLoopResult runClosedLoop(const ClosedLoopOptions& options);

}  // namespace softarm::loop
