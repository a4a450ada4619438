// <prefix>VALVE_CMD: the Controller's valve command (loop/command_message.hpp)
// published on the bus. Also the safe command of the shutdown and the re-send
// of the last command when the sim clock repeats a seq. With a sim link
// (common/sim_link.hpp) each command goes over it first, then on the bus.
#pragma once

#include <cstdint>
#include <string>

#include "command_message.hpp"
#include "common/lcm_bus.hpp"
#include "common/sim_link.hpp"

namespace softarm::daemon {

using apps::LcmBus;

class CommandPublisher {
 public:
  CommandPublisher(LcmBus& bus, std::string channel, int n, double p_bias);

  // Sends over `link` too from now on (not owned; null: the bus only).
  void attachLink(apps::SimLink* link) { link_ = link; }
  // False once a send on the link failed (the plant's end is gone); the bus
  // still gets every command.
  bool linkGood() const { return link_good_; }

  // False if the bus refused the command.
  bool publish(const ValveCommand& command, int64_t seq, int64_t mocap_utime);
  bool republishLast();
  bool publishSafe(int64_t utime, int64_t seq, SafeAction action);

  const softarm::valve_command_t& last() const { return message_.message(); }

 private:
  bool send();

  LcmBus& bus_;
  apps::SimLink* link_ = nullptr;
  bool link_good_ = true;
  std::string channel_;
  CommandMessage message_;
};

}  // namespace softarm::daemon
