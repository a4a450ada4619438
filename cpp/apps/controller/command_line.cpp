#include "command_line.hpp"

#include <CLI/CLI.hpp>

#include "common/parse_command_line.hpp"

namespace softarm::daemon {

std::optional<CommandLine> parseCommandLine(int argc, char** argv, int* exit_code) {
  CommandLine c;
  std::string clock = "wall";
  CLI::App app{"softarm-controller: the soft arm's real-time controller on LCM (SPEC 6)"};
  app.add_option("--config", c.config_path, "controller config (YAML: robot_file or robot, surfaces, "
                                            "controller, lcm)")
      ->required();
  app.add_option("--clock", clock, "wall: fixed rate on CLOCK_MONOTONIC; sim: one tick per "
                                   "SOFTARM_SIM_CLOCK (lockstep with softarm-plant --clock sim)")
      ->check(CLI::IsMember({"wall", "sim"}));
  app.add_option("--lcm-url", c.lcm_url, "LCM URL (default: lcm.url of the config)");
  app.add_option("--rt-priority", c.rt_priority, "run the loop under SCHED_FIFO at this priority "
                                                 "(warns and continues if not permitted)")
      ->check(CLI::Range(1, 99));
  app.add_flag("--lock-memory", c.lock_memory, "mlockall the process (warns and continues if not "
                                               "permitted)");
  app.add_flag("--print-config", c.print_config, "print the effective config, defaults included, "
                                                 "as YAML and exit");
  app.add_option("--sim-link-fd", c.sim_link_fd,
                 "sim: an inherited SOCK_SEQPACKET socket to the plant (its --sim-link-fd): clock, "
                 "mocap and contact come over it, the command goes over it too (all still on LCM)");
  if (const auto code = apps::parseCommandLine(app, "softarm-controller", argc, argv)) {
    *exit_code = *code;
    return std::nullopt;
  }
  c.clock = clock == "sim" ? ClockMode::kSim : ClockMode::kWall;
  if (c.sim_link_fd && c.clock != ClockMode::kSim) {
    *exit_code = apps::failWithLine("softarm-controller", 2, "--sim-link-fd is for --clock sim only");
    return std::nullopt;
  }
  return c;
}

}  // namespace softarm::daemon
