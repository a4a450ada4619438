#include "control_loop.hpp"

#include "common/clock.hpp"

#include <poll.h>
#include <time.h>

#include <cerrno>
#include <cmath>

namespace softarm::daemon {
namespace {

using apps::monotonicNs;
using apps::realtimeUs;

timespec toTimespec(int64_t ns) {
  return timespec{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
}

// The Controller's rejections (inputs it refused and tasks), whose last reason
// it keeps in status().last_rejection.
uint64_t controllerRejections(const ControllerStatus& s) {
  uint64_t total = 0;
  for (Counter c : {Counter::kMocapUntrackedBody, Counter::kMocapNonFinite,
                    Counter::kMocapNonUnitQuaternion, Counter::kMocapTimeBackwards,
                    Counter::kMocapMissingBody, Counter::kContactNonFinite,
                    Counter::kContactTimeBackwards, Counter::kTaskRejected}) {
    total += s.counters[static_cast<size_t>(c)];
  }
  return total;
}

}  // namespace

ControlLoop::ControlLoop(const DaemonConfig& config, ClockMode clock, LcmBus& bus, SdNotifier& notifier)
    : config_(config),
      clock_(clock),
      bus_(bus),
      notifier_(notifier),
      controller_(config.controller),
      n_(controller_.model().n()),
      channels_(config.lcm.channel_prefix),
      table_(probe_.available()),
      inputs_(bus.get(), channels_, clock == ClockMode::kSim, counters_),
      commands_(bus, channels_.valve_cmd, n_, config.controller.actuation.p_bias),
      status_(bus, channels_.status, n_, table_),
      period_ns_(std::llround(1e9 / config.controller.rate)),
      period_us_(std::llround(1e6 / config.controller.rate)),
      status_period_us_(std::llround(1e6 / config.controller.status_rate)) {
  // Task messages decode into vectors; reserve them for a typical arm so the
  // common tasks do not grow them (tasks may allocate, this only makes it rarer).
  task_message_.q_constant.reserve(static_cast<size_t>(n_));
  task_message_.pressures.reserve(static_cast<size_t>(2 * n_));
}

int64_t ControlLoop::wallUtime(int64_t monotonic_ns) const {
  return realtime_base_us_ + (monotonic_ns - monotonic_base_ns_) / 1000;
}

void ControlLoop::run(const volatile std::sig_atomic_t* stop, const sigset_t& wait_mask) {
  bus_.warmUp(config_.lcm.channel_prefix + "CONTROLLER_STARTUP", 200);
  allocations_base_ = probe_.count();
  next_watchdog_ns_ = monotonicNs();
  if (clock_ == ClockMode::kWall) runWall(stop);
  else runSim(stop, wait_mask);
}

void ControlLoop::runWall(const volatile std::sig_atomic_t* stop) {
  monotonic_base_ns_ = monotonicNs();
  realtime_base_us_ = realtimeUs();
  int64_t deadline = monotonic_base_ns_ + period_ns_;
  while (!*stop) {
    const timespec ts = toTimespec(deadline);
    int rc;
    do {
      rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    } while (rc == EINTR && !*stop);
    if (*stop) break;
    const int64_t wake = monotonicNs();
    timing_.add(TimingStats::kWakeLatency, wake - deadline, wake);
    bool hit_limit = false;
    if (bus_.drain(kMaxMessagesPerTick, &hit_limit) < 0) counters_.add(DaemonCounter::kLcmErrors);
    if (hit_limit) counters_.add(DaemonCounter::kLoopDrainLimit);
    tick(wallUtime(deadline), ++wall_seq_, wake);
    deadline += period_ns_;
    const int64_t done = monotonicNs();
    if (done >= deadline) {
      // The next deadline is gone already: skip it and any later passed ones.
      const int64_t missed = (done - deadline) / period_ns_ + 1;
      deadline += missed * period_ns_;
      overruns_ += missed;
    }
  }
}

void ControlLoop::runSim(const volatile std::sig_atomic_t* stop, const sigset_t& wait_mask) {
  constexpr int64_t kMaxWaitNs = 100000000;  // look at the stop flag / watchdog at least this often
  while (!*stop) {
    int64_t wait = kMaxWaitNs;
    if (notifier_.watchdogIntervalNs() > 0) {
      wait = std::min(wait, std::max<int64_t>(0, next_watchdog_ns_ - monotonicNs()));
    }
    if (inputs_.clockPending()) {
      int64_t received = 0;
      const softarm::sim_clock_t& clock = inputs_.takeClock(&received);
      onClock(clock, received);
    }
    pollfd p{bus_.fileno(), POLLIN, 0};
    const timespec ts = toTimespec(wait);
    const int ready = ppoll(&p, 1, &ts, &wait_mask);
    // One message at a time: a clock is ticked (above, next round) before
    // anything that came after it is handled.
    if (ready > 0 && (p.revents & POLLIN) && bus_.handleOne() < 0) {
      counters_.add(DaemonCounter::kLcmErrors);
    }
    watchdog(monotonicNs());
  }
}

void ControlLoop::onClock(const softarm::sim_clock_t& clock, int64_t received_ns) {
  if (last_seq_ >= 0) {
    if (clock.seq == last_seq_) {
      counters_.add(DaemonCounter::kSimClockRepeated);
      if (!commands_.republishLast()) counters_.add(DaemonCounter::kLcmErrors);
      return;
    }
    if (clock.seq < last_seq_) {
      counters_.reject(DaemonCounter::kSimClockStale, "sim_clock: seq older than the last tick");
      return;
    }
    if (clock.utime <= last_clock_utime_) {
      counters_.reject(DaemonCounter::kSimClockTimeBackwards, "sim_clock: utime not after the last tick");
      return;
    }
    if (clock.seq != last_seq_ + 1) counters_.add(DaemonCounter::kSimClockGap);
    if (clock.utime - last_clock_utime_ != period_us_) {
      counters_.add(DaemonCounter::kSimClockPeriodMismatch);
    }
  }
  counters_.add(DaemonCounter::kSimClockAccepted);
  last_seq_ = clock.seq;
  last_clock_utime_ = clock.utime;
  tick(clock.utime, clock.seq, received_ns);
}

void ControlLoop::tick(int64_t now_utime, int64_t seq, int64_t start_ns) {
  if (last_tick_start_ns_ >= 0) timing_.add(TimingStats::kPeriod, start_ns - last_tick_start_ns_, start_ns);
  last_tick_start_ns_ = start_ns;
  last_now_utime_ = now_utime;

  const uint64_t before_tasks = probe_.count();
  handleTasks(now_utime);
  task_allocations_ += probe_.count() - before_tasks;

  const MocapFrame* mocap = inputs_.takeMocap();
  const ContactReading* contact = inputs_.takeContact();
  const ValveCommand& command = controller_.tick(now_utime, mocap, contact);
  const int64_t mocap_utime = controller_.estimator().initialized() ? controller_.estimator().lastFrameUtime() : 0;
  if (!commands_.publish(command, seq, mocap_utime)) counters_.add(DaemonCounter::kLcmErrors);
  const int64_t end = monotonicNs();
  timing_.add(TimingStats::kCompute, end - start_ns, end);

  noteControllerRejections();
  if (!status_started_ || now_utime >= next_status_utime_) {
    publishStatus();
    next_status_utime_ = status_started_ ? next_status_utime_ + status_period_us_ : now_utime + status_period_us_;
    if (next_status_utime_ <= now_utime) next_status_utime_ = now_utime + status_period_us_;
    status_started_ = true;
  }
  watchdog(end);
}

void ControlLoop::handleTasks(int64_t now_utime) {
  while (inputs_.takeTask(task_message_)) {
    if (task_message_.utime < last_task_utime_) {
      counters_.reject(DaemonCounter::kTaskTimeBackwards, "task: utime before the last accepted task's");
      continue;
    }
    if (!convertTask(task_message_, n_, request_, rejection_)) {
      counters_.reject(rejection_.counter, rejection_.reason.c_str());
      continue;
    }
    if (request_.reset_fault) {
      if (const char* refused = controller_.resetFault(now_utime)) {
        counters_.reject(DaemonCounter::kTaskResetFaultRefused, "task: RESET_FAULT refused", refused);
        continue;
      }
      counters_.add(DaemonCounter::kTaskResetFault);
    } else if (controller_.submitTask(request_.task, now_utime) != nullptr) {
      continue;  // counted and reasoned by the Controller (noteControllerRejections)
    }
    last_task_utime_ = task_message_.utime;
  }
  noteControllerRejections();
}

void ControlLoop::noteControllerRejections() {
  const uint64_t total = controllerRejections(controller_.status());
  if (total != controller_rejections_seen_) {
    controller_rejections_seen_ = total;
    counters_.noteRejection(controller_.status().last_rejection);
  }
}

void ControlLoop::publishStatus() {
  if (probe_.available()) {
    const uint64_t loop_total = probe_.count() - allocations_base_;
    counters_.set(DaemonCounter::kHeapAllocations, loop_total - task_allocations_);
    counters_.set(DaemonCounter::kTaskHeapAllocations, task_allocations_);
  }
  LoopFigures figures;
  figures.timing = &timing_;
  figures.overruns = overruns_;
  if (!status_.publish(controller_, figures, counters_)) counters_.add(DaemonCounter::kLcmErrors);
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
