// The daemon's configuration: the core's ControllerConfig (robot, surfaces,
// controller) plus the top-level `lcm` section the core leaves to the daemon
// (common/lcm_config.hpp, shared with softarm-valves).
//
//   lcm:                                    # optional; these are the defaults
//     url: "udpm://239.255.76.67:7667?ttl=0"
//     channel_prefix: SOFTARM_              # letters, digits, _ and -; channels are <prefix>MOCAP, ...
//
// Errors are ConfigError naming the dotted key ("lcm.url"), like every other
// loader of the project.
#pragma once

#include <string>

#include "common/lcm_config.hpp"
#include "softarm/controller_config.hpp"

namespace softarm::daemon {

using apps::kDefaultChannelPrefix;
using apps::kDefaultLcmUrl;
using apps::LcmConfig;
using apps::validateLcmUrl;

struct DaemonConfig {
  ControllerConfig controller;
  LcmConfig lcm;
};

// loadControllerConfig(path) and the `lcm` section of the same file.
DaemonConfig loadDaemonConfig(const std::string& path);

}  // namespace softarm::daemon
