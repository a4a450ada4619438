// The wall loop's phase lock to the mocap stream (issue 15, docs/TIME.md).
//
// The loop keeps its fixed period P on absolute deadlines; this unit only
// says how far to move the next deadline so that, when the mocap frames come
// every N periods (N a whole number), a deadline falls `margin` after each
// frame's arrival instead of anywhere up to a period after it.
//
// It looks at each arrival's phase modulo P. Against the unshifted grid (the
// shifts applied so far added back) that phase is constant for an integer
// ratio, drifting slowly with the source's clock (100 ppm at 250 Hz: 0.4 µs
// per frame), and spread over the period for any other ratio. So:
//   jitter   the mean |change of that phase| from one frame to the next
//            (each change clipped at kOutlierFactor × unlock_jitter, so one
//            stalled frame does not unlock), an exponential average;
//   locked   after lock_frames frames with the jitter below lock_jitter;
//            unlocked when it exceeds unlock_jitter, or no frame came for
//            lost_after (the mocap stopped): then no more shifts, the plain
//            grid where it stands;
//   steering while locked, each frame sets the shift still to do to
//            gain × (its arrival + margin − the deadline it was judged at),
//            wrapped into [−P/2, P/2); frames whose phase jumped by more
//            than unlock_jitter do not steer. step() hands out at most
//            max_step of it per tick.
// So consecutive deadlines are never closer than P − max_step nor further
// than P + max_step apart (the overrun rule of the loop still skips whole
// periods), and the lock follows a drift of up to max_step per period.
// Pure: times in, shifts out; no clock, no syscall, no allocation.
#pragma once

#include <cstdint>

namespace softarm::daemon {

struct PhaseLockParams {
  int64_t period_ns = 1000000;
  int64_t margin_ns = 40000;        // deadline after the arrival: the frame is in the queue when the tick drains
  int64_t max_step_ns = 10000;      // per tick: 1 % of the default period
  double gain = 0.25;               // share of a frame's phase error steered
  int64_t lock_jitter_ns = 30000;   // lock below this mean phase change ...
  int64_t unlock_jitter_ns = 60000; // ... unlock above this
  int lock_frames = 16;             // consecutive frames seen before a lock
  int64_t lost_after_ns = 25000000; // no frame for this long: unlocked
};

enum class PhaseLockState { kSearching, kLocked };

class PhaseLock {
 public:
  static constexpr double kJitterAverage = 1.0 / 16;  // weight of a new frame in the jitter
  static constexpr int64_t kOutlierFactor = 2;

  explicit PhaseLock(const PhaseLockParams& params);

  // A frame arrived at arrival_ns (CLOCK_MONOTONIC); grid_ns is a deadline
  // of the grid it was taken at (the tick's own deadline).
  void onArrival(int64_t arrival_ns, int64_t grid_ns);
  // Once per tick, before the next deadline is set: the shift [ns] to add to
  // it, |shift| <= max_step; now_ns for the lost timeout.
  int64_t step(int64_t now_ns);

  PhaseLockState state() const { return state_; }
  bool locked() const { return state_ == PhaseLockState::kLocked; }
  // Mean phase change per frame [ns] (the lock's measure of the source's jitter).
  double jitterNs() const { return jitter_ns_; }
  // The last frame's arrival + margin − its deadline, wrapped [ns].
  int64_t phaseErrorNs() const { return last_error_ns_; }
  uint64_t locks() const { return locks_; }
  uint64_t unlocks() const { return unlocks_; }
  const PhaseLockParams& params() const { return params_; }

 private:
  int64_t wrap(int64_t ns) const;  // into [−P/2, P/2)
  void unlock();

  PhaseLockParams params_;
  PhaseLockState state_ = PhaseLockState::kSearching;
  double jitter_ns_;
  int64_t shifted_ns_ = 0;   // every shift handed out, summed
  int64_t pending_ns_ = 0;   // the shift still to hand out
  int64_t last_phase_ns_ = 0;  // the last frame's phase against the unshifted grid
  int64_t last_arrival_ns_ = 0;
  int64_t last_error_ns_ = 0;
  int frames_ = 0;           // consecutive frames since the last loss
  uint64_t locks_ = 0, unlocks_ = 0;
};

}  // namespace softarm::daemon
