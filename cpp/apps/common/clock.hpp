// The two clocks both daemons read: CLOCK_MONOTONIC for deadlines and
// timeouts, CLOCK_REALTIME for wall-mode message stamps.
#pragma once

#include <time.h>

#include <cstdint>

namespace softarm::apps {

inline int64_t monotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

inline int64_t realtimeUs() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

}  // namespace softarm::apps
