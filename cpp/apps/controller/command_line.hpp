// softarm-controller's command line (CLI11):
//
//   softarm-controller --config FILE [--clock wall|sim] [--lcm-url URL]
//                      [--rt-priority N] [--lock-memory] [--print-config]
//                      [--sim-link-fd FD]
#pragma once

#include <optional>
#include <string>

#include "control_loop.hpp"

namespace softarm::daemon {

struct CommandLine {
  std::string config_path;
  ClockMode clock = ClockMode::kWall;
  std::optional<std::string> lcm_url;
  std::optional<int> rt_priority;  // SCHED_FIFO priority 1..99
  bool lock_memory = false;
  bool print_config = false;
  // sim: an inherited SOCK_SEQPACKET socket to softarm-plant (its --sim-link-fd;
  // common/sim_link.hpp): the lockstep's round trip goes over it.
  std::optional<int> sim_link_fd;
};

// Parses argv. Returns the options, or sets *exit_code and returns nullopt:
// 0 after --help (printed), 2 on a usage error (one line on stderr).
std::optional<CommandLine> parseCommandLine(int argc, char** argv, int* exit_code);

}  // namespace softarm::daemon
