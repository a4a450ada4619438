// The controller the daemon runs every tick: estimator → task (curvature law,
// impedance law + contact state machine, hold, direct pressures) → torque
// filter → chamber pressures, with the safety layer around it (SPEC 3).
//
// Everything is sized in the constructor; tick() allocates nothing. Task
// changes (submitTask) are operator events and may allocate (a sampled
// reference is copied); the daemon calls them between ticks.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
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
  kContactAccepted,
  kContactNonFinite,
  kContactTimeBackwards,
  kTaskAccepted,
  kTaskRejected,
  kFaults,
  kCount
};
const char* counterName(Counter c);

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
  double mocap_age = 0.0;  // [s]; +inf before the first frame
  std::array<uint64_t, static_cast<size_t>(Counter::kCount)> counters{};
};

class Controller {
 public:
  explicit Controller(const ControllerConfig& config);

  // One control period at now_utime with the inputs that arrived since the
  // last tick (nullptr: none). Returns the valve command of this tick.
  const ValveCommand& tick(int64_t now_utime, const MocapFrame* mocap,
                           const ContactReading* contact);

  // Validates and, if valid, switches task; returns nullptr when accepted or
  // the reason of the rejection (static string). The mode does not change on
  // rejection. A RESET_FAULT is resetFault().
  const char* submitTask(const Task& task, int64_t now_utime);
  const char* resetFault(int64_t now_utime);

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
  void enterFault(int64_t now, const char* reason);
  void stopTask(int64_t now, const char* reason);
  bool faultCleared() const;
  bool needsMocap() const;
  void ingestContact(const ContactReading& reading);
  void ingestMocap(const MocapFrame& frame);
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
};

}  // namespace softarm
