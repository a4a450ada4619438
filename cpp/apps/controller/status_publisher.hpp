// <prefix>STATUS (loop/status_message.hpp) published on the bus.
#pragma once

#include <string>

#include "common/lcm_bus.hpp"
#include "status_message.hpp"

namespace softarm::daemon {

using apps::LcmBus;

class StatusPublisher {
 public:
  StatusPublisher(LcmBus& bus, std::string channel, int n, const CounterTable& table)
      : bus_(bus), channel_(std::move(channel)), message_(n, table) {}

  bool publish(const Controller& controller, const LoopFigures& loop, const DaemonCounters& counters) {
    return message_.encode(controller, loop, counters) && bus_.publish(channel_, message_.data(), message_.size());
  }

  const softarm::controller_status_t& message() const { return message_.message(); }

 private:
  LcmBus& bus_;
  std::string channel_;
  StatusMessage message_;
};

}  // namespace softarm::daemon
