// Heap-allocation counting of the loop thread, for the proof that the
// steady-state loop does not allocate (softarm-controller, softarm-valves).
// The daemons replace no allocator: when one runs under the test preload
// library (libsoftarm_alloc_preload.so via LD_PRELOAD, which interposes the
// malloc family and counts per thread) the probe finds its counter through
// dlsym and the daemon publishes the counts in its status (controller:
// loop.heap_allocations, task.heap_allocations; valves: heap_allocations).
// Without the preload, available() is false and the counters are not published.
#pragma once

#include <cstdint>

namespace softarm::apps {

class AllocationProbe {
 public:
  AllocationProbe();
  bool available() const { return count_ != nullptr; }
  // Allocations made by the calling thread so far (0 without the preload).
  uint64_t count() const { return count_ ? count_() : 0; }

 private:
  using CountFunction = uint64_t (*)();
  CountFunction count_ = nullptr;
};

// The symbol the preload library exports.
inline constexpr const char* kAllocationCountSymbol = "softarm_thread_allocation_count";

}  // namespace softarm::apps
