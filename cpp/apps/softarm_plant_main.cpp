// softarm-plant: the simulated arm on LCM (SPEC 4, 5).
//
//   softarm-plant --config FILE --clock wall|sim|offline [--lcm-url URL]
//                 [--duration S] [--seed N] [--log FILE.lcmlog] [--csv FILE.csv]
//                 [--pressures FILE.csv] [--expect-segments N] [--channel-prefix P]
//                 [--tasks FILE.lcmlog] [--recorder [--recorder-window W]]
//                 [--sim-link-fd FD] [--recorder-link-fd FD]
//
// sim mode: --tasks carries a scenario's task schedule into the lockstep (see
// plant_clock_modes.hpp); --recorder waits for softarm-recorder's acks, so the
// bus log of the run is complete: clock k goes out once clock k - W is
// acknowledged (--recorder-window W, default 0: every clock before the next;
// give softarm-recorder --ack-every N with N <= W). --sim-link-fd: one end of
// a socket pair whose other end the controller has (common/sim_link.hpp): the
// lockstep's round trip goes over it, everything is still published on LCM;
// --recorder-link-fd: the same with softarm-recorder (--ack-link-fd), whose
// acks then come over it.
// offline needs --pressures (time + 2n chamber pressures per row, held until
// the next row) and --log and/or --csv. --expect-segments N: the segment count
// of the controller's config; a plant config with another count is refused at
// start-up (exit 2) — in sim and wall modes a valve command of the wrong size
// is refused the same way. Exit codes: 0 done or stopped by SIGINT/SIGTERM,
// 1 integration failure, 2 bad arguments or config, 3 lockstep timeout or LCM
// failure. With plant.valves.input: terminal (wall clock only) the chamber
// pressures are the valve terminal's, from <prefix><plant.valves.terminal_channel>,
// and <prefix>VALVE_CMD is not subscribed.
#include <signal.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <lcm/lcm-cpp.hpp>
#include <optional>
#include <string>

#include "common/parse_command_line.hpp"
#include "common/sim_link.hpp"
#include "common/signals.hpp"
#include "plant/plant_clock_modes.hpp"
#include "plant/plant_outputs.hpp"
#include "softarm/config_error.hpp"
#include "softarm/plant/plant.hpp"
#include "softarm/plant/plant_config.hpp"
#include "softarm/plant/pressure_schedule.hpp"

namespace {

int fail(int code, const std::string& message) {
  return softarm::apps::failWithLine("softarm-plant", code, message);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"softarm-plant: SUNDIALS CVODE simulation of the soft arm with emulated mocap, "
               "contact sensor and valves, on LCM"};
  std::string config_path, clock = "wall", lcm_url, log_path, csv_path, pressures_path, prefix;
  std::optional<double> duration;
  std::optional<uint64_t> seed;
  std::optional<int> expect_segments;
  app.add_option("--config", config_path, "plant config (YAML: robot, surfaces, plant)")->required();
  app.add_option("--clock", clock, "wall | sim | offline")
      ->check(CLI::IsMember({"wall", "sim", "offline"}));
  app.add_option("--lcm-url", lcm_url, "LCM URL (default: plant.lcm.url of the config)");
  app.add_option("--duration", duration, "simulated seconds (default: until SIGINT/SIGTERM; "
                                         "offline: the last row of --pressures)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", seed, "noise seed (default: plant.seed of the config)");
  app.add_option("--pressures", pressures_path, "offline: CSV of time, 2n chamber pressures");
  app.add_option("--log", log_path, "write the plant's messages to this LCM log");
  app.add_option("--csv", csv_path, "write the ground truth, one row per period, to this CSV");
  app.add_option("--expect-segments", expect_segments,
                 "segment count of the controller's config; a different plant config is an error")
      ->check(CLI::PositiveNumber);
  app.add_option("--channel-prefix", prefix, "channel prefix (default: plant.lcm.channel_prefix)");
  std::string tasks_path;
  bool recorder = false;
  app.add_option("--tasks", tasks_path,
                 "sim: LCM log of task_command_t events at their scenario times; each rides in the "
                 "sim clock of its tick");
  app.add_flag("--recorder", recorder, "sim: wait for softarm-recorder's acks (pace the lockstep to the record)");
  std::optional<int> sim_link_fd;
  app.add_option("--sim-link-fd", sim_link_fd,
                 "sim: an inherited SOCK_SEQPACKET socket to the controller (its --sim-link-fd): the "
                 "lockstep's messages go over it too, the commands come over it");
  std::optional<int> recorder_link_fd;
  app.add_option("--recorder-link-fd", recorder_link_fd,
                 "sim with --recorder: an inherited SOCK_SEQPACKET socket to softarm-recorder (its "
                 "--ack-link-fd): the acks come over it instead of from the bus");
  int64_t recorder_window = 0;
  app.add_option("--recorder-window", recorder_window,
                 "sim with --recorder: ticks the plant may run ahead of the recorder's last ack "
                 "(0: wait for the ack of every clock)")
      ->check(CLI::NonNegativeNumber);
  double clock_drift_ppm = 0.0;
  app.add_option("--clock-drift", clock_drift_ppm,
                 "wall: the plant's clock runs this many ppm fast against the host's (its frames "
                 "come that much sooner; stamps stay on the host's clock)")
      ->check(CLI::Range(-1000.0, 1000.0));
  if (const auto code = softarm::apps::parseCommandLine(app, "softarm-plant", argc, argv)) return *code;

  softarm::plant::PlantConfig config;
  try {
    config = softarm::plant::loadPlantConfig(config_path);
  } catch (const softarm::ConfigError& e) {
    return fail(2, e.what());
  }
  if (expect_segments && *expect_segments != config.n()) {
    return fail(2, config_path + ": robot.segments: is " + std::to_string(config.n()) +
                       " but the controller's config has " + std::to_string(*expect_segments) +
                       " segments (--expect-segments)");
  }
  if (config.valves.input == softarm::plant::ValveInput::kTerminal && clock != "wall") {
    // The terminal's emulator regulates in real time; a lockstep cannot wait for it.
    return fail(2, config_path + ": plant.valves.input: terminal needs --clock wall (the valve "
                                 "terminal runs in real time), got --clock " + clock);
  }
  if (!lcm_url.empty()) config.lcm.url = lcm_url;
  if (!prefix.empty()) config.lcm.channel_prefix = prefix;

  softarm::plant::PressureSchedule schedule;
  int64_t duration_ns = duration ? std::llround(*duration * 1e9) : -1;
  if (clock == "offline") {
    if (pressures_path.empty()) return fail(2, "--clock offline needs --pressures FILE");
    if (log_path.empty() && csv_path.empty()) return fail(2, "--clock offline needs --log and/or --csv");
    try {
      schedule = softarm::plant::loadPressureCsv(pressures_path, config.n());
    } catch (const softarm::ConfigError& e) {
      return fail(2, e.what());
    }
    if (duration_ns < 0) duration_ns = schedule.times_ns.back();
  } else if (!pressures_path.empty()) {
    return fail(2, "--pressures is for --clock offline only");
  }
  if (clock != "sim" && (!tasks_path.empty() || recorder)) {
    return fail(2, "--tasks and --recorder are for --clock sim only");
  }
  if (recorder_window != 0 && !recorder) return fail(2, "--recorder-window needs --recorder");
  if (sim_link_fd && clock != "sim") return fail(2, "--sim-link-fd is for --clock sim only");
  if (recorder_link_fd && !recorder) return fail(2, "--recorder-link-fd needs --recorder");
  std::unique_ptr<softarm::apps::SimLink> sim_link, recorder_link;
  try {
    sim_link = softarm::apps::openSimLink(sim_link_fd, "--sim-link-fd");
    recorder_link = softarm::apps::openSimLink(recorder_link_fd, "--recorder-link-fd");
  } catch (const std::invalid_argument& e) {
    return fail(2, e.what());
  }
  if (clock != "wall" && clock_drift_ppm != 0.0) return fail(2, "--clock-drift is for --clock wall only");

  // SIGINT/SIGTERM only set a flag. In the LCM modes they stay blocked except
  // inside the waits (ppoll), so the flag is seen without races.
  softarm::apps::setFlagOnStopSignals(&softarm::plant_app::g_stop);
  softarm::plant_app::ClockOptions options;
  options.duration_ns = duration_ns;
  options.lcm_url = config.lcm.url;
  options.recorder = recorder;
  options.recorder_window = recorder_window;
  options.clock_drift_ppm = clock_drift_ppm;
  options.link = sim_link.get();
  options.recorder_link = recorder_link.get();
  if (!tasks_path.empty()) {
    try {
      options.tasks = softarm::plant_app::loadTaskSchedule(
          tasks_path, std::llround(config.period * 1e9));
    } catch (const std::exception& e) {
      return fail(2, e.what());
    }
  }
  if (clock != "offline") options.wait_mask = softarm::apps::blockStopSignals();

  try {
    softarm::plant::Plant plant(config, seed ? *seed : config.seed);
    if (clock == "offline") {
      softarm::plant_app::MessageSink out(config.lcm.channel_prefix, nullptr, log_path, csv_path,
                                          config.n());
      return softarm::plant_app::runOfflineClock(plant, schedule, duration_ns, out);
    }
    lcm::LCM lcm(config.lcm.url);
    if (!lcm.good()) return fail(3, "cannot open LCM at " + config.lcm.url);
    softarm::plant_app::MessageSink out(config.lcm.channel_prefix, &lcm, log_path, csv_path,
                                        config.n());
    return clock == "sim" ? softarm::plant_app::runSimClock(plant, lcm, out, options)
                          : softarm::plant_app::runWallClock(plant, lcm, out, options);
  } catch (const softarm::ConfigError& e) {
    return fail(2, e.what());
  } catch (const std::invalid_argument& e) {
    return fail(2, e.what());
  } catch (const std::exception& e) {
    return fail(1, e.what());
  }
}
