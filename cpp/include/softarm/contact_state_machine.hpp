// Contact state machine of the surface-following task (the notes' Algorithm 1,
// SPEC 3): it turns the measured tip position and contact sensor into the
// references of the Cartesian impedance law (x_d, n_par, n_perp, whether the
// tangential integral runs).
//
//   IDLE --start--> APPROACHING --contact detected--> EXPLORING
//   EXPLORING --|n_par^T (x - x_d)| <= epsilon, settled, in contact--> ARRIVED
//   EXPLORING / ARRIVED --contact lost > contact_lost_time--> APPROACHING
//                                           (toward the last contact point)
//   any --fault--> FAULT --clearFault--> IDLE;   any but FAULT --stop--> IDLE
//
// References per state:
//   IDLE, FAULT:  x_d = x (no Cartesian pull), n_par = n_perp = 0.
//   APPROACHING:  n_par = n_perp = 0, x_d = a - n_perp(a) approach_delta with
//                 a = x0, or the last contact point after a lost contact.
//   EXPLORING:    Algorithm 1, lines 7-9, every tick: n_par, n_perp read at the
//                 current contact point, x_d = x_t - n_perp delta with that n_perp.
//   ARRIVED:      x_d held, n_par / n_perp frozen at their arrival values so the
//                 integral the law accumulated keeps acting (it is no longer
//                 integrated: exploring == false).
//
// Choices the notes leave open:
// - The contact point is the surface point closest to the measured tip x
//   (readParallel/PerpendicularDirection of SPEC 3), also on ticks without
//   contact while the lost-contact timer runs (the tip is next to the surface
//   and the frame stays continuous); with a non-finite x, the last contact
//   point. x_t is used as given (it is meant to lie on the surface).
// - Why the normal at the contact point and not at x_t: the arrival test then
//   takes n_par, n_perp and x_d of the same point, and since n_par ⊥ n_perp,
//   n_par^T (x - x_d) = n_par^T (x - x_t): delta presses the tip on, it does
//   not bias the tangential error, and the law's spring and integral pull
//   tangentially toward x_t itself. With the normal at x_t (x_d fixed for the
//   task) a curved surface tilts the two frames apart by the angle Δφ between
//   x and x_t: x_d is off Algorithm 1's by 2 delta sin(Δφ/2) and the test by
//   delta sin Δφ (4.6 and 4.1 mm at the start of the shipped circle's slide,
//   delta = 5 mm, Δφ = 55°). That variant is not offered.
// - The notes' while-condition reads the n_par and x_d of the previous pass;
//   here each tick reads the frame first and tests with it, so the decision
//   and the references published with it belong to the same tip position.
// - approach_delta: x_0 lies on the surface, and an impedance spring that pulls
//   exactly to a surface point reaches it only asymptotically with zero force
//   (and, with model mismatch, may stop short), so a force sensor would never
//   report contact. The approach target is pushed approach_delta into the
//   surface along the outward normal at the surface point closest to it.
//   approach_delta = 0 gives the notes' literal x_d = x0.
// - Contact is lost only after it has been absent continuously for longer than
//   contact_lost_time; any in-contact tick restarts the timer.
// - ARRIVED requires the tip to have settled at the target: in contact with
//   the tangential error within epsilon on every tick for settle_time, and
//   over that window the tangential error changed by at most
//   settle_speed * settle_time (an average speed, which needs no noisy
//   differentiation). settle_time = 0 gives the notes' first crossing.
//   ARRIVED freezes the integral the law accumulated; arriving while the tip
//   still slides through the tolerance band (its integral wound up by the
//   slide) would lock in a force that carries it on past the target: whatever
//   the tip was still sliding against (friction) stays in the frozen integral
//   and moves the tip on by about that force / K_c. In the shipped surface
//   scenario settle_speed = 5 mm/s let the circle arrive at ~3 mm/s and creep
//   ~1 mm/s past x_t afterwards; the default is 2 mm/s.
//
// update() never allocates; transitions go to a preallocated ring buffer.
#pragma once

#include <Eigen/Core>
#include <cstddef>

#include "softarm/surface.hpp"
#include "softarm/transition_log.hpp"

namespace softarm {

enum class ContactState { kIdle, kApproaching, kExploring, kArrived, kFault };
const char* toString(ContactState state);  // "IDLE", "APPROACHING", ...

enum class ContactSource { kForceSensor, kGeometry };
const char* toString(ContactSource source);  // "force_sensor", "geometry"

struct ContactConfig {
  Eigen::Vector2d x0 = Eigen::Vector2d::Zero();        // first contact point on the surface [m]
  Eigen::Vector2d x_target = Eigen::Vector2d::Zero();  // x_t, target on the surface [m]
  double delta = 0.005;              // x_d = x_t - n_perp delta while exploring [m], >= 0
  double approach_delta = 0.012;     // approach target pushed this far inside [m], >= 0
  double epsilon = 0.005;            // arrival tolerance on |n_par^T (x - x_d)| [m], > 0
  double settle_time = 0.5;          // within epsilon this long before ARRIVED [s], >= 0
  double settle_speed = 0.002;       // max mean tangential speed over settle_time [m/s], > 0
  double contact_lost_time = 0.2;    // [s], >= 0
  ContactSource source = ContactSource::kForceSensor;
  double force_on = 0.05, force_off = 0.02;        // |f| hysteresis [N], force_off <= force_on
  double distance_on = 0.0, distance_off = 0.002;  // signed distance hysteresis [m], on <= off
};

// Throws InvalidParameter (softarm/model.hpp) naming the first bad field.
void validate(const ContactConfig& config);

struct ContactTransition {
  double time = 0.0;
  ContactState from = ContactState::kIdle, to = ContactState::kIdle;
  const char* reason = "";  // a string with static storage duration
};

struct ContactOutput {
  Eigen::Vector2d x_d = Eigen::Vector2d::Zero();
  Eigen::Vector2d n_par = Eigen::Vector2d::Zero();
  Eigen::Vector2d n_perp = Eigen::Vector2d::Zero();
  bool exploring = false;   // integrate the law's tangential integral this tick
  bool in_contact = false;  // isInContact() of this tick (after hysteresis)
};

class ContactStateMachine {
 public:
  // Validates the config (InvalidParameter); transition_log_capacity >= 1.
  ContactStateMachine(const ContactConfig& config, const Surface& surface,
                      size_t transition_log_capacity = 64);

  // IDLE / ARRIVED (or a running task: restart) -> APPROACHING toward x0,
  // reason "task started". Refused (returns false, nothing logged) in FAULT.
  bool start(double t);
  // The same with new targets (validated like the config; a bad value throws
  // InvalidParameter and changes nothing).
  bool start(double t, const Eigen::Vector2d& x0, const Eigen::Vector2d& x_target);
  // Any state but FAULT -> IDLE, reason "stopped" (false in FAULT: a fault
  // is left only through clearFault).
  bool stop(double t);
  // Any state -> FAULT with `reason` (a string with static storage duration).
  // Already in FAULT: nothing changes, returns false.
  bool fault(double t, const char* reason);
  // FAULT -> IDLE, reason "fault cleared"; false in any other state.
  bool clearFault(double t);

  // One control tick: contact detection, state transitions, references.
  // sensor_force is the contact sensor's force [N]; with sensor_valid false the
  // force source reads "not in contact" (geometry ignores the sensor).
  const ContactOutput& update(double t, const Eigen::Vector2d& x,
                              const Eigen::Vector2d& sensor_force, bool sensor_valid);

  ContactState state() const { return state_; }
  const ContactOutput& output() const { return out_; }
  const ContactConfig& config() const { return config_; }
  const Surface& surface() const { return surface_; }
  // The point the approach heads for (x0, or the last contact point).
  const Eigen::Vector2d& approachPoint() const { return approach_point_; }
  // Surface point closest to x at the last in-contact tick while exploring or arrived.
  const Eigen::Vector2d& lastContactPoint() const { return last_contact_point_; }

  // Transition log: the newest transitionsKept() (<= capacity) are kept,
  // transition(0) is the oldest kept, transition(transitionsKept() - 1) the
  // newest; transitionCount() counts every transition since construction.
  size_t transitionCount() const { return log_.count(); }
  size_t transitionsKept() const { return log_.kept(); }
  const ContactTransition& transition(size_t i_from_oldest_kept) const {
    return log_.at(i_from_oldest_kept);
  }

 private:
  void enter(double t, ContactState to, const char* reason);
  void setTargets(const Eigen::Vector2d& x0, const Eigen::Vector2d& x_target);
  void setApproach(const Eigen::Vector2d& point);
  bool detectContact(const Eigen::Vector2d& x, const Eigen::Vector2d& f, bool valid);

  ContactConfig config_;
  Surface surface_;
  ContactState state_ = ContactState::kIdle;
  ContactOutput out_;
  bool contact_ = false;          // hysteresis state of isInContact
  bool lost_timer_running_ = false;
  double lost_since_ = 0.0;
  bool settling_ = false;  // within epsilon in contact since settle_since_
  double settle_since_ = 0.0;
  double settle_error_ = 0.0;  // tangential error at settle_since_
  Eigen::Vector2d approach_point_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d approach_target_ = Eigen::Vector2d::Zero();  // x_d while approaching
  Eigen::Vector2d last_contact_point_ = Eigen::Vector2d::Zero();
  TransitionLog<ContactTransition> log_;
};

}  // namespace softarm
