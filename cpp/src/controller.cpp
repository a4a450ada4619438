#include "softarm/controller.hpp"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <limits>

#include "softarm/commissioning.hpp"
#include "softarm/kinematics.hpp"

namespace softarm {

const char* toString(TaskMode mode) {
  switch (mode) {
    case TaskMode::kIdle: return "IDLE";
    case TaskMode::kCurvature: return "CURVATURE";
    case TaskMode::kImpedance: return "IMPEDANCE";
    case TaskMode::kHold: return "HOLD";
    case TaskMode::kPressure: return "PRESSURE";
  }
  return "?";
}

const char* toString(ControllerState state) {
  switch (state) {
    case ControllerState::kIdle: return "IDLE";
    case ControllerState::kApproaching: return "APPROACHING";
    case ControllerState::kExploring: return "EXPLORING";
    case ControllerState::kArrived: return "ARRIVED";
    case ControllerState::kFault: return "FAULT";
    case ControllerState::kTracking: return "TRACKING";
    case ControllerState::kHolding: return "HOLDING";
    case ControllerState::kPressure: return "PRESSURE";
  }
  return "?";
}

const char* counterName(Counter c) {
  switch (c) {
    case Counter::kMocapAccepted: return "mocap.accepted";
    case Counter::kMocapUntrackedBody: return "mocap.untracked_body";
    case Counter::kMocapNonFinite: return "mocap.non_finite";
    case Counter::kMocapNonUnitQuaternion: return "mocap.non_unit_quaternion";
    case Counter::kMocapTimeBackwards: return "mocap.time_backwards";
    case Counter::kMocapMissingBody: return "mocap.missing_body";
    case Counter::kMocapUnknownBody: return "mocap.unknown_body";
    case Counter::kMocapFuture: return "mocap.future";
    case Counter::kMocapTooOld: return "mocap.too_old";
    case Counter::kContactAccepted: return "contact.accepted";
    case Counter::kContactNonFinite: return "contact.non_finite";
    case Counter::kContactTimeBackwards: return "contact.time_backwards";
    case Counter::kContactFuture: return "contact.future";
    case Counter::kContactTooOld: return "contact.too_old";
    case Counter::kTaskAccepted: return "task.accepted";
    case Counter::kTaskRejected: return "task.rejected";
    case Counter::kTaskFuture: return "task.future";
    case Counter::kTaskTooOld: return "task.too_old";
    case Counter::kTaskTimeBackwards: return "task.time_backwards";
    case Counter::kFaults: return "faults";
    case Counter::kValvesAccepted: return "valves.accepted";
    case Counter::kValvesWrongSize: return "valves.wrong_size";
    case Counter::kValvesNonFinite: return "valves.non_finite";
    case Counter::kValvesFuture: return "valves.future";
    case Counter::kValvesTooOld: return "valves.too_old";
    case Counter::kValvesTimeBackwards: return "valves.time_backwards";
    case Counter::kValvesStaleFaults: return "valves.stale_faults";
    case Counter::kValvesDeviationFaults: return "valves.deviation_faults";
    case Counter::kCount: break;
  }
  return "?";
}

const char* toString(Input input) {
  switch (input) {
    case Input::kMocap: return "mocap";
    case Input::kContact: return "contact";
    case Input::kTask: return "task";
    case Input::kValves: return "valves";
    case Input::kCount: break;
  }
  return "?";
}

namespace {

ControllerState fromContact(ContactState s) {
  switch (s) {
    case ContactState::kIdle: return ControllerState::kIdle;
    case ContactState::kApproaching: return ControllerState::kApproaching;
    case ContactState::kExploring: return ControllerState::kExploring;
    case ContactState::kArrived: return ControllerState::kArrived;
    case ContactState::kFault: return ControllerState::kFault;
  }
  return ControllerState::kFault;
}

Counter mocapCounter(MocapRejection r) {
  switch (r) {
    case MocapRejection::kUntrackedBody: return Counter::kMocapUntrackedBody;
    case MocapRejection::kNonFinite: return Counter::kMocapNonFinite;
    case MocapRejection::kNonUnitQuaternion: return Counter::kMocapNonUnitQuaternion;
    case MocapRejection::kTimeBackwards: return Counter::kMocapTimeBackwards;
    case MocapRejection::kMissingBody: return Counter::kMocapMissingBody;
    case MocapRejection::kUnknownBody: return Counter::kMocapUnknownBody;
    case MocapRejection::kCount: break;
  }
  return Counter::kMocapNonFinite;
}

constexpr size_t kTransitionLog = 64;

int64_t toMicroseconds(double seconds) { return static_cast<int64_t>(std::llround(seconds * 1e6)); }

// Rejection texts, per channel and reason (static storage, as the status keeps pointers).
struct StampReasons {
  const char* future;
  const char* too_old;
  const char* backwards;
};
constexpr StampReasons kStampReasons[] = {
    {"mocap: frame stamped ahead of the controller's clock by more than max_clock_skew",
     "mocap: frame older than mocap_timeout", "mocap: frame not after the last accepted one"},
    {"contact: reading stamped ahead of the controller's clock by more than max_clock_skew",
     "contact: reading older than contact_timeout", "contact: reading before the last accepted one"},
    {"task: stamped ahead of the controller's clock by more than max_clock_skew",
     "task: older than task_timeout", "task: stamped before the last accepted task"},
    {"valves: state stamped ahead of the controller's clock by more than max_clock_skew",
     "valves: state older than valves.timeout", "valves: state not after the last accepted one"},
};
static_assert(sizeof(kStampReasons) / sizeof(kStampReasons[0]) == static_cast<size_t>(Input::kCount),
              "one set of stamp reasons per input");

// Logged in the transition log for a deviation fault (the status's reason
// carries the chamber and values, in a buffer the next such fault reuses).
constexpr const char* kValveDeviationLogged = "valve pressure away from its setpoint";

}  // namespace

Controller::Controller(const ControllerConfig& config)
    : config_(config),
      model_(config.robot.model),
      data_(model_),
      dt_(1.0 / config.rate),
      estimator_(model_.n(), config.estimator),
      curvature_(model_.n(), config.curvature),
      impedance_(model_.n(), config.impedance),
      filter_(config.filter.omega_n, config.filter.zeta, 1.0 / config.rate),
      mapping_(config.actuation, 1.0 / config.rate),
      reference_(CurvatureReference::constant(Eigen::VectorXd::Zero(model_.n()))),
      log_(kTransitionLog),
      mocap_timeout_us_(toMicroseconds(config.safety.mocap_timeout)),
      valve_timeout_us_(toMicroseconds(config.valves.timeout)),
      valve_tolerance_time_us_(toMicroseconds(config.valves.tolerance_time)) {
  const int n = model_.n();
  deviating_since_.assign(static_cast<size_t>(2 * n), kWithin);
  deviating_last_.assign(static_cast<size_t>(2 * n), 0);
  deviating_actual_ = deviating_setpoint_ = Eigen::VectorXd::Zero(2 * n);
  status_.valve_deviation_time = Eigen::VectorXd::Zero(2 * n);
  char text[160];
  std::snprintf(text, sizeof text,
                "valve bridge stale: no valve state with pressures read back for %.3f s "
                "(controller.valves.timeout)",
                config.valves.timeout);
  valve_stale_text_ = text;
  machines_.reserve(config.surfaces.size());
  for (const NamedSurface& s : config.surfaces) machines_.emplace_back(config.contact, s.surface);
  vent_pressures_ = Eigen::VectorXd::Constant(2 * n, config.actuation.p_bias);
  last_safe_pressures_ = vent_pressures_;
  task_pressures_ = vent_pressures_;
  zeros_n_ = Eigen::VectorXd::Zero(n);
  ddq_ref_ = zeros_n_;
  mapping_.reset(vent_pressures_);
  filter_.reset(zeros_n_);
  command_.pressures = vent_pressures_;
  command_.mode = CommandMode::kIdle;
  status_.q = status_.dq = status_.q_ref = status_.dq_ref = status_.tau = status_.tau_filtered =
      status_.integral_q = zeros_n_;
  status_.saturated = Eigen::Array<bool, Eigen::Dynamic, 1>::Constant(n, false);
  status_.pressures = vent_pressures_;
  status_.mocap_age = std::numeric_limits<double>::infinity();
}

void Controller::enter(int64_t now, ControllerState to, const char* reason) {
  if (to == state_) return;
  log_.record(ControllerTransition{now, state_, to, reason});
  state_ = to;
}

void Controller::enterFault(int64_t now, const char* reason, const char* logged) {
  if (state_ == ControllerState::kFault) return;
  if (logged == nullptr) logged = reason;
  fault_reason_ = reason;
  count(Counter::kFaults);
  if (mode_ == TaskMode::kImpedance) machines_[static_cast<size_t>(surface_)].fault(seconds(now), logged);
  enter(now, ControllerState::kFault, logged);
}

// The tasks that drive the valves: a valve that does not do what it is told
// makes them wrong. IDLE vents and HOLD holds whatever the valves do.
bool Controller::valvesWatched() const {
  return config_.valves.monitor && (mode_ == TaskMode::kCurvature || mode_ == TaskMode::kImpedance ||
                                    mode_ == TaskMode::kPressure);
}

// From the receipt of the last state with a read-back (integer µs: exact), so
// no stamp can make the bridge look fresh.
bool Controller::valvesStale(int64_t now) const {
  return !valve_read_seen_ || now - valve_read_receipt_ >= valve_timeout_us_;
}

int Controller::deviatingChamber() const {
  for (size_t j = 0; j < deviating_since_.size(); ++j) {
    if (deviating_since_[j] != kWithin && deviating_last_[j] - deviating_since_[j] > valve_tolerance_time_us_) {
      return static_cast<int>(j);
    }
  }
  return -1;
}

bool Controller::anyChamberDeviates() const {
  for (int64_t since : deviating_since_) {
    if (since != kWithin) return true;
  }
  return false;
}

const char* Controller::valveRefusal(int64_t now) const {
  if (!config_.valves.monitor) return nullptr;
  if (!valve_read_seen_) {
    return "valves: no valve state with pressures read back from the bridge yet (controller.valves.monitor)";
  }
  if (valvesStale(now)) return "valves: valve bridge stale";
  if (anyChamberDeviates()) return "valves: a chamber's pressure is away from its setpoint";
  return nullptr;
}

const char* Controller::commissioningRefusal() {
  if (!config_.commissioning.required || commissioned_) return nullptr;
  commissioning_problem_ = commissioningProblem(config_.commissioning.record, config_.source);
  commissioned_ = commissioning_problem_.empty();
  return commissioned_ ? nullptr : commissioning_problem_.c_str();
}

void Controller::faultOnValves(int64_t now) {
  if (valvesStale(now)) {
    count(Counter::kValvesStaleFaults);
    enterFault(now, valve_stale_text_.c_str());
    return;
  }
  const int j = deviatingChamber();
  if (j < 0) return;
  const size_t k = static_cast<size_t>(j);
  std::snprintf(valve_fault_text_.data(), valve_fault_text_.size(),
                "chamber %d (segment %d %c): actual %.1f kPa vs setpoint %.1f kPa for %.2f s: leak, "
                "burst or lost supply",
                j, j / 2 + 1, j % 2 == 0 ? 'a' : 'b', deviating_actual_[j], deviating_setpoint_[j],
                1e-6 * static_cast<double>(deviating_last_[k] - deviating_since_[k]));
  count(Counter::kValvesDeviationFaults);
  enterFault(now, valve_fault_text_.data(), kValveDeviationLogged);
}

// Stale once no frame was accepted for mocap_timeout (integer µs: exact).
// The receipt is the tick that took the frame, up to one period after it
// arrived, so a fault comes within mocap_timeout + one period of the arrival.
bool Controller::mocapStale() const { return mocap_age_us_ >= mocap_timeout_us_; }

bool Controller::needsMocap() const {
  return mode_ == TaskMode::kCurvature || mode_ == TaskMode::kImpedance;
}

// A fault is over when its cause is: fresh mocap again (for the closed-loop
// tasks) and a finite state estimate; with the valve monitor on, a fresh
// bridge and no chamber away from its setpoint.
bool Controller::faultCleared(int64_t now) const {
  const bool fresh = estimator_.initialized() && !mocapStale();
  const bool finite = estimator_.q().allFinite() && estimator_.dq().allFinite();
  const bool valves = !config_.valves.monitor || (!valvesStale(now) && !anyChamberDeviates());
  return fresh && finite && valves;
}

void Controller::stopTask(int64_t now, const char* reason) {
  if (mode_ == TaskMode::kImpedance) machines_[static_cast<size_t>(surface_)].stop(seconds(now));
  mode_ = TaskMode::kIdle;
  curvature_.resetIntegral();
  impedance_.resetIntegral();
  filter_.reset(zeros_n_);
  enter(now, ControllerState::kIdle, reason);
}

void Controller::reject(Input input, Counter c, const char* reason, int64_t now) {
  count(c);
  InputReport& r = report(input);
  ++r.rejected;
  r.last_rejection = reason;
  r.last_rejection_utime = now;
  status_.last_rejection = reason;
}

void Controller::accept(Input input, int64_t stamp, int64_t now) {
  InputReport& r = report(input);
  ++r.accepted;
  r.seen = true;
  r.last_stamp = stamp;
  r.last_receipt = now;
  r.offset_last = 1e-6 * static_cast<double>(now - stamp);
  r.offset_min = std::min(r.offset_min, r.offset_last);
  r.offset_max = std::max(r.offset_max, r.offset_last);
}

const char* Controller::judgeStamp(Input input, int64_t stamp, int64_t now, double max_age,
                                   Counter future, Counter too_old, Counter backwards,
                                   bool strictly_after) {
  const StampReasons& why = kStampReasons[static_cast<size_t>(input)];
  const InputReport& r = report(input);
  const char* reason = nullptr;
  Counter c = future;
  if (stamp > now + toMicroseconds(config_.safety.max_clock_skew)) {
    reason = why.future;
  } else if (stamp < now - toMicroseconds(max_age)) {
    reason = why.too_old;
    c = too_old;
  } else if (r.seen && (strictly_after ? stamp <= r.last_stamp : stamp < r.last_stamp)) {
    reason = why.backwards;
    c = backwards;
  }
  if (reason != nullptr) reject(input, c, reason, now);
  return reason;
}

const char* Controller::refuseTask(const char* reason, int64_t now) {
  reject(Input::kTask, Counter::kTaskRejected, reason, now);
  return reason;
}

const char* Controller::resetFault(int64_t now, int64_t stamp) {
  if (stamp != Task::kUnstamped &&
      judgeStamp(Input::kTask, stamp, now, config_.safety.task_timeout, Counter::kTaskFuture,
                 Counter::kTaskTooOld, Counter::kTaskTimeBackwards, false) != nullptr) {
    return report(Input::kTask).last_rejection;
  }
  if (state_ != ControllerState::kFault) {  // nothing to reset: accepted, no-op
    if (stamp != Task::kUnstamped) accept(Input::kTask, stamp, now);
    return nullptr;
  }
  if (!faultCleared(now)) {
    if (config_.valves.monitor && valvesStale(now)) return "fault persists: valve bridge stale";
    if (config_.valves.monitor && anyChamberDeviates()) {
      return "fault persists: a chamber's pressure is away from its setpoint";
    }
    return "fault persists: no fresh mocap";
  }
  if (stamp != Task::kUnstamped) accept(Input::kTask, stamp, now);
  if (mode_ == TaskMode::kImpedance) machines_[static_cast<size_t>(surface_)].clearFault(seconds(now));
  fault_reason_ = "";
  fault_nonfinite_ = false;
  mode_ = TaskMode::kIdle;
  curvature_.resetIntegral();
  impedance_.resetIntegral();
  filter_.reset(zeros_n_);
  mapping_.reset(command_.pressures);
  enter(now, ControllerState::kIdle, "fault reset");
  return nullptr;
}

int Controller::surfaceIndex(const std::string& name) const {
  if (name.empty()) return 0;
  for (size_t i = 0; i < config_.surfaces.size(); ++i)
    if (config_.surfaces[i].name == name) return static_cast<int>(i);
  return -1;
}

const char* Controller::submitTask(const Task& task, int64_t now) {
  if (!started_) {
    t0_utime_ = now;
    started_ = true;
  }
  if (task.utime != Task::kUnstamped &&
      judgeStamp(Input::kTask, task.utime, now, config_.safety.task_timeout, Counter::kTaskFuture,
                 Counter::kTaskTooOld, Counter::kTaskTimeBackwards, false) != nullptr) {
    return report(Input::kTask).last_rejection;
  }
  const int n = model_.n();
  const char* reason = nullptr;
  if (state_ == ControllerState::kFault && task.mode != TaskMode::kIdle) {
    reason = "in FAULT: send RESET_FAULT first";
  } else if (task.mode == TaskMode::kCurvature) {
    if (!task.reference) {
      reason = "curvature task without a reference";
    } else if (task.reference->n() != n) {
      reason = "curvature reference has the wrong number of segments";
    } else if (task.reference->maxAbs() > config_.curvature_limit) {
      // References are finite by construction; their bound is exact.
      reason = "reference beyond curvature_limit";
    }
  } else if (task.mode == TaskMode::kImpedance) {
    const int idx = surfaceIndex(task.surface);
    const double reach = model_.lengths().sum();
    const Eigen::Vector2d base = model_.base().head<2>();
    if (idx < 0) {
      reason = "unknown surface";
    } else if (task.has_targets && (!task.x_approach.allFinite() || !task.x_target.allFinite())) {
      reason = "impedance targets not finite";
    } else if (task.has_targets &&
               ((task.x_approach - base).norm() > reach || (task.x_target - base).norm() > reach)) {
      reason = "impedance target out of reach";
    }
  } else if (task.mode == TaskMode::kPressure) {
    if (task.pressures.size() != 2 * n) {
      reason = "pressure task has the wrong number of chambers";
    } else if (!task.pressures.allFinite()) {
      reason = "pressure task not finite";
    } else if (task.pressures.minCoeff() < config_.actuation.p_min ||
               task.pressures.maxCoeff() > config_.actuation.p_max) {
      reason = "pressure task outside [p_min, p_max]";
    }
  }
  if (reason == nullptr && (task.mode == TaskMode::kCurvature || task.mode == TaskMode::kImpedance)) {
    reason = commissioningRefusal();  // a closed loop on an arm whose wiring nobody checked
  }
  if (reason == nullptr && (task.mode == TaskMode::kCurvature || task.mode == TaskMode::kImpedance ||
                            task.mode == TaskMode::kPressure)) {
    reason = valveRefusal(now);  // a task would drive valves the bridge cannot vouch for
  }
  if (reason) return refuseTask(reason, now);
  count(Counter::kTaskAccepted);
  if (task.utime != Task::kUnstamped) accept(Input::kTask, task.utime, now);
  else ++report(Input::kTask).accepted;

  // Leave the current task.
  if (mode_ == TaskMode::kImpedance) machines_[static_cast<size_t>(surface_)].stop(seconds(now));
  curvature_.resetIntegral();
  impedance_.resetIntegral();
  task_start_utime_ = now;
  use_integral_ = task.use_integral;
  switch (task.mode) {
    case TaskMode::kIdle:
      mode_ = TaskMode::kIdle;
      filter_.reset(zeros_n_);
      enter(now, ControllerState::kIdle, "task IDLE");
      break;
    case TaskMode::kCurvature:
      reference_ = *task.reference;
      mode_ = TaskMode::kCurvature;
      enter(now, ControllerState::kTracking, "task CURVATURE");
      break;
    case TaskMode::kImpedance: {
      surface_ = surfaceIndex(task.surface);
      ContactStateMachine& m = machines_[static_cast<size_t>(surface_)];
      mode_ = TaskMode::kImpedance;
      if (task.has_targets) m.start(seconds(now), task.x_approach, task.x_target);
      else m.start(seconds(now));
      enter(now, fromContact(m.state()), "task IMPEDANCE");
      break;
    }
    case TaskMode::kHold:
      mode_ = TaskMode::kHold;
      enter(now, ControllerState::kHolding, "task HOLD");
      break;
    case TaskMode::kPressure:
      mode_ = TaskMode::kPressure;
      task_pressures_ = task.pressures;
      enter(now, ControllerState::kPressure, "task PRESSURE");
      break;
  }
  return nullptr;
}

bool Controller::ingestMocap(const MocapFrame& frame, int64_t now) {
  // The clock checks first: the estimator's own check (utime not after its
  // last frame) then only sees frames of a plausible time.
  if (judgeStamp(Input::kMocap, frame.utime, now, config_.safety.mocap_timeout, Counter::kMocapFuture,
                 Counter::kMocapTooOld, Counter::kMocapTimeBackwards, true) != nullptr) {
    return false;
  }
  const bool accepted = estimator_.ingest(frame);
  if (accepted) {
    count(Counter::kMocapAccepted);
    accept(Input::kMocap, frame.utime, now);
  }
  // Mirror the estimator's per-reason counts (unknown bodies are counted even
  // on accepted frames).
  for (int r = 0; r < static_cast<int>(MocapRejection::kCount); ++r) {
    const auto reason = static_cast<MocapRejection>(r);
    const uint64_t now_count = estimator_.rejected(reason);
    const uint64_t seen = mocap_rejected_seen_[static_cast<size_t>(r)];
    if (now_count != seen) {
      mocap_rejected_seen_[static_cast<size_t>(r)] = now_count;
      if (reason == MocapRejection::kUnknownBody) {
        status_.counters[static_cast<size_t>(mocapCounter(reason))] += now_count - seen;
      } else {
        // One frame, one rejection: the estimator counts one reason per frame.
        status_.counters[static_cast<size_t>(mocapCounter(reason))] += now_count - seen - 1;
        reject(Input::kMocap, mocapCounter(reason), toString(reason), now);
      }
    }
  }
  return accepted;
}

bool Controller::ingestContact(const ContactReading& reading, int64_t now) {
  if (!reading.force.allFinite()) {
    reject(Input::kContact, Counter::kContactNonFinite, "contact: non-finite force", now);
    return false;
  }
  if (judgeStamp(Input::kContact, reading.utime, now, config_.safety.contact_timeout,
                 Counter::kContactFuture, Counter::kContactTooOld, Counter::kContactTimeBackwards,
                 false) != nullptr) {
    return false;
  }
  contact_ = reading;
  contact_seen_ = true;
  count(Counter::kContactAccepted);
  accept(Input::kContact, reading.utime, now);
  return true;
}

bool Controller::ingestValveState(const Eigen::Ref<const Eigen::VectorXd>& setpoints,
                                  const Eigen::Ref<const Eigen::VectorXd>& actual, int64_t utime,
                                  int64_t now) {
  if (!config_.valves.monitor) return false;
  const Eigen::Index chambers = static_cast<Eigen::Index>(deviating_since_.size());
  if (setpoints.size() != chambers || actual.size() != chambers) {
    reject(Input::kValves, Counter::kValvesWrongSize, "valves: state has the wrong number of chambers", now);
    return false;
  }
  // NaN actual: not read this cycle (skipped); an infinite one is garbage.
  if (!setpoints.allFinite() || actual.array().isInf().any()) {
    reject(Input::kValves, Counter::kValvesNonFinite, "valves: non-finite setpoint or actual pressure", now);
    return false;
  }
  if (judgeStamp(Input::kValves, utime, now, config_.valves.timeout, Counter::kValvesFuture,
                 Counter::kValvesTooOld, Counter::kValvesTimeBackwards, true) != nullptr) {
    return false;
  }
  count(Counter::kValvesAccepted);
  accept(Input::kValves, utime, now);
  bool read_back = false;
  for (Eigen::Index j = 0; j < chambers; ++j) {
    if (std::isnan(actual[j])) continue;  // neither a deviation nor the end of one
    read_back = true;
    const size_t k = static_cast<size_t>(j);
    if (std::abs(actual[j] - setpoints[j]) > config_.valves.tolerance) {
      if (deviating_since_[k] == kWithin) deviating_since_[k] = utime;
      deviating_last_[k] = utime;
      deviating_actual_[j] = actual[j];
      deviating_setpoint_[j] = setpoints[j];
    } else {
      deviating_since_[k] = kWithin;
    }
  }
  if (read_back) {
    valve_read_seen_ = true;
    valve_read_receipt_ = now;
  }
  return true;
}

void Controller::commandPressures(CommandMode mode,
                                  const Eigen::Ref<const Eigen::VectorXd>& pressures) {
  command_.mode = mode;
  command_.pressures = pressures;
}

void Controller::commandSafe() {
  if (config_.safety.action == SafeAction::kHold) {
    commandPressures(CommandMode::kHold, last_safe_pressures_);
  } else {
    commandPressures(CommandMode::kVent, vent_pressures_);
  }
}

void Controller::runLaw(int64_t now) {
  const double t = seconds(now);
  const Eigen::VectorXd& q = estimator_.q();
  const Eigen::VectorXd& dq = estimator_.dq();
  const Eigen::VectorXd* tau = nullptr;
  if (mode_ == TaskMode::kCurvature) {
    reference_.evaluate(1e-6 * static_cast<double>(now - task_start_utime_), status_.q_ref,
                        status_.dq_ref, ddq_ref_);
    tau = &curvature_.compute(model_, data_, q, dq, status_.q_ref, status_.dq_ref, ddq_ref_,
                              use_integral_, dt_);
    status_.integral_q = curvature_.integral();
  } else {
    ContactStateMachine& m = machines_[static_cast<size_t>(surface_)];
    const ContactState before = m.state();
    // Valid while a reading was accepted within contact_timeout (from its receipt).
    const InputReport& contact_report = report(Input::kContact);
    const bool sensor_valid =
        contact_seen_ &&
        1e-6 * static_cast<double>(now - contact_report.last_receipt) <= config_.safety.contact_timeout;
    computeSegmentGeometry(model_, data_, q);
    const Eigen::Vector2d x = data_.p.col(model_.n());
    const ContactOutput& out = m.update(t, x, contact_.force, sensor_valid);
    if (m.state() != before) {
      const ContactTransition& last = m.transition(m.transitionsKept() - 1);
      enter(now, fromContact(m.state()), last.reason);
    }
    tau = &impedance_.compute(model_, data_, q, dq, out.x_d, out.n_par,
                              out.exploring && use_integral_, dt_);
    status_.x_d = out.x_d;
    status_.n_par = out.n_par;
    status_.n_perp = out.n_perp;
    status_.in_contact = out.in_contact;
    status_.integral_c = impedance_.integral();
  }
  status_.tau = *tau;
  if (!status_.tau.allFinite()) {
    fault_nonfinite_ = true;
    enterFault(now, "non-finite torque");
    return;
  }
  const Eigen::VectorXd& filtered = filter_.step(status_.tau);
  status_.tau_filtered = filtered;
  const Eigen::VectorXd& p = mapping_.map(filtered);
  if (!p.allFinite()) {
    fault_nonfinite_ = true;
    enterFault(now, "non-finite pressure");
    return;
  }
  status_.saturated = mapping_.saturated();
  commandPressures(CommandMode::kControl, p);
}

const ValveCommand& Controller::tick(int64_t now, const MocapFrame* mocap,
                                     const ContactReading* contact) {
  if (!started_) {
    t0_utime_ = now;
    started_ = true;
  }
  ++status_.tick;
  if (mocap) ingestMocap(*mocap, now);
  if (contact) ingestContact(*contact, now);
  // Predicted to now, but never further than mocap_timeout past the last
  // frame: the constant-acceleration prediction diverges without frames (an
  // IDLE arm's status would read q ~ 100 rad after 10 s without mocap). A
  // closed loop is in FAULT by then; the estimate holds until frames return.
  estimator_.estimate(std::min(now, estimator_.lastFrameUtime() + mocap_timeout_us_));
  // From the receipt, not the stamp: no stamp can make the age negative.
  const InputReport& mocap_report = report(Input::kMocap);
  mocap_age_us_ = mocap_report.seen ? now - mocap_report.last_receipt : INT64_MAX;
  status_.mocap_age = estimator_.initialized() && mocap_report.seen
                          ? 1e-6 * static_cast<double>(now - mocap_report.last_receipt)
                          : std::numeric_limits<double>::infinity();
  status_.q = estimator_.q();
  status_.dq = estimator_.dq();
  if (estimator_.initialized()) status_.x = tipPosition(model_, data_, status_.q);
  status_.contact_force = contact_.force;

  if (state_ != ControllerState::kFault && needsMocap()) {
    if (mocapStale()) enterFault(now, "stale mocap");
    else if (!status_.q.allFinite() || !status_.dq.allFinite()) enterFault(now, "non-finite estimate");
  }
  if (state_ != ControllerState::kFault && valvesWatched()) faultOnValves(now);
  if (config_.valves.monitor) {
    status_.valve_age = valve_read_seen_ ? 1e-6 * static_cast<double>(now - valve_read_receipt_)
                                         : std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < deviating_since_.size(); ++k) {
      status_.valve_deviation_time[static_cast<Eigen::Index>(k)] =
          deviating_since_[k] == kWithin ? 0.0 : 1e-6 * static_cast<double>(deviating_last_[k] - deviating_since_[k]);
    }
  }
  if (state_ == ControllerState::kFault && config_.safety.recovery == FaultRecovery::kAutomatic &&
      !fault_nonfinite_ && faultCleared(now)) {
    resetFault(now);
  }

  if (state_ == ControllerState::kFault) {
    commandSafe();
  } else {
    switch (mode_) {
      case TaskMode::kIdle:
        commandPressures(CommandMode::kIdle, vent_pressures_);
        break;
      case TaskMode::kHold:
        commandPressures(CommandMode::kHold, last_safe_pressures_);
        break;
      case TaskMode::kPressure:
        commandPressures(CommandMode::kPressure, task_pressures_);
        break;
      case TaskMode::kCurvature:
      case TaskMode::kImpedance:
        runLaw(now);
        if (state_ == ControllerState::kFault) commandSafe();
        break;
    }
  }
  if (state_ != ControllerState::kFault) {
    last_safe_pressures_ = command_.pressures;
    // Keep the slew limiter's memory at what the valves were told.
    if (mode_ != TaskMode::kCurvature && mode_ != TaskMode::kImpedance) mapping_.reset(command_.pressures);
  }
  command_.utime = now;
  status_.utime = now;
  status_.state = state_;
  status_.task_mode = mode_;
  status_.fault_reason = fault_reason_;
  status_.pressures = command_.pressures;
  return command_;
}

}  // namespace softarm
