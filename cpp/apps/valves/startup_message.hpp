// The bridge's start-up message on <prefix>VALVES_STARTUP
// (lcmtypes/valves_startup_t.lcm), encoded once before the loop starts.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "valves_config.hpp"

namespace softarm::valves {

std::vector<uint8_t> encodeStartupMessage(const ValvesConfig& config, const std::string& config_path);

}  // namespace softarm::valves
