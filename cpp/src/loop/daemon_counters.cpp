#include "daemon_counters.hpp"

#include <algorithm>
#include <cstring>

namespace softarm::daemon {

const char* counterName(DaemonCounter c) {
  switch (c) {
    case DaemonCounter::kMocapBadFingerprint: return "mocap.bad_fingerprint";
    case DaemonCounter::kMocapTruncated: return "mocap.truncated";
    case DaemonCounter::kMocapTrailingBytes: return "mocap.trailing_bytes";
    case DaemonCounter::kMocapBadCount: return "mocap.bad_count";
    case DaemonCounter::kMocapTooManyBodies: return "mocap.too_many_bodies";
    case DaemonCounter::kMocapSuperseded: return "mocap.superseded";
    case DaemonCounter::kContactBadFingerprint: return "contact.bad_fingerprint";
    case DaemonCounter::kContactTruncated: return "contact.truncated";
    case DaemonCounter::kContactTrailingBytes: return "contact.trailing_bytes";
    case DaemonCounter::kContactSuperseded: return "contact.superseded";
    case DaemonCounter::kTaskBadFingerprint: return "task.bad_fingerprint";
    case DaemonCounter::kTaskTruncated: return "task.truncated";
    case DaemonCounter::kTaskTrailingBytes: return "task.trailing_bytes";
    case DaemonCounter::kTaskBadCount: return "task.bad_count";
    case DaemonCounter::kTaskTooLarge: return "task.too_large";
    case DaemonCounter::kTaskQueueFull: return "task.queue_full";
    case DaemonCounter::kTaskUnknownMode: return "task.unknown_mode";
    case DaemonCounter::kTaskUnknownReference: return "task.unknown_reference";
    case DaemonCounter::kTaskWrongSize: return "task.wrong_size";
    case DaemonCounter::kTaskNonFinite: return "task.non_finite";
    case DaemonCounter::kTaskInvalid: return "task.invalid";
    case DaemonCounter::kTaskResetFault: return "task.reset_fault";
    case DaemonCounter::kTaskResetFaultRefused: return "task.reset_fault_refused";
    case DaemonCounter::kSimClockAccepted: return "sim_clock.accepted";
    case DaemonCounter::kSimClockBadFingerprint: return "sim_clock.bad_fingerprint";
    case DaemonCounter::kSimClockTruncated: return "sim_clock.truncated";
    case DaemonCounter::kSimClockTrailingBytes: return "sim_clock.trailing_bytes";
    case DaemonCounter::kSimClockTooManyTasks: return "sim_clock.too_many_tasks";
    case DaemonCounter::kSimClockRepeated: return "sim_clock.repeated";
    case DaemonCounter::kSimClockNotStarted: return "sim_clock.not_started";
    case DaemonCounter::kSimClockStale: return "sim_clock.stale";
    case DaemonCounter::kSimClockSkippedAhead: return "sim_clock.skipped_ahead";
    case DaemonCounter::kSimClockPeriodMismatch: return "sim_clock.period_mismatch";
    case DaemonCounter::kValvesBadFingerprint: return "valves.bad_fingerprint";
    case DaemonCounter::kValvesTruncated: return "valves.truncated";
    case DaemonCounter::kValvesTrailingBytes: return "valves.trailing_bytes";
    case DaemonCounter::kValvesBadCount: return "valves.bad_count";
    case DaemonCounter::kValvesTooManyChambers: return "valves.too_many_chambers";
    case DaemonCounter::kValvesSuperseded: return "valves.superseded";
    case DaemonCounter::kLoopDrainLimit: return "loop.drain_limit";
    case DaemonCounter::kLoopPhaseLocked: return "loop.phase_locked";
    case DaemonCounter::kLoopPhaseLocks: return "loop.phase_locks";
    case DaemonCounter::kLoopPhaseUnlocks: return "loop.phase_unlocks";
    case DaemonCounter::kLoopEarlyTicks: return "loop.early_ticks";
    case DaemonCounter::kLcmErrors: return "lcm.errors";
    case DaemonCounter::kSimLinkErrors: return "sim_link.errors";
    case DaemonCounter::kHeapAllocations: return "loop.heap_allocations";
    case DaemonCounter::kTaskHeapAllocations: return "task.heap_allocations";
    case DaemonCounter::kCount: break;
  }
  return "?";
}

const char* toString(InputChannel channel) {
  switch (channel) {
    case InputChannel::kMocap: return "mocap";
    case InputChannel::kContact: return "contact";
    case InputChannel::kTask: return "task";
    case InputChannel::kSimClock: return "sim_clock";
    case InputChannel::kValves: return "valves";
    case InputChannel::kCount: break;
  }
  return "?";
}

void RejectionText::set(const char* what, const char* detail) {
  const auto append = [this](const char* part) {
    const size_t room = kMaxRejectionText - text.size();
    text.append(part, std::min(room, std::strlen(part)));
  };
  text.clear();
  append(what);
  if (detail != nullptr) {
    append(": ");
    append(detail);
  }
}

void DaemonCounters::reject(DaemonCounter c, InputChannel channel, int64_t utime, const char* what,
                            const char* detail) {
  add(c);
  ++rejected_[static_cast<size_t>(channel)];
  RejectionText& slot = per_channel_[static_cast<size_t>(channel)];
  slot.set(what, detail);
  slot.utime = utime;
  last_.set(slot.text.c_str());
  last_.utime = utime;
}

void DaemonCounters::noteRejection(InputChannel channel, int64_t utime, const char* what) {
  RejectionText& slot = per_channel_[static_cast<size_t>(channel)];
  slot.set(what);
  slot.utime = utime;
  last_.set(what);
  last_.utime = utime;
}

DaemonCounter wireCounter(InputChannel channel, WireError error) {
  using D = DaemonCounter;
  switch (channel) {
    case InputChannel::kMocap:
      switch (error) {
        case WireError::kBadFingerprint: return D::kMocapBadFingerprint;
        case WireError::kTruncated: return D::kMocapTruncated;
        case WireError::kTrailingBytes: return D::kMocapTrailingBytes;
        case WireError::kTooMany: return D::kMocapTooManyBodies;
        default: return D::kMocapBadCount;
      }
    case InputChannel::kContact:
      switch (error) {
        case WireError::kBadFingerprint: return D::kContactBadFingerprint;
        case WireError::kTrailingBytes: return D::kContactTrailingBytes;
        default: return D::kContactTruncated;
      }
    case InputChannel::kTask:
      switch (error) {
        case WireError::kBadFingerprint: return D::kTaskBadFingerprint;
        case WireError::kTruncated: return D::kTaskTruncated;
        case WireError::kTrailingBytes: return D::kTaskTrailingBytes;
        case WireError::kTooMany: return D::kTaskTooLarge;
        default: return D::kTaskBadCount;
      }
    case InputChannel::kCount:
      break;
    case InputChannel::kValves:
      switch (error) {
        case WireError::kBadFingerprint: return D::kValvesBadFingerprint;
        case WireError::kTruncated: return D::kValvesTruncated;
        case WireError::kTrailingBytes: return D::kValvesTrailingBytes;
        case WireError::kTooMany: return D::kValvesTooManyChambers;
        default: return D::kValvesBadCount;
      }
    case InputChannel::kSimClock:
      switch (error) {
        case WireError::kBadFingerprint: return D::kSimClockBadFingerprint;
        case WireError::kTrailingBytes: return D::kSimClockTrailingBytes;
        case WireError::kTooMany: return D::kSimClockTooManyTasks;
        default: return D::kSimClockTruncated;
      }
  }
  return D::kLcmErrors;
}

CounterTable::CounterTable(bool with_allocations) {
  for (int c = 0; c < static_cast<int>(Counter::kCount); ++c) {
    names_.emplace_back(softarm::counterName(static_cast<Counter>(c)));
  }
  for (int d = 0; d < static_cast<int>(DaemonCounter::kCount); ++d) {
    const auto counter = static_cast<DaemonCounter>(d);
    const bool allocation =
        counter == DaemonCounter::kHeapAllocations || counter == DaemonCounter::kTaskHeapAllocations;
    int row = -1;
    if (!allocation || with_allocations) {
      const char* name = counterName(counter);
      for (size_t i = 0; i < names_.size(); ++i) {
        if (names_[i] == name) row = static_cast<int>(i);
      }
      if (row < 0) {
        row = static_cast<int>(names_.size());
        names_.emplace_back(name);
      }
    }
    row_of_daemon_[static_cast<size_t>(d)] = row;
  }
}

void CounterTable::fill(const ControllerStatus& controller, const DaemonCounters& daemon,
                        int64_t* values) const {
  std::memset(values, 0, names_.size() * sizeof(int64_t));
  for (size_t c = 0; c < controller.counters.size(); ++c) {
    values[c] = static_cast<int64_t>(controller.counters[c]);
  }
  for (size_t d = 0; d < row_of_daemon_.size(); ++d) {
    const int row = row_of_daemon_[d];
    if (row >= 0) values[row] += static_cast<int64_t>(daemon.get(static_cast<DaemonCounter>(d)));
  }
}

}  // namespace softarm::daemon
