// The three clock modes of softarm-plant (SPEC 4).
//
//   sim     lockstep: for tick k publish <prefix>SIM_CLOCK(seq k, utime t_k,
//           the scenario's tasks of tick k), wait (bounded) for
//           <prefix>VALVE_CMD with seq k — and, with a recorder in the
//           lockstep, for its <prefix>RECORDER_ACK of seq k - W (W the
//           recorder window, 0: seq k itself) — apply the command,
//           integrate one period, publish the sensor messages due by t_{k+1} and
//           <prefix>PLANT_STATE(seq k+1). Until the first reply, SIM_CLOCK seq 0 is
//           re-sent every 100 ms (the controller may subscribe after the plant
//           starts; it must answer a repeated seq without ticking again).
//           Tasks (--tasks): a task at scenario time t rides in the clock of
//           tick round(t / period), stamped with that tick's utime, so it acts
//           at that tick whatever the machine's load (SPEC 4).
//           With a recorder, the run ends only once it has acknowledged the
//           last clock, so at most one tick of messages is unrecorded at exit.
//   wall    real time: integrate period by period as CLOCK_MONOTONIC reaches each
//           boundary (absolute deadlines; a late period is integrated at once, so
//           the simulation catches up instead of drifting), apply the newest valve
//           command at each boundary. utime = wall clock (µs since the epoch).
//   offline the pressure schedule alone (runOffline), written to the log / CSV.
//
// Exit codes: 0 done or stopped by SIGINT/SIGTERM, 2 configuration mismatch
// (a valve command of the wrong size), 3 lockstep timeout or LCM failure.
#pragma once

#include <csignal>
#include <cstdint>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "common/sim_link.hpp"
#include "plant_outputs.hpp"
#include "sim_lockstep.hpp"
#include "softarm/plant/plant.hpp"
#include "softarm/plant/pressure_schedule.hpp"

namespace softarm::plant_app {

// Set by the SIGINT/SIGTERM handler.
extern volatile std::sig_atomic_t g_stop;

struct ClockOptions {
  int64_t duration_ns = -1;  // < 0: until a signal
  std::string lcm_url;       // for messages
  sigset_t wait_mask;        // signal mask while waiting (SIGINT/SIGTERM unblocked)
  std::vector<ScheduledTask> tasks;  // sim: by tick, in order
  bool recorder = false;     // sim: wait for the recorder's acks
  // sim: clock k goes out once the recorder has acknowledged clock k - window:
  // at most window + 1 ticks of messages in flight to it (0: lockstep with it).
  int64_t recorder_window = 0;
  // wall: the plant's own clock runs this many parts per million fast against
  // the host's (a mocap rig's crystal): its periods, and so its frames, come
  // that much sooner; stamps stay on the host's clock, as a bridge's are.
  double clock_drift_ppm = 0.0;
  // sim: the direct link to the controller (--sim-link-fd; common/sim_link.hpp),
  // or null: the lockstep over LCM alone.
  apps::SimLink* link = nullptr;
  // sim with recorder: the acks over a link from softarm-recorder
  // (--recorder-link-fd; its --ack-link-fd) instead of from the bus, or null.
  apps::SimLink* recorder_link = nullptr;
};

// Reads a task schedule: an LCM log whose events are task_command_t, each at
// its scenario time (the event timestamp, µs since the start); tick =
// round(t / period). Throws std::runtime_error naming the file and event.
std::vector<ScheduledTask> loadTaskSchedule(const std::string& path, int64_t period_ns);

int runSimClock(plant::Plant& plant, lcm::LCM& lcm, MessageSink& out, const ClockOptions& options);
int runWallClock(plant::Plant& plant, lcm::LCM& lcm, MessageSink& out, const ClockOptions& options);
int runOfflineClock(plant::Plant& plant, const plant::PressureSchedule& schedule,
                    int64_t duration_ns, MessageSink& out);

}  // namespace softarm::plant_app
