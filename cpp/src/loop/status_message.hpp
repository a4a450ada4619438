// <prefix>STATUS: every field of controller_status_t from the Controller's
// status, the loop's timing and the counter table, encoded. The message, its
// strings (reserved for StatusMessage::kMaxText characters, longer texts are
// cut) and the encode buffer (sized for the largest message) are prepared at
// construction, so encode() does not allocate. The daemon's StatusPublisher
// sends it on LCM; the in-process closed loop logs it.
#pragma once

#include <cstdint>
#include <vector>

#include "daemon_counters.hpp"
#include "softarm/controller.hpp"
#include "softarm/controller_status_t.hpp"
#include "timing_stats.hpp"

namespace softarm::daemon {

struct LoopFigures {
  const TimingStats* timing = nullptr;
  int64_t overruns = 0;
  int64_t task_taken_id = -1, task_refused_id = -1;
  const char* task_refused_reason = "";
  uint64_t sim_clock_accepted = 0;
};

class StatusMessage {
 public:
  static constexpr size_t kMaxText = 255;
  static constexpr int kTransitions = 16;  // the most recent ones in each status

  StatusMessage(int n, const CounterTable& table);

  // Fills and encodes the message; false if it cannot be encoded.
  bool encode(const Controller& controller, const LoopFigures& loop, const DaemonCounters& counters);
  const uint8_t* data() const { return buffer_.data(); }
  int size() const { return size_; }

  const softarm::controller_status_t& message() const { return message_; }

 private:
  const CounterTable& table_;
  softarm::controller_status_t message_;
  std::vector<uint8_t> buffer_;
  int size_ = 0;
};

}  // namespace softarm::daemon
