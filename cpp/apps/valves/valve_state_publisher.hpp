// SOFTARM_VALVE_STATE: one valve_state_t per cycle (SPEC 11). The message and
// its encode buffer are sized once for the configured chambers, every text
// at its limit; a cycle only fills in numbers and a bounded error text, so
// publishing does not allocate.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bridge_counters.hpp"
#include "common/lcm_bus.hpp"
#include "softarm/valve_state_t.hpp"

namespace softarm::valves {

class ValveStatePublisher {
 public:
  static constexpr size_t kMaxText = 200;

  // with_allocations: publish the heap_allocations counter too.
  ValveStatePublisher(apps::LcmBus& bus, std::string channel, int chambers, bool with_allocations);

  softarm::valve_state_t& message() { return message_; }
  void setError(const char* text);
  bool publish(const BridgeCounters& counters);

 private:
  apps::LcmBus& bus_;
  std::string channel_;
  softarm::valve_state_t message_;
  std::vector<uint8_t> buffer_;
};

}  // namespace softarm::valves
