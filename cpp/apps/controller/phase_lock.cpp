#include "phase_lock.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace softarm::daemon {

PhaseLock::PhaseLock(const PhaseLockParams& params)
    : params_(params),
      // What phases spread evenly over the period give: a fresh lock starts
      // from "no evidence of a phase", not from "perfectly steady".
      jitter_ns_(static_cast<double>(params.period_ns) / 4) {}

int64_t PhaseLock::wrap(int64_t ns) const {
  const int64_t p = params_.period_ns;
  int64_t r = ns % p;
  if (r < 0) r += p;
  return r >= p / 2 ? r - p : r;
}

void PhaseLock::unlock() {
  if (state_ == PhaseLockState::kLocked) ++unlocks_;
  state_ = PhaseLockState::kSearching;
  pending_ns_ = 0;  // the plain grid from here: no half-done shift either
}

void PhaseLock::onArrival(int64_t arrival_ns, int64_t grid_ns) {
  const int64_t error = wrap(arrival_ns + params_.margin_ns - grid_ns);
  // Shifting the grid later by s lowers the error by s: error + shifted is the
  // phase against the grid as it was at the start, which only the source moves.
  const int64_t phase = wrap(error + shifted_ns_);
  int64_t change = 0;
  if (frames_ > 0) {
    change = std::llabs(wrap(phase - last_phase_ns_));
    const int64_t clipped = std::min(change, kOutlierFactor * params_.unlock_jitter_ns);
    jitter_ns_ += kJitterAverage * (static_cast<double>(clipped) - jitter_ns_);
  }
  ++frames_;
  last_phase_ns_ = phase;
  last_arrival_ns_ = arrival_ns;
  last_error_ns_ = error;

  if (state_ == PhaseLockState::kSearching) {
    if (frames_ >= params_.lock_frames && jitter_ns_ < static_cast<double>(params_.lock_jitter_ns)) {
      state_ = PhaseLockState::kLocked;
      ++locks_;
    }
  } else if (jitter_ns_ > static_cast<double>(params_.unlock_jitter_ns)) {
    unlock();
  }
  // A frame whose phase jumped (a stall on the way) says nothing about the
  // grid: steer on the steady ones only. The newest error already contains
  // every shift handed out, so it replaces what was still pending.
  if (locked() && change <= params_.unlock_jitter_ns) {
    pending_ns_ = std::llround(params_.gain * static_cast<double>(error));
  }
}

int64_t PhaseLock::step(int64_t now_ns) {
  if (frames_ > 0 && now_ns - last_arrival_ns_ > params_.lost_after_ns) {
    // The stream stopped: what it said about the phase is stale.
    unlock();
    frames_ = 0;
    jitter_ns_ = static_cast<double>(params_.period_ns) / 4;
  }
  if (!locked()) return 0;
  const int64_t shift = std::clamp(pending_ns_, -params_.max_step_ns, params_.max_step_ns);
  pending_ns_ -= shift;
  shifted_ns_ += shift;
  return shift;
}

}  // namespace softarm::daemon
