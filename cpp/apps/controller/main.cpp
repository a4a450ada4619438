// softarm-controller: the controller daemon (SPEC 6, issue 5). A thin shell:
// the control math is the core's softarm::Controller; this binary reads the
// config, wires LCM, runs the fixed-rate or lockstep loop, publishes status,
// speaks sd_notify, and on SIGINT/SIGTERM commands the safe action and exits 0.
//
// Exit codes: 0 stopped by a signal (or --help / --print-config), 1 LCM could
// not be started, 2 bad command line or config (one line naming the key).
#include <signal.h>

#include <cstdio>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "command_line.hpp"
#include "common/exit_message.hpp"
#include "common/lcm_bus.hpp"
#include "common/sd_notify.hpp"
#include "common/sim_link.hpp"
#include "common/signals.hpp"
#include "config_printer.hpp"
#include "control_loop.hpp"
#include "daemon_config.hpp"
#include "realtime_setup.hpp"
#include "startup_message.hpp"
#include "softarm/config_error.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;

int fail(int code, std::string message) {
  return softarm::apps::failWithLine("softarm-controller", code, std::move(message));
}

}  // namespace

int main(int argc, char** argv) {
  using namespace softarm::daemon;
  int exit_code = 0;
  const auto options = parseCommandLine(argc, argv, &exit_code);
  if (!options) return exit_code;

  DaemonConfig config;
  try {
    config = loadDaemonConfig(options->config_path);
    if (options->lcm_url) {
      validateLcmUrl("command line", "--lcm-url", *options->lcm_url);
      config.lcm.url = *options->lcm_url;
    }
  } catch (const softarm::ConfigError& e) {
    return fail(2, e.what());
  }
  if (config.controller.valves.monitor && options->clock == ClockMode::kSim) {
    // The valve bridge and its terminal run in real time; a lockstep has no bridge to watch.
    return fail(2, options->config_path + std::string(": controller.valves.monitor: the valve bridge "
                                                      "runs on the wall clock; not with --clock sim"));
  }
  if (options->print_config) {
    std::fputs(effectiveConfigYaml(config).c_str(), stdout);
    return std::fflush(stdout) == 0 ? 0 : 1;
  }

  // SIGINT/SIGTERM only set the flag. Wall mode: they interrupt the sleep;
  // sim mode: they stay blocked except inside ppoll, so none is missed.
  softarm::apps::setFlagOnStopSignals(&g_stop);
  sigset_t wait_mask;
  sigemptyset(&wait_mask);
  if (options->clock == ClockMode::kSim) wait_mask = softarm::apps::blockStopSignals();

  SdNotifier notifier;
  if (!notifier.problem().empty()) {
    std::fprintf(stderr, "softarm-controller: warning: sd_notify disabled: %s\n", notifier.problem().c_str());
  }
  try {
    std::unique_ptr<softarm::apps::SimLink> link;
    try {
      link = softarm::apps::openSimLink(options->sim_link_fd, "--sim-link-fd");
    } catch (const std::invalid_argument& e) {
      return fail(2, e.what());
    }
    // With the sim link the daemon only publishes on LCM (input_channels.hpp).
    LcmBus bus(config.lcm.url, link == nullptr);
    // On the heap: its timing histograms are ~0.6 MB.
    auto loop_owner = std::make_unique<ControlLoop>(config, options->clock, bus, notifier, link.get());
    ControlLoop& loop = *loop_owner;
    // After every allocation of the start-up, before the first tick.
    applyRealtime(options->rt_priority, options->lock_memory);
    const bool sim = options->clock == ClockMode::kSim;
    std::fprintf(stderr, "softarm-controller: %s clock, %g Hz, %d segments, LCM %s, channels %s*%s\n",
                 sim ? "sim" : "wall", config.controller.rate,
                 static_cast<int>(config.controller.robot.model.lengths.size()), config.lcm.url.c_str(),
                 config.lcm.channel_prefix.c_str(), link ? ", sim link to the plant" : "");
    notifier.notify(sim ? "READY=1\nSTATUS=running, sim clock" : "READY=1\nSTATUS=running, wall clock");
    loop.run(&g_stop, wait_mask, encodeStartupMessage(config, options->config_path, options->clock));
    loop.shutdown();
    notifier.notify("STOPPING=1");
    const TimingSummary compute = loop.timing().sinceStart(TimingStats::kCompute);
    const TimingSummary wake = loop.timing().sinceStart(TimingStats::kWakeLatency);
    std::fprintf(stderr,
                 "softarm-controller: stopped after %llu ticks, %lld overruns; compute p50 %.1f "
                 "p99 %.1f max %.1f us; wake-up latency p50 %.1f p99 %.1f max %.1f us\n",
                 static_cast<unsigned long long>(loop.ticks()), static_cast<long long>(loop.overruns()),
                 compute.p50_us, compute.p99_us, compute.max_us, wake.p50_us, wake.p99_us, wake.max_us);
    // Compute in its parts (softarm bench --daemon reads this line).
    const auto part = [&](TimingStats::Part p) { return loop.timing().part(p); };
    const TimingSummary drain = part(TimingStats::kDrain), inputs = part(TimingStats::kInputs),
                        publish = part(TimingStats::kPublish);
    std::fprintf(stderr,
                 "softarm-controller: compute parts p50/p99/max us: drain %.1f/%.1f/%.1f, "
                 "inputs+tick %.1f/%.1f/%.1f, publish %.1f/%.1f/%.1f\n",
                 drain.p50_us, drain.p99_us, drain.max_us, inputs.p50_us, inputs.p99_us, inputs.max_us,
                 publish.p50_us, publish.p99_us, publish.max_us);
    return 0;
  } catch (const softarm::ConfigError& e) {
    return fail(2, e.what());
  } catch (const std::invalid_argument& e) {
    // The core's own validation of a value the config loader let through.
    return fail(2, std::string(options->config_path) + ": " + e.what());
  } catch (const std::exception& e) {
    return fail(1, e.what());
  }
}
