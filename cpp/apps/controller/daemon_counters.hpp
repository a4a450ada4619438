// The daemon's own counters (inputs rejected before they reach the
// Controller, sim-clock handling, loop events), and the one table of
// counter names and values published in controller_status_t: the
// Controller's counters first, then the daemon's. A daemon counter that
// shares its name with one of the Controller's (mocap.time_backwards: a frame
// older than the one already waiting in this tick) is added into that row, so
// every (channel, reason) appears once.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "softarm/controller.hpp"
#include "wire_format.hpp"

namespace softarm::daemon {

enum class DaemonCounter : int {
  kMocapBadFingerprint,
  kMocapTruncated,
  kMocapTrailingBytes,
  kMocapBadCount,
  kMocapTooManyBodies,
  kMocapSuperseded,     // accepted on the wire but replaced by a newer frame before the tick
  kMocapOutOfOrder,     // "mocap.time_backwards": older than the frame already waiting
  kContactBadFingerprint,
  kContactTruncated,
  kContactTrailingBytes,
  kContactSuperseded,
  kContactOutOfOrder,   // "contact.time_backwards"
  kTaskBadFingerprint,
  kTaskTruncated,
  kTaskTrailingBytes,
  kTaskBadCount,
  kTaskTooLarge,        // bigger than the daemon's task buffer
  kTaskQueueFull,       // more tasks in one period than the queue holds
  kTaskUnknownMode,
  kTaskUnknownReference,
  kTaskWrongSize,       // num_* inconsistent with the arm's n
  kTaskNonFinite,
  kTaskInvalid,         // the reference could not be built (e.g. sample times not increasing)
  kTaskTimeBackwards,
  kTaskResetFault,      // RESET_FAULT accepted
  kTaskResetFaultRefused,
  kSimClockAccepted,
  kSimClockBadFingerprint,
  kSimClockTruncated,
  kSimClockTrailingBytes,
  kSimClockRepeated,    // same seq again: the last command re-sent, no tick
  kSimClockStale,       // seq below the last one
  kSimClockTimeBackwards,
  kSimClockGap,         // seq skipped ahead
  kSimClockPeriodMismatch,  // utime step differs from 1/rate
  kLoopDrainLimit,      // a tick stopped draining at the per-tick message limit
  kLcmErrors,           // lcm_handle / lcm_publish failures
  kHeapAllocations,     // loop thread, outside task handling (only with the allocation probe)
  kTaskHeapAllocations, // loop thread, handling tasks (only with the allocation probe)
  kCount
};

const char* counterName(DaemonCounter c);

// The daemon's counts and the text of the most recent rejection (the daemon's
// or, copied in by the loop, the Controller's). The text lives in a buffer
// reserved at construction: recording a rejection of up to kMaxRejectionText
// characters never allocates.
class DaemonCounters {
 public:
  static constexpr size_t kMaxRejectionText = 255;

  DaemonCounters() { last_rejection_.reserve(kMaxRejectionText); }

  void add(DaemonCounter c, uint64_t k = 1) { values_[static_cast<size_t>(c)] += k; }
  uint64_t get(DaemonCounter c) const { return values_[static_cast<size_t>(c)]; }
  void set(DaemonCounter c, uint64_t v) { values_[static_cast<size_t>(c)] = v; }

  // Counts c and records "<what>" (or "<what>: <detail>") as the last rejection.
  void reject(DaemonCounter c, const char* what, const char* detail = nullptr);
  // Records a rejection counted elsewhere (the Controller's).
  void noteRejection(const char* what);
  const std::string& lastRejection() const { return last_rejection_; }

 private:
  void append(const char* text);

  std::array<uint64_t, static_cast<size_t>(DaemonCounter::kCount)> values_{};
  std::string last_rejection_;
};

// The counter of a wire error on one input channel.
enum class InputChannel { kMocap, kContact, kTask, kSimClock };
DaemonCounter wireCounter(InputChannel channel, WireError error);

// Names and values of the published table; built once at start-up.
class CounterTable {
 public:
  // with_allocations: include the two allocation counters (allocation probe present).
  explicit CounterTable(bool with_allocations);

  const std::vector<std::string>& names() const { return names_; }
  // values[i] for names()[i]; `values` has names().size() entries. Never allocates.
  void fill(const ControllerStatus& controller, const DaemonCounters& daemon, int64_t* values) const;

 private:
  std::vector<std::string> names_;
  std::array<int, static_cast<size_t>(DaemonCounter::kCount)> row_of_daemon_{};  // -1: not shown
};

}  // namespace softarm::daemon
