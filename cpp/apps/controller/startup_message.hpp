// The daemon's start-up message on <prefix>CONTROLLER_STARTUP
// (lcmtypes/controller_startup_t.lcm), encoded once before the loop starts.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "control_loop.hpp"
#include "daemon_config.hpp"

namespace softarm::daemon {

std::vector<uint8_t> encodeStartupMessage(const DaemonConfig& config, const std::string& config_path,
                                          ClockMode clock);

}  // namespace softarm::daemon
