// <prefix>VALVE_CMD: the Controller's valve command (loop/command_message.hpp)
// published on the bus. Also the safe command of the shutdown and the re-send
// of the last command when the sim clock repeats a seq.
#pragma once

#include <cstdint>
#include <string>

#include "command_message.hpp"
#include "common/lcm_bus.hpp"

namespace softarm::daemon {

using apps::LcmBus;

class CommandPublisher {
 public:
  CommandPublisher(LcmBus& bus, std::string channel, int n, double p_bias);

  bool publish(const ValveCommand& command, int64_t seq, int64_t mocap_utime);
  bool republishLast();
  bool publishSafe(int64_t utime, int64_t seq, SafeAction action);

  const softarm::valve_command_t& last() const { return message_.message(); }

 private:
  bool send();

  LcmBus& bus_;
  std::string channel_;
  CommandMessage message_;
};

}  // namespace softarm::daemon
