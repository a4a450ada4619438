#include "startup_message.hpp"

#include <unistd.h>

#include <softarm/valves_startup_t.hpp>

#include "common/clock.hpp"
#include "common/process_identity.hpp"
#include "softarm_version.hpp"

namespace softarm::valves {

std::vector<uint8_t> encodeStartupMessage(const ValvesConfig& config, const std::string& config_path) {
  softarm::valves_startup_t m;
  m.utime = apps::realtimeUs();
  m.version = SOFTARM_VERSION;
  m.config_path = apps::absoluteConfigPath(config_path);
  m.profile = toString(config.terminal.profile);
  m.terminal = config.terminal.host + ":" + std::to_string(config.terminal.port);
  m.unit_id = config.terminal.unit_id;
  m.rate = config.terminal.rate;
  m.num_chambers = config.chambers();
  m.pid = static_cast<int32_t>(::getpid());
  m.host = apps::hostName();
  std::vector<uint8_t> bytes(static_cast<size_t>(m.getEncodedSize()));
  m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

}  // namespace softarm::valves
