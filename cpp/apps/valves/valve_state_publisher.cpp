#include "valve_state_publisher.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace softarm::valves {

ValveStatePublisher::ValveStatePublisher(apps::LcmBus& bus, std::string channel, int chambers,
                                         bool with_allocations)
    : bus_(bus), channel_(std::move(channel)) {
  softarm::valve_state_t& m = message_;
  const size_t n = static_cast<size_t>(chambers);
  m.num_chambers = m.num_valves = chambers;
  m.command_seq = -1;
  m.requested.assign(n, 0.0);
  m.setpoints.assign(n, 0.0);
  m.actual.assign(n, std::nan(""));
  m.limited.assign(n, 0);
  m.status_word = -1;
  m.diagnostics.assign(n, -1);
  const size_t counters = static_cast<size_t>(Counter::kCount) - (with_allocations ? 0 : 1);
  m.num_counters = static_cast<int32_t>(counters);
  m.counter_names.assign(kCounterNames.begin(), kCounterNames.begin() + static_cast<long>(counters));
  m.counter_values.assign(counters, 0);
  m.last_error = std::string(kMaxText, 'x');
  buffer_.resize(static_cast<size_t>(m.getEncodedSize()));
  m.last_error.clear();
}

void ValveStatePublisher::setError(const char* text) {
  message_.last_error.assign(text, std::min(kMaxText, std::strlen(text)));
}

bool ValveStatePublisher::publish(const BridgeCounters& counters) {
  for (size_t i = 0; i < message_.counter_values.size(); ++i) {
    message_.counter_values[i] = counters.get(static_cast<Counter>(i));
  }
  const int size = message_.encode(buffer_.data(), 0, static_cast<int>(buffer_.size()));
  return size > 0 && bus_.publish(channel_, buffer_.data(), size);
}

}  // namespace softarm::valves
