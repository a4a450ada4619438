// softarm-valves: the valve-terminal bridge (SPEC 11, docs/VALVES.md). A thin
// shell over the softarm_valves library: reads the config, opens LCM, runs
// the fixed-rate bridge loop, speaks sd_notify, and on SIGINT/SIGTERM vents,
// runs the terminal's shut-down sequence and exits 0.
//
// Exit codes: 0 stopped by a signal (or --help / --print-config), 1 LCM could
// not be started or the terminal refused its start-up (the message names the
// slot and its status word), 2 bad command line or config (one line naming
// the key).
#include <signal.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "bridge_loop.hpp"
#include "common/exit_message.hpp"
#include "common/lcm_bus.hpp"
#include "common/parse_command_line.hpp"
#include "common/sd_notify.hpp"
#include "common/signals.hpp"
#include "softarm/config_error.hpp"
#include "startup_message.hpp"
#include "valves_config.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;

int fail(int code, std::string message) {
  return softarm::apps::failWithLine("softarm-valves", code, std::move(message));
}

}  // namespace

int main(int argc, char** argv) {
  using namespace softarm::valves;
  std::string config_path;
  std::optional<std::string> lcm_url;
  bool print_config = false;
  CLI::App app{"softarm-valves: drives a pneumatic valve terminal over Modbus TCP from SOFTARM_VALVE_CMD (SPEC 11)"};
  app.add_option("--config", config_path, "bridge config (YAML: terminal, chambers, limits, safety, lcm)")->required();
  app.add_option("--lcm-url", lcm_url, "LCM URL (default: lcm.url of the config)");
  app.add_flag("--print-config", print_config, "print the effective config, defaults included, as YAML and exit");
  if (const auto code = softarm::apps::parseCommandLine(app, "softarm-valves", argc, argv)) return *code;

  ValvesConfig config;
  try {
    config = loadValvesConfig(config_path);
    if (lcm_url) {
      softarm::apps::validateLcmUrl("command line", "--lcm-url", *lcm_url);
      config.lcm.url = *lcm_url;
    }
  } catch (const softarm::ConfigError& e) {
    return fail(2, e.what());
  }
  if (print_config) {
    std::fputs(effectiveConfigYaml(config).c_str(), stdout);
    return std::fflush(stdout) == 0 ? 0 : 1;
  }

  // SIGINT/SIGTERM only set the flag; they interrupt the cycle's sleep.
  softarm::apps::setFlagOnStopSignals(&g_stop);

  softarm::apps::SdNotifier notifier;
  if (!notifier.problem().empty()) {
    std::fprintf(stderr, "softarm-valves: warning: sd_notify disabled: %s\n", notifier.problem().c_str());
  }
  try {
    softarm::apps::LcmBus bus(config.lcm.url);
    auto loop = std::make_unique<BridgeLoop>(config, bus, notifier);
    std::fprintf(stderr, "softarm-valves: %s terminal at %s:%d (unit %d), %g Hz, %d chambers, LCM %s, channels %s*\n",
                 toString(config.terminal.profile), config.terminal.host.c_str(), config.terminal.port,
                 config.terminal.unit_id, config.terminal.rate, config.chambers(), config.lcm.url.c_str(),
                 config.lcm.channel_prefix.c_str());
    notifier.notify("READY=1\nSTATUS=running");
    try {
      loop->run(&g_stop, encodeStartupMessage(config, config_path));
    } catch (const StartupError& e) {
      notifier.notify("STOPPING=1");
      return fail(1, e.what());
    }
    notifier.notify("STOPPING=1");
    loop->shutdown();
    const BridgeCounters& c = loop->counters();
    std::fprintf(stderr,
                 "softarm-valves: stopped after %lld cycles, %lld missed; %lld commands applied, %lld rejected; "
                 "%lld write / %lld read errors, %lld reconnects\n",
                 static_cast<long long>(c.get(Counter::kCycles)), static_cast<long long>(c.get(Counter::kMissedCycles)),
                 static_cast<long long>(c.get(Counter::kCommandsApplied)),
                 static_cast<long long>(c.get(Counter::kRejectedSize) + c.get(Counter::kRejectedNonfinite) +
                                        c.get(Counter::kRejectedRange) + c.get(Counter::kRejectedMalformed)),
                 static_cast<long long>(c.get(Counter::kWriteErrors)), static_cast<long long>(c.get(Counter::kReadErrors)),
                 static_cast<long long>(c.get(Counter::kReconnects)));
    return 0;
  } catch (const std::exception& e) {
    return fail(1, e.what());
  }
}
