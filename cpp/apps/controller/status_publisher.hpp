// <prefix>STATUS: every field of controller_status_t from the Controller's
// status, the loop's timing and the counter table. The message, its strings
// (reserved for StatusPublisher::kMaxText characters, longer texts are cut)
// and the encode buffer (sized for the largest message) are prepared at
// construction, so publish() does not allocate.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "daemon_counters.hpp"
#include "common/lcm_bus.hpp"
#include "softarm/controller.hpp"
#include "softarm/controller_status_t.hpp"
#include "timing_stats.hpp"

namespace softarm::daemon {

using apps::LcmBus;

struct LoopFigures {
  const TimingStats* timing = nullptr;
  int64_t overruns = 0;
  int64_t task_taken_id = -1, task_refused_id = -1;
  const char* task_refused_reason = "";
  uint64_t sim_clock_accepted = 0;
};

class StatusPublisher {
 public:
  static constexpr size_t kMaxText = 255;
  static constexpr int kTransitions = 16;  // the most recent ones in each status

  StatusPublisher(LcmBus& bus, std::string channel, int n, const CounterTable& table);

  bool publish(const Controller& controller, const LoopFigures& loop, const DaemonCounters& counters);

  const softarm::controller_status_t& message() const { return message_; }

 private:
  LcmBus& bus_;
  std::string channel_;
  const CounterTable& table_;
  softarm::controller_status_t message_;
  std::vector<uint8_t> buffer_;
};

}  // namespace softarm::daemon
