// The controller the daemon runs every tick: estimator → task (curvature law,
// impedance law + contact state machine, hold, direct pressures) → torque
// filter → chamber pressures, with the safety layer around it (SPEC 3).
//
// Everything is sized in the constructor; tick() allocates nothing. Task
// changes (submitTask) are operator events and may allocate (a sampled
// reference is copied); the daemon calls them between ticks.
//
// Time (SPEC 3 "Time"). Every input is judged against the controller's own
// clock, `now` of the call that hands it over (the daemon: realtime at the
// tick in wall mode, the tick's simulated time in sim mode):
//   - stamped more than safety.max_clock_skew ahead of now: rejected (future);
//   - older than its channel's timeout (mocap_timeout, contact_timeout,
//     task_timeout): rejected (too_old);
//   - not after the channel's last accepted stamp: rejected (time_backwards).
// A rejected message never moves a channel's watermark, so no stamp can lock
// a channel out: the worst an accepted early stamp can do is hold off the
// following frames for max_clock_skew, which the config keeps below half of
// mocap_timeout. Staleness is measured from the receipt (the `now` at which
// the last frame was accepted), never from a stamp, so no stamp can make an
// age negative: stale mocap faults within mocap_timeout plus one period of the
// receipt of the last accepted frame (no frame for mocap_timeout is stale). Each channel's report keeps its last
// rejection and the stamp-to-receipt offsets of what it accepted.
//
// The valve bridge (controller.valves, monitor on; SPEC 11). Its states
// (ingestValveState) are judged like mocap (future / too old for
// valves.timeout / not after the last accepted stamp), a wrong chamber count
// or a non-finite setpoint is rejected; an actual pressure of NaN (not read
// back this cycle) is skipped — neither a deviation nor the end of one.
//   - stale: no accepted state with at least one pressure read back for
//     valves.timeout, measured from its receipt (a bridge that lost its
//     terminal is as blind as a silent one);
//   - deviation: a chamber whose |actual - setpoint| > valves.tolerance in
//     every state read back (by the bridge's stamps) for longer than
//     valves.tolerance_time.
// Either is a FAULT while a CURVATURE, IMPEDANCE or PRESSURE task runs (the
// arm is driven then; IDLE vents and HOLD holds whatever the valves do), with
// the reason naming the chamber and values; the existing FAULT path freezes
// the integrators and commands the safe action. Those tasks are refused while
// the bridge is stale — also before its first state — or a chamber deviates,
// and a fault does not clear (automatically or by RESET_FAULT) until neither
// holds.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "softarm/contact_state_machine.hpp"
#include "softarm/controller_config.hpp"
#include "softarm/curvature_controller.hpp"
#include "softarm/curvature_reference.hpp"
#include "softarm/impedance_controller.hpp"
#include "softarm/mocap_estimator.hpp"
#include "softarm/model.hpp"
#include "softarm/pressure_mapping.hpp"
#include "softarm/surface.hpp"
#include "softarm/torque_filter.hpp"

namespace softarm {

// Values match task_command_t.MODE_* of the LCM interface.
enum class TaskMode : int8_t { kIdle = 0, kCurvature = 1, kImpedance = 2, kHold = 3, kPressure = 4 };
const char* toString(TaskMode mode);

// Values match controller_status_t.STATE_*.
enum class ControllerState : int8_t {
  kIdle = 0,
  kApproaching = 1,
  kExploring = 2,
  kArrived = 3,
  kFault = 4,
  kTracking = 5,
  kHolding = 6,
  kPressure = 7,
};
const char* toString(ControllerState state);

// Values match valve_command_t.MODE_*.
enum class CommandMode : int8_t { kIdle = 0, kControl = 1, kPressure = 2, kHold = 3, kVent = 4 };

struct ContactReading {
  int64_t utime = 0;
  Eigen::Vector2d force = Eigen::Vector2d::Zero();
  bool in_contact = false;
};

struct Task {
  TaskMode mode = TaskMode::kIdle;
  // kCurvature
  std::shared_ptr<const CurvatureReference> reference;
  bool use_integral = true;
  // kImpedance: surface by name (empty: the config's default); targets
  // (has_targets false: the config's).
  std::string surface;
  bool has_targets = false;
  Eigen::Vector2d x_approach = Eigen::Vector2d::Zero();
  Eigen::Vector2d x_target = Eigen::Vector2d::Zero();
  // kPressure: 2n chamber pressures within [p_min, p_max].
  Eigen::VectorXd pressures;
  // The sender's stamp [µs] on the controller's clock, judged like every input
  // (future / too old / before the last accepted task's); kUnstamped: not
  // judged (in-process callers that hand a task over at `now`).
  static constexpr int64_t kUnstamped = INT64_MIN;
  int64_t utime = kUnstamped;
};

struct ValveCommand {
  int64_t utime = 0;
  CommandMode mode = CommandMode::kIdle;
  Eigen::VectorXd pressures;  // 2n: [a_1, b_1, a_2, b_2, ...] [kPa]
};

struct ControllerTransition {
  int64_t utime = 0;
  ControllerState from = ControllerState::kIdle, to = ControllerState::kIdle;
  const char* reason = "";  // static storage
};

// Counters of accepted and rejected inputs, by reason; names in counterName().
enum class Counter : int {
  kMocapAccepted,
  kMocapUntrackedBody,
  kMocapNonFinite,
  kMocapNonUnitQuaternion,
  kMocapTimeBackwards,
  kMocapMissingBody,
  kMocapUnknownBody,
  kMocapFuture,
  kMocapTooOld,
  kContactAccepted,
  kContactNonFinite,
  kContactTimeBackwards,
  kContactFuture,
  kContactTooOld,
  kTaskAccepted,
  kTaskRejected,
  kTaskFuture,
  kTaskTooOld,
  kTaskTimeBackwards,
  kFaults,
  kValvesAccepted,
  kValvesWrongSize,
  kValvesNonFinite,
  kValvesFuture,
  kValvesTooOld,
  kValvesTimeBackwards,
  kValvesStaleFaults,      // FAULTs for a stale bridge
  kValvesDeviationFaults,  // FAULTs for a chamber away from its setpoint
  kCount
};
const char* counterName(Counter c);

// The controller's input channels, for their reports.
enum class Input : int { kMocap, kContact, kTask, kValves, kCount };
const char* toString(Input input);  // "mocap", "contact", "task", "valves"

// What one input channel has seen (SPEC 3 "Time").
struct InputReport {
  uint64_t accepted = 0, rejected = 0;
  const char* last_rejection = "";  // static storage; "" before the first
  int64_t last_rejection_utime = 0;  // controller time of it
  // Receipt − stamp of the accepted messages [s] (0 / +inf / -inf before one).
  double offset_last = 0.0;
  double offset_min = std::numeric_limits<double>::infinity();
  double offset_max = -std::numeric_limits<double>::infinity();
  bool seen = false;             // a message was accepted
  int64_t last_stamp = 0;        // watermark: the last accepted stamp [µs]
  int64_t last_receipt = 0;      // controller time it was accepted at [µs]
};

struct ControllerStatus {
  int64_t utime = 0;
  uint64_t tick = 0;
  ControllerState state = ControllerState::kIdle;
  TaskMode task_mode = TaskMode::kIdle;
  const char* fault_reason = "";
  const char* last_rejection = "";
  Eigen::VectorXd q, dq, q_ref, dq_ref, tau, tau_filtered, integral_q;
  Eigen::Array<bool, Eigen::Dynamic, 1> saturated;
  Eigen::VectorXd pressures;
  Eigen::Vector2d x = Eigen::Vector2d::Zero(), x_d = Eigen::Vector2d::Zero();
  Eigen::Vector2d n_par = Eigen::Vector2d::Zero(), n_perp = Eigen::Vector2d::Zero();
  double integral_c = 0.0;
  bool in_contact = false;
  Eigen::Vector2d contact_force = Eigen::Vector2d::Zero();
  double mocap_age = 0.0;  // since the receipt of the last accepted frame [s]; +inf before one
  // Valve bridge (monitor on): since the receipt of the last state with a
  // read-back [s] (+inf before one), and per chamber the time its actual has
  // been beyond tolerance by the bridge's stamps [s] (0: within).
  double valve_age = std::numeric_limits<double>::infinity();
  Eigen::VectorXd valve_deviation_time;
  std::array<uint64_t, static_cast<size_t>(Counter::kCount)> counters{};
  std::array<InputReport, static_cast<size_t>(Input::kCount)> inputs{};
};

class Controller {
 public:
  explicit Controller(const ControllerConfig& config);

  // One control period at now_utime with the inputs that arrived since the
  // last tick (nullptr: none; each is handed to ingestMocap / ingestContact
  // first). Returns the valve command of this tick.
  const ValveCommand& tick(int64_t now_utime, const MocapFrame* mocap,
                           const ContactReading* contact);

  // Inputs received at now_utime (judged against it, see "Time" above), to
  // be used by the next tick; several may be handed over before one tick, in
  // the order received. True when accepted. Never allocate.
  bool ingestMocap(const MocapFrame& frame, int64_t now_utime);
  bool ingestContact(const ContactReading& reading, int64_t now_utime);
  // A SOFTARM_VALVE_STATE (valve_state_t: its utime, the setpoints the bridge
  // wrote and the actual pressures read back, 2n each, NaN actual: not read).
  // Ignored (false, not counted) with controller.valves.monitor off.
  bool ingestValveState(const Eigen::Ref<const Eigen::VectorXd>& setpoints,
                        const Eigen::Ref<const Eigen::VectorXd>& actual, int64_t utime,
                        int64_t now_utime);

  // Validates and, if valid, switches task; returns nullptr when accepted or
  // the reason of the rejection (static string). The mode does not change on
  // rejection. A RESET_FAULT is resetFault() (stamp: the message's utime,
  // judged like a task's; kUnstamped: not judged).
  const char* submitTask(const Task& task, int64_t now_utime);
  const char* resetFault(int64_t now_utime, int64_t stamp_utime = Task::kUnstamped);

  const ControllerStatus& status() const { return status_; }
  const ValveCommand& command() const { return command_; }
  ControllerState state() const { return state_; }
  const ControllerConfig& config() const { return config_; }
  const Model& model() const { return model_; }
  const MocapEstimator& estimator() const { return estimator_; }
  double period() const { return dt_; }

  // Transition log: ring buffer of the most recent, oldest first.
  size_t transitionCount() const { return log_.count(); }
  size_t transitionsKept() const { return log_.kept(); }
  const ControllerTransition& transition(size_t i_from_oldest_kept) const {
    return log_.at(i_from_oldest_kept);
  }

 private:
  void enter(int64_t now, ControllerState to, const char* reason);
  // reason: the status's fault reason; logged: the transition log's (static
  // storage; reason by default).
  void enterFault(int64_t now, const char* reason, const char* logged = nullptr);
  void stopTask(int64_t now, const char* reason);
  bool faultCleared(int64_t now) const;
  bool needsMocap() const;
  bool mocapStale() const;
  bool valvesWatched() const;      // monitor on and a task that drives the valves
  bool valvesStale(int64_t now) const;
  int deviatingChamber() const;    // beyond tolerance for longer than tolerance_time, or -1
  bool anyChamberDeviates() const; // beyond tolerance in its last read-back
  const char* valveRefusal(int64_t now) const;  // why the bridge forbids driving tasks, or nullptr
  void faultOnValves(int64_t now);
  // The stamp checks shared by every channel: nullptr, or the rejection
  // (counted and reported on `input`).
  const char* judgeStamp(Input input, int64_t stamp, int64_t now, double max_age, Counter future,
                         Counter too_old, Counter backwards, bool strictly_after);
  void reject(Input input, Counter c, const char* reason, int64_t now);
  void accept(Input input, int64_t stamp, int64_t now);
  const char* refuseTask(const char* reason, int64_t now);
  InputReport& report(Input input) { return status_.inputs[static_cast<size_t>(input)]; }
  void runLaw(int64_t now);
  void commandPressures(CommandMode mode, const Eigen::Ref<const Eigen::VectorXd>& pressures);
  void commandSafe();
  double seconds(int64_t utime) const { return 1e-6 * static_cast<double>(utime - t0_utime_); }
  void count(Counter c) { ++status_.counters[static_cast<size_t>(c)]; }
  int surfaceIndex(const std::string& name) const;

  ControllerConfig config_;
  Model model_;
  Data data_;
  double dt_;
  MocapEstimator estimator_;
  CurvatureController curvature_;
  ImpedanceController impedance_;
  std::vector<ContactStateMachine> machines_;  // one per configured surface
  TorqueFilter filter_;
  PressureMapping mapping_;

  ControllerState state_ = ControllerState::kIdle;
  TaskMode mode_ = TaskMode::kIdle;
  bool use_integral_ = true;
  CurvatureReference reference_;
  int surface_ = 0;
  int64_t task_start_utime_ = 0;
  int64_t t0_utime_ = 0;
  bool started_ = false;
  const char* fault_reason_ = "";
  bool fault_nonfinite_ = false;
  Eigen::VectorXd task_pressures_;
  Eigen::VectorXd last_safe_pressures_;
  Eigen::VectorXd vent_pressures_;
  Eigen::VectorXd zeros_n_;
  Eigen::VectorXd ddq_ref_;
  ContactReading contact_;
  bool contact_seen_ = false;
  std::array<uint64_t, static_cast<size_t>(MocapRejection::kCount)> mocap_rejected_seen_{};

  ValveCommand command_;
  ControllerStatus status_;
  TransitionLog<ControllerTransition> log_;
  int64_t mocap_timeout_us_;
  int64_t mocap_age_us_ = INT64_MAX;  // since the receipt of the last accepted frame

  // The valve bridge (controller.valves).
  int64_t valve_timeout_us_;
  int64_t valve_tolerance_time_us_;
  bool valve_read_seen_ = false;     // a state with a read-back was accepted
  int64_t valve_read_receipt_ = 0;   // controller time it was accepted at [µs]
  static constexpr int64_t kWithin = INT64_MIN;
  std::vector<int64_t> deviating_since_;  // per chamber: stamp of the first deviating read, or kWithin
  std::vector<int64_t> deviating_last_;   // stamp of the latest deviating read
  Eigen::VectorXd deviating_actual_, deviating_setpoint_;  // of the latest deviating read
  std::string valve_stale_text_;          // built once: names the timeout
  std::array<char, 192> valve_fault_text_{};  // the deviation fault's reason (no allocation)
};

}  // namespace softarm
