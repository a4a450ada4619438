// <prefix>VALVE_CMD: the Controller's valve command as valve_command_t,
// encoded into a buffer sized at construction (2n chambers) and published.
// Also the safe command of the shutdown (the configured safe action) and the
// re-send of the last command when the sim clock repeats a seq.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/lcm_bus.hpp"
#include "softarm/controller.hpp"
#include "softarm/valve_command_t.hpp"

namespace softarm::daemon {

using apps::LcmBus;

class CommandPublisher {
 public:
  // The last command starts as p_bias on every chamber (what IDLE commands).
  CommandPublisher(LcmBus& bus, std::string channel, int n, double p_bias);

  // mocap_utime: utime of the newest mocap frame behind the estimate (0: none).
  bool publish(const ValveCommand& command, int64_t seq, int64_t mocap_utime);
  bool republishLast();
  // HOLD: the last command's pressures held; VENT: p_bias on every chamber.
  bool publishSafe(int64_t utime, int64_t seq, SafeAction action);

  const softarm::valve_command_t& last() const { return message_; }

 private:
  bool send();

  LcmBus& bus_;
  std::string channel_;
  double p_bias_;
  softarm::valve_command_t message_;
  std::vector<uint8_t> buffer_;
};

}  // namespace softarm::daemon
