// The daemon's configuration: the core's ControllerConfig (robot, surfaces,
// controller) plus the top-level `lcm` section the core leaves to the daemon.
//
//   lcm:                                    # optional; these are the defaults
//     url: "udpm://239.255.76.67:7667?ttl=0"
//     channel_prefix: SOFTARM_              # letters, digits, _ and -; channels are <prefix>MOCAP, ...
//
// Errors are ConfigError naming the dotted key ("lcm.url"), like every other
// loader of the project.
#pragma once

#include <string>

#include "softarm/controller_config.hpp"

namespace softarm::daemon {

inline constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0";
inline constexpr const char* kDefaultChannelPrefix = "SOFTARM_";

struct LcmConfig {
  std::string url = kDefaultLcmUrl;
  std::string channel_prefix = kDefaultChannelPrefix;
};

struct DaemonConfig {
  ControllerConfig controller;
  LcmConfig lcm;
};

// loadControllerConfig(path) and the `lcm` section of the same file.
DaemonConfig loadDaemonConfig(const std::string& path);

// The checks of the `lcm` keys, also applied to --lcm-url; `key` names the
// value in the error ("lcm.url" or "--lcm-url").
void validateLcmUrl(const std::string& source, const std::string& key, const std::string& url);

}  // namespace softarm::daemon
