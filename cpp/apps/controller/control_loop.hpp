// The daemon's loop around the Controller (SPEC 4, 6).
//
//   wall  CLOCK_MONOTONIC, clock_nanosleep to absolute deadlines every 1/rate.
//         A deadline that has already passed when the previous tick ends is
//         skipped (counted in `overruns`), never caught up in a burst. When
//         the mocap frames come every whole number of periods, the grid is
//         phase-locked to their arrivals (phase_lock.hpp): each deadline moves
//         by at most 1 % of a period so that one falls just after every frame;
//         otherwise, or when mocap stops or jitters, it is the plain grid. The
//         Controller's time is the deadline on the wall clock's scale: the
//         CLOCK_REALTIME µs at start plus the monotonic time since, so it
//         compares with mocap utimes (epoch µs) and never jumps.
//   sim   one tick per <prefix>SIM_CLOCK, at the clock's utime (sim time),
//         answered with <prefix>VALVE_CMD of the same seq; the tasks the clock
//         carries (a scenario's, SPEC 4) are taken just before that tick. A
//         repeated seq (the plant re-sends an unanswered clock) gets the last
//         command again without a tick; anything but seq + 1 one period on
//         (or seq 0 at utime 0 to start) is rejected, see onClock.
//
// One tick: queued tasks (decoded, checked, submitted), the queued mocap,
// contact and (controller.valves.monitor) valve-bridge inputs, Controller::tick, the command published; then, at
// status_rate on the Controller's clock, the status; and WATCHDOG=1 when due.
// Inputs are drained without blocking (wall: before the tick; sim: as they
// arrive, in order, so the inputs published before a clock are in its tick).
// After start-up the loop allocates nothing outside task handling (see
// allocation_probe.hpp for how that is checked).
#pragma once

#include <array>
#include <csignal>
#include <cstdint>
#include <string>
#include <vector>

#include "common/allocation_probe.hpp"
#include "command_publisher.hpp"
#include "common/sim_link.hpp"
#include "daemon_config.hpp"
#include "daemon_counters.hpp"
#include "input_channels.hpp"
#include "phase_lock.hpp"
#include "common/lcm_bus.hpp"
#include "common/sd_notify.hpp"
#include "controller_step.hpp"
#include "softarm/controller.hpp"
#include "status_publisher.hpp"
#include "timing_stats.hpp"

namespace softarm::daemon {

using apps::AllocationProbe;
using apps::LcmBus;
using apps::SdNotifier;

enum class ClockMode { kWall, kSim };

class ControlLoop {
 public:
  static constexpr int kMaxMessagesPerTick = 256;

  // link: sim mode's direct link to the plant (--sim-link-fd; not owned), or null.
  ControlLoop(const DaemonConfig& config, ClockMode clock, LcmBus& bus, SdNotifier& notifier,
              apps::SimLink* link = nullptr);

  // Runs until *stop is set. wait_mask: the signal mask while waiting for
  // LCM in sim mode (SIGINT/SIGTERM unblocked; they are blocked otherwise).
  // startup_message: the encoded controller_startup_t, published once first.
  void run(const volatile std::sig_atomic_t* stop, const sigset_t& wait_mask,
           const std::vector<uint8_t>& startup_message);

  // The configured safe action on <prefix>VALVE_CMD and a last status.
  void shutdown();

  uint64_t ticks() const { return step_.controller().status().tick; }
  int64_t overruns() const { return overruns_; }
  const TimingStats& timing() const { return timing_; }
  const DaemonCounters& counters() const { return counters_; }

 private:
  static constexpr size_t kMaxArrivals = 16;  // mocap receipts kept per tick for the phase lock

  void runWall(const volatile std::sig_atomic_t* stop);
  // true: an early tick (a mocap frame before the deadline, locked only).
  bool waitForTick(int64_t deadline, const volatile std::sig_atomic_t* stop, int64_t* wake, int64_t* drained);
  // Handles what LCM has queued (up to kMaxMessagesPerTick), counting errors and the limit.
  void drainBus();
  static void onMocapArrival(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  void lockPhase(int64_t now_ns, int64_t now_realtime_us, int64_t deadline_ns);
  void runSim(const volatile std::sig_atomic_t* stop, const sigset_t& wait_mask);
  void onClock(const InputChannels::ClockHeader& clock);
  // Hands the link's frames to the inputs until a clock is pending or none is left.
  void takeFromLink();
  void dropLink(const char* why);  // why: null when the plant closed its end
  // start_ns: the wake-up (wall) or the clock's receipt (sim), where compute
  // starts; inputs_ns: where the tick's own work starts (after the drain).
  void tick(int64_t now_utime, int64_t seq, int64_t start_ns, int64_t inputs_ns);
  void publishStatus();
  void watchdog(int64_t now_ns);
  int64_t wallUtime(int64_t monotonic_ns) const;

  const DaemonConfig& config_;
  ClockMode clock_;
  LcmBus& bus_;
  SdNotifier& notifier_;
  apps::SimLink* link_;
  AllocationProbe probe_;
  DaemonCounters counters_;
  ControllerStep step_;  // the Controller and what a tick does to its inputs
  int n_;
  ChannelNames channels_;
  CounterTable table_;
  InputChannels inputs_;
  CommandPublisher commands_;
  StatusPublisher status_;
  TimingStats timing_;
  PhaseLock phase_lock_;
  // Receipts (the kernel's receive time, CLOCK_REALTIME µs: lcm_recv_buf_t
  // recv_utime) of the mocap datagrams drained this tick; the newest kept.
  std::array<int64_t, kMaxArrivals> arrivals_us_{};
  size_t arrivals_ = 0;

  int64_t period_ns_;
  int64_t period_us_;
  int64_t next_watchdog_ns_ = 0;
  int64_t last_tick_start_ns_ = -1;
  int64_t overruns_ = 0;
  int64_t wall_seq_ = 0;
  int64_t last_seq_ = -1;
  int64_t last_clock_utime_ = 0;
  int64_t last_now_utime_ = 0;  // the last tick's time: rejections between ticks carry it
  // Wall clock scale: CLOCK_REALTIME [µs] at monotonic_base_ns_.
  int64_t realtime_base_us_ = 0;
  int64_t monotonic_base_ns_ = 0;
  // Allocation accounting (with the probe): thread count at loop start.
  uint64_t allocations_base_ = 0;

  softarm::sim_clock_t clock_message_;
};

}  // namespace softarm::daemon
