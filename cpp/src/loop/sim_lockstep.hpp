// The plant's side of the sim-clock lockstep (SPEC 4, docs/TIME.md), apart
// from the transport: for tick k the SOFTARM_SIM_CLOCK (seq k, utime t_k, the
// scenario's tasks of tick k stamped with t_k), the valve command of seq k
// judged and applied (and logged at t_k), one period integrated, the sensor
// messages due by t_{k+1} and PLANT_STATE(seq k+1). softarm-plant --clock sim
// runs it around its LCM waits (apps/plant/plant_clock_modes.cpp); the
// in-process closed loop (closed_loop.hpp) around the daemon's ControllerStep.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "message_out.hpp"
#include "softarm/contact_sensor_t.hpp"
#include "softarm/mocap_frame_t.hpp"
#include "softarm/plant/plant.hpp"
#include "softarm/plant_state_t.hpp"
#include "softarm/sim_clock_t.hpp"
#include "softarm/task_command_t.hpp"
#include "softarm/valve_command_t.hpp"

namespace lcm {
struct ReceiveBuffer;  // lcm-cpp.hpp's: the subscription handler's signature
}

namespace softarm::plant_app {

// One task of the scenario: the tick it rides in and the message.
struct ScheduledTask {
  int64_t tick = 0;
  softarm::task_command_t message;
};

// The tick of a task at scenario time utime [µs]: round(t / period), half up
// on the integer grid (exact for every t, no float ties).
inline int64_t taskTick(int64_t utime, int64_t period_ns) { return (utime * 1000 + period_ns / 2) / period_ns; }

// Valve commands as the plant takes them: the one with the awaited seq
// (lockstep), or the newest (wall). A command of the wrong size is remembered
// (the caller reports the config mismatch); a non-finite one answers the
// lockstep but is not applied (the last command holds).
class ValveListener {
 public:
  explicit ValveListener(int n) : n_(n), pressures_(2 * n) {}

  void take(const softarm::valve_command_t& msg);
  // The LCM subscription's handler.
  void handle(const lcm::ReceiveBuffer*, const std::string&, const softarm::valve_command_t* msg) { take(*msg); }

  void expect(int64_t seq) {
    lockstep_ = true;
    expected_ = seq;
    received_ = false;
    fresh_ = false;
  }
  bool received() const { return received_; }
  // True once per new applicable command.
  bool takeFresh() {
    const bool f = fresh_;
    fresh_ = false;
    return f;
  }
  const Eigen::VectorXd& pressures() const { return pressures_; }
  const softarm::valve_command_t& message() const { return message_; }
  int wrongSize() const { return wrong_size_; }
  long ignored() const { return ignored_; }
  long nonFinite() const { return non_finite_; }

 private:
  int n_;
  Eigen::VectorXd pressures_;
  softarm::valve_command_t message_{};
  bool lockstep_ = false, received_ = false, fresh_ = false;
  int64_t expected_ = 0;
  int wrong_size_ = 0;
  long ignored_ = 0, non_finite_ = 0;
};

// Publishes the plant's outputs: sensor messages by publish time, ground truth.
class OutputPump {
 public:
  // wall_per_sim: host seconds per plant second (wall mode with a clock drift;
  // exactly 1 takes the integer path, so sim and offline stamps are exact).
  OutputPump(plant::Plant& plant, MessageOut& out, int64_t utime_base, double wall_per_sim = 1.0);

  void publishDue(int64_t up_to_ns);
  void publishState(int64_t seq);
  int64_t utime(int64_t t_ns) const { return base_ + wallNs(t_ns) / 1000; }
  // Plant time [ns] on the host's clock since the start.
  int64_t wallNs(int64_t t_ns) const {
    return wall_per_sim_ == 1.0 ? t_ns : std::llround(static_cast<double>(t_ns) * wall_per_sim_);
  }

 private:
  plant::Plant& plant_;
  MessageOut& out_;
  int64_t base_;
  double wall_per_sim_;
  plant::MocapSample sample_;
  plant::ContactSample contact_sample_;
  // Value-initialised: every field, also ones added to the types later, is defined.
  softarm::mocap_frame_t mocap_{};
  softarm::contact_sensor_t contact_{};
  softarm::plant_state_t state_{};
};

class SimLockstep {
 public:
  // tasks: by tick, in order.
  SimLockstep(plant::Plant& plant, MessageOut& out, const std::vector<ScheduledTask>& tasks);

  // The outputs at t = 0 and PLANT_STATE seq 0, before the first clock.
  void start();
  // Sends (and logs) the clock of tick k with the tasks due by then: a task
  // scheduled before the first tick (or at a tick already gone) rides in the next clock.
  const softarm::sim_clock_t& clock(int64_t k);
  // The same clock again: transport (published, not logged).
  void resendClock();
  // The answered tick's command, if the listener has a fresh one: held from
  // t_k, logged at the tick's time so the plant's log is reproducible.
  void apply(ValveListener& listener, int64_t k);
  // Integrates to t_{k+1}; the sensor messages due by then and PLANT_STATE(k+1).
  void finish(int64_t k);

 private:
  plant::Plant& plant_;
  MessageOut& out_;
  const std::vector<ScheduledTask>& tasks_;
  size_t next_task_ = 0;
  int64_t period_;
  OutputPump pump_;
  softarm::sim_clock_t clock_{};
};

}  // namespace softarm::plant_app
