// --print-config: the effective configuration (file values, defaults filled
// in, command-line overrides applied) as YAML that loads again as a config
// file of the same meaning. The robot is written inline (not as robot_file),
// so the output stands alone.
#pragma once

#include <string>

#include "daemon_config.hpp"

namespace softarm::daemon {

std::string effectiveConfigYaml(const DaemonConfig& config);

}  // namespace softarm::daemon
