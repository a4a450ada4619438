// The bridge's cumulative counters, published by name in every
// valve_state_t (docs/VALVES.md "Counters"); plain integers, no allocation.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace softarm::valves {

enum class Counter : size_t {
  kCommandsReceived, kCommandsApplied, kRejectedSize, kRejectedNonfinite, kRejectedRange,
  kRejectedMalformed, kIgnoredEstop, kCommandTimeouts, kEstops, kEstopResets, kCycles, kMissedCycles,
  kWriteErrors, kReadErrors, kModbusExceptions, kTimeouts, kDisconnects, kReconnects,
  kHeapAllocations,  // published only under the allocation-counting preload (tests)
  kCount
};

inline constexpr std::array<const char*, static_cast<size_t>(Counter::kCount)> kCounterNames = {
    "commands_received", "commands_applied", "rejected_size", "rejected_nonfinite", "rejected_range",
    "rejected_malformed", "ignored_estop", "command_timeouts", "estops", "estop_resets", "cycles",
    "missed_cycles", "write_errors", "read_errors", "modbus_exceptions", "timeouts", "disconnects",
    "reconnects", "heap_allocations"};

class BridgeCounters {
 public:
  void add(Counter c, int64_t by = 1) { values_[static_cast<size_t>(c)] += by; }
  void set(Counter c, int64_t v) { values_[static_cast<size_t>(c)] = v; }
  int64_t get(Counter c) const { return values_[static_cast<size_t>(c)]; }

 private:
  std::array<int64_t, static_cast<size_t>(Counter::kCount)> values_{};
};

}  // namespace softarm::valves
