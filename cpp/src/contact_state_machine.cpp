#include "softarm/contact_state_machine.hpp"

#include <cmath>

#include "softarm/model.hpp"

namespace softarm {
namespace {

void requireFinite(const Eigen::Vector2d& v, const char* name) {
  if (!v.allFinite()) throw InvalidParameter(name, "must be finite");
}

void requireNonNegative(double x, const char* name) {
  if (!(std::isfinite(x) && x >= 0.0)) throw InvalidParameter(name, "must be finite and >= 0");
}

}  // namespace

const char* toString(ContactState state) {
  switch (state) {
    case ContactState::kIdle:
      return "IDLE";
    case ContactState::kApproaching:
      return "APPROACHING";
    case ContactState::kExploring:
      return "EXPLORING";
    case ContactState::kArrived:
      return "ARRIVED";
    case ContactState::kFault:
      return "FAULT";
  }
  return "UNKNOWN";
}

const char* toString(ContactSource source) {
  switch (source) {
    case ContactSource::kForceSensor:
      return "force_sensor";
    case ContactSource::kGeometry:
      return "geometry";
  }
  return "unknown";
}

void validate(const ContactConfig& c) {
  requireFinite(c.x0, "x0");
  requireFinite(c.x_target, "x_target");
  requireNonNegative(c.delta, "delta");
  requireNonNegative(c.approach_delta, "approach_delta");
  if (!(std::isfinite(c.epsilon) && c.epsilon > 0.0)) {
    throw InvalidParameter("epsilon", "must be finite and > 0");
  }
  requireNonNegative(c.settle_time, "settle_time");
  if (!(std::isfinite(c.settle_speed) && c.settle_speed > 0.0)) {
    throw InvalidParameter("settle_speed", "must be finite and > 0");
  }
  requireNonNegative(c.contact_lost_time, "contact_lost_time");
  requireNonNegative(c.force_off, "force_off");
  if (!(std::isfinite(c.force_on) && c.force_on > 0.0)) {
    throw InvalidParameter("force_on", "must be finite and > 0");
  }
  if (c.force_on < c.force_off) throw InvalidParameter("force_on", "must be >= force_off");
  if (!std::isfinite(c.distance_on)) throw InvalidParameter("distance_on", "must be finite");
  if (!std::isfinite(c.distance_off)) throw InvalidParameter("distance_off", "must be finite");
  if (c.distance_on > c.distance_off) {
    throw InvalidParameter("distance_on", "must be <= distance_off");
  }
  if (c.source != ContactSource::kForceSensor && c.source != ContactSource::kGeometry) {
    throw InvalidParameter("source", "is not a known contact source");
  }
}

namespace {
size_t checkedLogCapacity(size_t capacity) {
  if (capacity < 1) throw InvalidParameter("transition_log_capacity", "must be >= 1");
  return capacity;
}
}  // namespace

ContactStateMachine::ContactStateMachine(const ContactConfig& config, const Surface& surface,
                                         size_t transition_log_capacity)
    : config_(config), surface_(surface), log_(checkedLogCapacity(transition_log_capacity)) {
  validate(config_);
  setTargets(config_.x0, config_.x_target);
}

void ContactStateMachine::setTargets(const Eigen::Vector2d& x0, const Eigen::Vector2d& x_target) {
  config_.x0 = x0;
  config_.x_target = x_target;
  last_contact_point_ = x0;
  setApproach(x0);
}

void ContactStateMachine::setApproach(const Eigen::Vector2d& point) {
  approach_point_ = point;
  approach_target_ = point - surface_.closest(point).normal * config_.approach_delta;
}

void ContactStateMachine::enter(double t, ContactState to, const char* reason) {
  log_.record(ContactTransition{t, state_, to, reason});
  state_ = to;
}

bool ContactStateMachine::start(double t) {
  if (state_ == ContactState::kFault) return false;
  lost_timer_running_ = false;
  last_contact_point_ = config_.x0;
  setApproach(config_.x0);
  enter(t, ContactState::kApproaching, "task started");
  out_.x_d = approach_target_;
  out_.n_par.setZero();
  out_.n_perp.setZero();
  out_.exploring = false;
  return true;
}

bool ContactStateMachine::start(double t, const Eigen::Vector2d& x0,
                                const Eigen::Vector2d& x_target) {
  if (state_ == ContactState::kFault) return false;
  requireFinite(x0, "x0");
  requireFinite(x_target, "x_target");
  setTargets(x0, x_target);
  return start(t);
}

bool ContactStateMachine::stop(double t) {
  if (state_ == ContactState::kFault || state_ == ContactState::kIdle) return false;
  enter(t, ContactState::kIdle, "stopped");
  out_.n_par.setZero();
  out_.n_perp.setZero();
  out_.exploring = false;
  return true;
}

bool ContactStateMachine::fault(double t, const char* reason) {
  if (state_ == ContactState::kFault) return false;
  enter(t, ContactState::kFault, reason);
  out_.n_par.setZero();
  out_.n_perp.setZero();
  out_.exploring = false;
  return true;
}

bool ContactStateMachine::clearFault(double t) {
  if (state_ != ContactState::kFault) return false;
  enter(t, ContactState::kIdle, "fault cleared");
  return true;
}

bool ContactStateMachine::detectContact(const Eigen::Vector2d& x, const Eigen::Vector2d& f,
                                        bool valid) {
  // Written so that a NaN reads "not in contact" in either hysteresis state.
  if (config_.source == ContactSource::kForceSensor) {
    if (!valid) return false;
    const double magnitude = f.norm();
    return contact_ ? magnitude >= config_.force_off : magnitude >= config_.force_on;
  }
  if (!x.allFinite()) return false;
  const double sd = surface_.closest(x).signed_distance;
  return contact_ ? sd <= config_.distance_off : sd <= config_.distance_on;
}

const ContactOutput& ContactStateMachine::update(double t, const Eigen::Vector2d& x,
                                                 const Eigen::Vector2d& sensor_force,
                                                 bool sensor_valid) {
  contact_ = detectContact(x, sensor_force, sensor_valid);
  out_.in_contact = contact_;
  const bool x_finite = x.allFinite();

  if (state_ == ContactState::kApproaching && contact_) {
    enter(t, ContactState::kExploring, "contact detected");
    lost_timer_running_ = false;
    settling_ = false;
  }

  if (state_ == ContactState::kExploring || state_ == ContactState::kArrived) {
    if (contact_) {
      lost_timer_running_ = false;
      if (x_finite) last_contact_point_ = surface_.closest(x).point;
    } else if (!lost_timer_running_) {
      lost_timer_running_ = true;
      lost_since_ = t;
    } else if (t - lost_since_ > config_.contact_lost_time) {
      lost_timer_running_ = false;
      setApproach(last_contact_point_);
      enter(t, ContactState::kApproaching, "contact lost");
    }
  }

  switch (state_) {
    case ContactState::kIdle:
    case ContactState::kFault:
      // Not running a task: a reference at the tip itself pulls nowhere.
      out_.x_d = x;
      out_.n_par.setZero();
      out_.n_perp.setZero();
      break;
    case ContactState::kApproaching:
      out_.x_d = approach_target_;
      out_.n_par.setZero();
      out_.n_perp.setZero();
      break;
    case ContactState::kExploring: {
      // Algorithm 1, lines 7-9, every tick: the frame at the current contact
      // point (the surface point closest to x; the last contact point if x is
      // not finite), and x_d from this tick's n_perp. The arrival test below
      // then uses n_par, n_perp and x_d of one and the same point, so
      // n_par^T (x - x_d) = n_par^T (x - x_t) exactly: delta presses, it
      // never biases the tangential error.
      const SurfacePoint sp = surface_.closest(x_finite ? x : last_contact_point_);
      out_.n_par = sp.tangent;
      out_.n_perp = sp.normal;
      out_.x_d = config_.x_target - out_.n_perp * config_.delta;
      if (contact_ && x_finite) {
        const double error = out_.n_par.dot(x - out_.x_d);
        if (std::abs(error) > config_.epsilon) {
          settling_ = false;
        } else if (!settling_) {
          settling_ = true;
          settle_since_ = t;
          settle_error_ = error;
        }
        const double window = t - settle_since_;
        if (settling_ && window >= config_.settle_time) {
          if (std::abs(error - settle_error_) <= config_.settle_speed * window) {
            settling_ = false;
            enter(t, ContactState::kArrived, "target reached");
          } else {
            // Still moving: a new window starts here.
            settle_since_ = t;
            settle_error_ = error;
          }
        }
      } else {
        settling_ = false;
      }
      break;
    }
    case ContactState::kArrived:
      break;  // x_d, n_par, n_perp held from the arrival tick
  }
  out_.exploring = state_ == ContactState::kExploring;
  return out_;
}

}  // namespace softarm
