// Optional real-time set-up of the daemon: SCHED_FIFO at a given priority
// (--rt-priority N; every thread of the process, LCM's receive thread too) and locked memory (--lock-memory: mlockall of current and
// future pages, then the stack the loop will use touched once so it is
// resident). Where the process is not permitted (no CAP_SYS_NICE /
// RLIMIT_RTPRIO, RLIMIT_MEMLOCK too small) each step prints one warning on
// stderr and the daemon carries on without it.
#pragma once

#include <optional>

namespace softarm::daemon {

struct RealtimeResult {
  bool fifo = false;    // SCHED_FIFO in effect
  bool locked = false;  // mlockall in effect
};

RealtimeResult applyRealtime(std::optional<int> fifo_priority, bool lock_memory);

}  // namespace softarm::daemon
