#include "startup_message.hpp"

#include <unistd.h>

#include <softarm/controller_startup_t.hpp>

#include "common/clock.hpp"
#include "common/process_identity.hpp"
#include "softarm/commissioning.hpp"
#include "softarm_version.hpp"

namespace softarm::daemon {

std::vector<uint8_t> encodeStartupMessage(const DaemonConfig& config, const std::string& config_path,
                                          ClockMode clock) {
  softarm::controller_startup_t m;
  m.utime = apps::realtimeUs();
  m.version = SOFTARM_VERSION;
  m.config_path = apps::absoluteConfigPath(config_path);
  m.config_hash = softarm::configHash(config_path);
  m.rate = config.controller.rate;
  m.clock_mode = clock == ClockMode::kSim ? "sim" : "wall";
  m.pid = static_cast<int32_t>(::getpid());
  m.host = apps::hostName();
  std::vector<uint8_t> bytes(static_cast<size_t>(m.getEncodedSize()));
  m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

}  // namespace softarm::daemon
