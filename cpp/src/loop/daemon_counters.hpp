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
  kMocapSuperseded,     // dropped unjudged: more frames in one period than the queue holds
  kContactBadFingerprint,
  kContactTruncated,
  kContactTrailingBytes,
  kContactSuperseded,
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
  kTaskResetFault,      // RESET_FAULT accepted
  kTaskResetFaultRefused,
  kSimClockAccepted,
  kSimClockBadFingerprint,
  kSimClockTruncated,
  kSimClockTrailingBytes,
  kSimClockTooManyTasks,
  kSimClockRepeated,    // same seq again: the last command re-sent, no tick
  kSimClockNotStarted,  // rejected: the first clock of a run must be seq 0
  kSimClockStale,       // rejected: seq below the last one
  kSimClockSkippedAhead,    // rejected: seq beyond the next one
  kSimClockPeriodMismatch,  // rejected: the next seq, but its utime is not one period on
  kValvesBadFingerprint,
  kValvesTruncated,
  kValvesTrailingBytes,
  kValvesBadCount,
  kValvesTooManyChambers,
  kValvesSuperseded,    // dropped unjudged: more states in one period than the queue holds
  kLoopDrainLimit,      // a tick stopped draining at the per-tick message limit
  kLoopPhaseLocked,     // wall: 1 while the deadline grid is phase-locked to the mocap (phase_lock.hpp)
  kLoopPhaseLocks,      // wall: times it locked
  kLoopPhaseUnlocks,    // wall: times it fell back to the plain grid (mocap stopped or jittered)
  kLoopEarlyTicks,      // wall, locked: ticks taken at a frame's receipt, before their deadline
  kLcmErrors,           // lcm_handle / lcm_publish failures
  kSimLinkErrors,       // sim --sim-link-fd: a frame dropped (too large, no channel, not ours), a send
                        // failure, the plant's end closed
  kHeapAllocations,     // loop thread, outside task handling (only with the allocation probe)
  kTaskHeapAllocations, // loop thread, handling tasks (only with the allocation probe)
  kCount
};

const char* counterName(DaemonCounter c);

// The daemon's input channels (the Controller's mocap, contact, task; the sim
// clock; the Controller's valves: the valve bridge's states).
enum class InputChannel { kMocap, kContact, kTask, kSimClock, kValves, kCount };
inline constexpr size_t kInputChannels = static_cast<size_t>(InputChannel::kCount);
const char* toString(InputChannel channel);  // "mocap", "contact", "task", "sim_clock", "valves"

// A rejection text kept in a buffer reserved at construction: recording one
// of up to kMaxRejectionText characters never allocates.
struct RejectionText {
  static constexpr size_t kMaxRejectionText = 255;
  RejectionText() { text.reserve(kMaxRejectionText); }
  void set(const char* what, const char* detail = nullptr);
  std::string text;
  int64_t utime = 0;  // controller time of the rejection [µs]
};

// The daemon's counts and the text of the most recent rejection, overall and
// per input channel (SPEC 3: one channel's rejections never hide another's):
// the daemon's own or, copied in by the loop, the Controller's.
class DaemonCounters {
 public:
  static constexpr size_t kMaxRejectionText = RejectionText::kMaxRejectionText;

  void add(DaemonCounter c, uint64_t k = 1) { values_[static_cast<size_t>(c)] += k; }
  uint64_t get(DaemonCounter c) const { return values_[static_cast<size_t>(c)]; }
  void set(DaemonCounter c, uint64_t v) { values_[static_cast<size_t>(c)] = v; }

  // Counts c and records "<what>" (or "<what>: <detail>") as the last
  // rejection on `channel`, at controller time `utime`.
  void reject(DaemonCounter c, InputChannel channel, int64_t utime, const char* what,
              const char* detail = nullptr);
  // Records a rejection counted elsewhere (the Controller's).
  void noteRejection(InputChannel channel, int64_t utime, const char* what);
  const std::string& lastRejection() const { return last_.text; }
  const RejectionText& lastRejection(InputChannel channel) const {
    return per_channel_[static_cast<size_t>(channel)];
  }
  // Rejections on `channel` made by the daemon (the Controller counts its own).
  uint64_t rejected(InputChannel channel) const { return rejected_[static_cast<size_t>(channel)]; }

 private:
  std::array<uint64_t, static_cast<size_t>(DaemonCounter::kCount)> values_{};
  RejectionText last_;
  std::array<RejectionText, kInputChannels> per_channel_;
  std::array<uint64_t, kInputChannels> rejected_{};
};

// The counter of a wire error on one input channel.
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
