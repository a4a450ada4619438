#include "control_loop.hpp"

#include "common/clock.hpp"

#include <poll.h>
#include <time.h>

#include <cerrno>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <utility>

namespace softarm::daemon {
namespace {

using apps::monotonicNs;
using apps::realtimeUs;

timespec toTimespec(int64_t ns) {
  return timespec{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
}

// The lock's settings for the daemon's rate: the defaults of PhaseLockParams
// (margin, jitter limits), scaled to the period where they are a share of it.
PhaseLockParams phaseLockParams(double rate) {
  PhaseLockParams p;
  p.period_ns = std::llround(1e9 / rate);
  p.max_step_ns = p.period_ns / 100;
  p.lost_after_ns = std::max<int64_t>(p.lost_after_ns, 4 * p.period_ns);
  return p;
}

}  // namespace

ControlLoop::ControlLoop(const DaemonConfig& config, ClockMode clock, LcmBus& bus, SdNotifier& notifier,
                         apps::SimLink* link)
    : config_(config),
      clock_(clock),
      bus_(bus),
      notifier_(notifier),
      link_(link),
      step_(config.controller, counters_),
      n_(step_.controller().model().n()),
      channels_(config.lcm.channel_prefix),
      table_(probe_.available()),
      inputs_(bus.get(), channels_, clock == ClockMode::kSim, config.controller.valves.monitor,
              link != nullptr, counters_, &last_now_utime_),
      commands_(bus, channels_.valve_cmd, n_, config.controller.actuation.p_bias),
      status_(bus, channels_.status, n_, table_),
      phase_lock_(phaseLockParams(config.controller.rate)),
      period_ns_(std::llround(1e9 / config.controller.rate)),
      period_us_(std::llround(1e6 / config.controller.rate)) {
  commands_.attachLink(link_);
}

int64_t ControlLoop::wallUtime(int64_t monotonic_ns) const {
  return realtime_base_us_ + (monotonic_ns - monotonic_base_ns_) / 1000;
}

void ControlLoop::run(const volatile std::sig_atomic_t* stop, const sigset_t& wait_mask,
                      const std::vector<uint8_t>& startup_message) {
  bus_.warmUp(config_.lcm.channel_prefix + "CONTROLLER_STARTUP", startup_message, 200);
  // Wall: a second subscriber on the mocap channel, for the receipt times only
  // (the frames themselves go through InputChannels as in every mode); made
  // before the allocation count starts, as every other subscription is.
  lcm_subscription_t* arrivals =
      clock_ == ClockMode::kWall
          ? lcm_subscribe(bus_.get(), channels_.mocap.c_str(), &ControlLoop::onMocapArrival, this)
          : nullptr;
  allocations_base_ = probe_.count();
  next_watchdog_ns_ = monotonicNs();
  if (clock_ == ClockMode::kWall) runWall(stop);
  else runSim(stop, wait_mask);
  if (arrivals != nullptr) lcm_unsubscribe(bus_.get(), arrivals);
}

void ControlLoop::runWall(const volatile std::sig_atomic_t* stop) {
  monotonic_base_ns_ = monotonicNs();
  realtime_base_us_ = realtimeUs();
  int64_t deadline = monotonic_base_ns_ + period_ns_;
  while (!*stop) {
    // The tick of this deadline's period: at the deadline, or — locked to the
    // mocap — as soon as a frame is received before it (waitForTick).
    int64_t wake = 0, drained = 0;
    const bool early = waitForTick(deadline, stop, &wake, &drained);
    if (*stop) break;
    if (early) {
      counters_.add(DaemonCounter::kLoopEarlyTicks);
    } else {
      timing_.add(TimingStats::kWakeLatency, wake - deadline, wake);
      drainBus();
      drained = monotonicNs();
    }
    timing_.addPart(TimingStats::kDrain, drained - wake);
    // The tick's time is its deadline on the realtime scale, early or not:
    // commands carry it (utime steps show skipped deadlines), inputs are
    // judged against it (a frame received after the deadline is a wake-up
    // latency early, far inside max_clock_skew unless the tick itself is that
    // late), the estimator predicts to it.
    tick(wallUtime(deadline), ++wall_seq_, wake, drained);
    // Both clocks read together (vDSO) convert the receipts, in lockPhase.
    const int64_t now_ns = monotonicNs();
    lockPhase(now_ns, realtimeUs(), deadline);
    // One period on, moved by the lock by at most max_step (1 % of a period):
    // consecutive deadlines are 0.99 to 1.01 periods apart, never closer.
    deadline += period_ns_ + phase_lock_.step(wake);
    const int64_t done = monotonicNs();
    if (done >= deadline) {
      // The next deadline is gone already: skip it and any later passed ones.
      const int64_t missed = (done - deadline) / period_ns_ + 1;
      deadline += missed * period_ns_;
      overruns_ += missed;
    }
  }
}

// Unlocked (the plain grid): sleeps to the deadline. Locked: waits for LCM
// until the deadline and handles what arrives as it arrives; a mocap datagram
// among it is the early tick's cue — the tick of this period happens now,
// with that frame, instead of at the deadline, and the next one waits for the
// next deadline: one tick per period, never two for one. When locked the
// frames come a margin before the deadlines, so an early tick is that margin
// early; one that came late (after the last tick: a stalled source or
// network) no longer waits a whole period. On return *wake is when the loop
// woke for the tick; for an early tick *drained is when LCM's queue was empty.
bool ControlLoop::waitForTick(int64_t deadline, const volatile std::sig_atomic_t* stop, int64_t* wake,
                              int64_t* drained) {
  if (!phase_lock_.locked()) {
    const timespec ts = toTimespec(deadline);
    int rc;
    do {
      rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    } while (rc == EINTR && !*stop);
    *wake = monotonicNs();
    return false;
  }
  for (;;) {
    const int64_t now = monotonicNs();
    if (now >= deadline || *stop) {
      *wake = now;
      return false;
    }
    pollfd p{bus_.fileno(), POLLIN, 0};
    const timespec ts = toTimespec(deadline - now);
    if (ppoll(&p, 1, &ts, nullptr) <= 0 || !(p.revents & POLLIN)) continue;  // timeout, EINTR
    const int64_t woke = monotonicNs();
    drainBus();
    if (arrivals_ > 0) {
      *wake = woke;
      *drained = monotonicNs();
      return true;
    }
  }
}

void ControlLoop::drainBus() {
  bool hit_limit = false;
  if (bus_.drain(kMaxMessagesPerTick, &hit_limit) < 0) counters_.add(DaemonCounter::kLcmErrors);
  if (hit_limit) counters_.add(DaemonCounter::kLoopDrainLimit);
}

void ControlLoop::onMocapArrival(const lcm_recv_buf_t* rbuf, const char*, void* self) {
  auto& loop = *static_cast<ControlLoop*>(self);
  if (loop.arrivals_ == kMaxArrivals) {  // more than a tick can use: keep the newest
    std::copy(loop.arrivals_us_.begin() + 1, loop.arrivals_us_.end(), loop.arrivals_us_.begin());
    --loop.arrivals_;
  }
  loop.arrivals_us_[loop.arrivals_++] = rbuf->recv_utime;
}

// The receipts of this tick's mocap datagrams to the lock, on the monotonic
// scale of the deadlines: converted by the realtime and monotonic clocks read
// together right after the tick, so a slewed or stepped realtime clock moves
// them by no more than it moved since the receipt (µs), never by what it
// drifted since the start. Every datagram counts, also one the Controller rejects: the
// lock follows when frames arrive, not what they say.
void ControlLoop::lockPhase(int64_t now_ns, int64_t now_realtime_us, int64_t deadline_ns) {
  for (size_t i = 0; i < arrivals_; ++i) {
    phase_lock_.onArrival(now_ns + (arrivals_us_[i] - now_realtime_us) * 1000, deadline_ns);
  }
  arrivals_ = 0;
  counters_.set(DaemonCounter::kLoopPhaseLocked, phase_lock_.locked() ? 1 : 0);
  counters_.set(DaemonCounter::kLoopPhaseLocks, phase_lock_.locks());
  counters_.set(DaemonCounter::kLoopPhaseUnlocks, phase_lock_.unlocks());
}

void ControlLoop::runSim(const volatile std::sig_atomic_t* stop, const sigset_t& wait_mask) {
  constexpr int64_t kMaxWaitNs = 100000000;  // look at the stop flag / watchdog at least this often
  while (!*stop) {
    int64_t wait = kMaxWaitNs;
    if (notifier_.watchdogIntervalNs() > 0) {
      wait = std::min(wait, std::max<int64_t>(0, next_watchdog_ns_ - monotonicNs()));
    }
    if (inputs_.clockPending()) onClock(inputs_.takeClock());
    if (link_ != nullptr && !commands_.linkGood()) {
      dropLink(link_->peerClosed() ? nullptr : link_->errorText().c_str());
    }
    // Negative descriptors are ignored by ppoll: the bus's when it only
    // publishes (with the link), the link's once it is gone.
    pollfd p[2] = {{bus_.fileno(), POLLIN, 0}, {link_ != nullptr ? link_->fileno() : -1, POLLIN, 0}};
    const timespec ts = toTimespec(wait);
    const int ready = ppoll(p, 2, &ts, &wait_mask);
    // One message at a time: a clock is ticked (above, next round) before
    // anything that came after it is handled. The link first: the lockstep.
    if (ready > 0 && link_ != nullptr && p[1].revents != 0) {
      takeFromLink();
    } else if (ready > 0 && (p[0].revents & POLLIN) && bus_.handleOne() < 0) {
      counters_.add(DaemonCounter::kLcmErrors);
    }
    watchdog(monotonicNs());
  }
}

void ControlLoop::takeFromLink() {
  while (!inputs_.clockPending()) {
    switch (link_->receive()) {
      case apps::SimLink::Receive::kNone: return;
      case apps::SimLink::Receive::kMessage:
        if (!inputs_.fromLink(link_->channel(), link_->data(), link_->size())) {
          counters_.add(DaemonCounter::kSimLinkErrors);
        }
        break;
      case apps::SimLink::Receive::kTruncated: counters_.add(DaemonCounter::kSimLinkErrors); break;
      case apps::SimLink::Receive::kClosed: return dropLink(nullptr);
      case apps::SimLink::Receive::kFailed: return dropLink(link_->errorText().c_str());
    }
  }
}

// The plant closed its end (its run ended, or it died; why == nullptr) or the
// link failed: no clock can come any more, as when a plant stops publishing on
// LCM. The daemon stays up, idle, until it is stopped.
void ControlLoop::dropLink(const char* why) {
  if (why != nullptr) counters_.add(DaemonCounter::kSimLinkErrors);
  std::fprintf(stderr, "softarm-controller: the sim link to the plant is closed after seq %lld (%s)\n",
               static_cast<long long>(last_seq_), why != nullptr ? why : "by the plant");
  commands_.attachLink(nullptr);
  link_ = nullptr;
}

// The lockstep's rules (SPEC 3 "Time", 4): a run starts at seq 0, utime 0;
// then only seq + 1 at utime + one period is a tick. A repeated seq is
// answered with the last command (the plant re-sends an unanswered clock); a
// stale, skipped-ahead or off-period clock is rejected and moves nothing, so
// no forged clock can desynchronise the lockstep: the real next clock is
// still the one the daemon waits for.
void ControlLoop::onClock(const InputChannels::ClockHeader& clock) {
  const auto refuse = [&](DaemonCounter c, const char* why) {
    counters_.reject(c, InputChannel::kSimClock, last_now_utime_, "sim_clock: rejected", why);
  };
  if (last_seq_ < 0) {
    if (clock.seq != 0 || clock.utime != 0) {
      return refuse(DaemonCounter::kSimClockNotStarted, "a run starts at seq 0, utime 0");
    }
  } else if (clock.seq == last_seq_) {
    counters_.add(DaemonCounter::kSimClockRepeated);
    if (!commands_.republishLast()) counters_.add(DaemonCounter::kLcmErrors);
    return;
  } else if (clock.seq < last_seq_) {
    return refuse(DaemonCounter::kSimClockStale, "seq older than the last tick");
  } else if (clock.seq != last_seq_ + 1) {
    return refuse(DaemonCounter::kSimClockSkippedAhead, "seq beyond the next tick");
  } else if (clock.utime != last_clock_utime_ + period_us_) {
    return refuse(DaemonCounter::kSimClockPeriodMismatch, "utime is not one controller period on");
  }
  counters_.add(DaemonCounter::kSimClockAccepted);
  last_seq_ = clock.seq;
  last_clock_utime_ = clock.utime;
  last_now_utime_ = clock.utime;
  if (clock.num_tasks > 0) {
    // The scenario's tasks of this tick, taken before it (SPEC 4).
    const uint64_t before = probe_.count();
    if (inputs_.decodeClock(clock_message_)) {
      for (const softarm::task_command_t& t : clock_message_.tasks) step_.handleTask(t, clock.utime);
    } else {
      refuse(DaemonCounter::kSimClockTruncated, "its tasks could not be decoded");
    }
    step_.addTaskAllocations(probe_.count() - before);
  }
  tick(clock.utime, clock.seq, clock.received_ns, clock.received_ns);
}

void ControlLoop::tick(int64_t now_utime, int64_t seq, int64_t start_ns, int64_t inputs_ns) {
  if (last_tick_start_ns_ >= 0) timing_.add(TimingStats::kPeriod, start_ns - last_tick_start_ns_, start_ns);
  last_tick_start_ns_ = start_ns;
  last_now_utime_ = now_utime;

  const ValveCommand& command = step_.tick(now_utime, inputs_, [this] { return probe_.count(); });
  const int64_t computed = monotonicNs();
  if (!commands_.publish(command, seq, step_.mocapUtime())) counters_.add(DaemonCounter::kLcmErrors);
  const int64_t end = monotonicNs();
  timing_.add(TimingStats::kCompute, end - start_ns, end);
  timing_.addPart(TimingStats::kInputs, computed - inputs_ns);
  timing_.addPart(TimingStats::kPublish, end - computed);

  if (step_.statusDue(now_utime)) publishStatus();
  watchdog(end);
}

void ControlLoop::publishStatus() {
  if (probe_.available()) {
    const uint64_t loop_total = probe_.count() - allocations_base_;
    counters_.set(DaemonCounter::kHeapAllocations, loop_total - step_.taskAllocations());
    counters_.set(DaemonCounter::kTaskHeapAllocations, step_.taskAllocations());
  }
  if (!status_.publish(step_.controller(), step_.figures(&timing_, overruns_), counters_)) {
    counters_.add(DaemonCounter::kLcmErrors);
  }
}

void ControlLoop::watchdog(int64_t now_ns) {
  const int64_t interval = notifier_.watchdogIntervalNs();
  if (interval <= 0 || now_ns < next_watchdog_ns_) return;
  notifier_.notify("WATCHDOG=1");
  next_watchdog_ns_ = now_ns + interval;
}

void ControlLoop::shutdown() {
  int64_t utime, seq;
  if (clock_ == ClockMode::kSim) {
    // The plant accepts the command for the seq it will publish next.
    utime = last_clock_utime_;
    seq = last_seq_ + 1;
  } else {
    utime = last_tick_start_ns_ >= 0 ? wallUtime(monotonicNs()) : realtimeUs();
    seq = wall_seq_ + 1;
  }
  if (!commands_.publishSafe(utime, seq, config_.controller.safety.action)) {
    counters_.add(DaemonCounter::kLcmErrors);
  }
  publishStatus();
}

}  // namespace softarm::daemon
