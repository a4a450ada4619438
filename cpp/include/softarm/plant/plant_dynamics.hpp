// The plant's ODE (SPEC 4) over the core's model, for CVODE.
//
// Plant state: q (n), dq (n) and the chamber pressures p (2n, [a_1, b_1, a_2,
// b_2, ...]). CVODE integrates y = [q, dq]:
//
//   dq/dt  = dq
//   ddq/dt = forwardDynamics(q, dq, tau_act + tau_fric + tau_contact)   (the core's,
//            by the articulated-body recursion or the dense solve, plant_dynamics.cpp)
//
// tau_act = alpha (p_a - p_b) through PressureMapping::torqueFromPressures
// and p(t) from the valve lag toward the held, clamped command (valve_lag.hpp:
// exact, as the lag is linear).
//
// Friction on the plane (choice: at the mass points, through their exact
// Jacobians). Each segment's mass rests on the plane at its chord midpoint c_i;
// with v_i = dc_i/dt,
//   f_i = -b_i v_i - mu_c m_i g_n v_i / sqrt(|v_i|^2 + v_eps^2)
// (viscous plus regularised Coulomb, smooth for the integrator), and the
// generalised force is sum_i J_ci^T f_i (frame_forces.hpp: half at each end frame).
//
// Contact (penalty). Pairs (frame k, surface s), k = n only or k = 1..n. With
// the closest surface point's outward normal n and signed distance d,
// penetration phi = -d and phi_dot = -n . v_k. The would-be normal force is
// lambda = k_n phi + d_n phi_dot; the surface pushes with f_n = lambda only
// while phi > 0 and lambda > 0 (it never pulls), plus tangential friction
// -mu f_n v_t / sqrt(|v_t|^2 + v_eps^2).
//
// Contact is hybrid with modes, so the right-hand side is smooth between events
// and CVODE's root finding places every switch exactly:
//   OUTSIDE    (f = 0)        root g = phi, rising       -> PRESSING   (onset)
//   PRESSING   (f = lambda)   root g = lambda, falling   -> SEPARATING (release: the force
//                                                          reaches zero, the arm leaves
//                                                          faster than the spring relaxes)
//                                                          or OUTSIDE when d_n = 0
//   SEPARATING (f = 0)        root g = phi, falling      -> OUTSIDE    (exit)
//                             root g = lambda, rising    -> PRESSING   (re-press)
// Each pair has two root slots; unused slots are the constant 1.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "softarm/model.hpp"
#include "softarm/plant/plant_config.hpp"
#include "softarm/plant/valve_lag.hpp"
#include "softarm/pressure_mapping.hpp"
#include "softarm/surface.hpp"

namespace softarm::plant {

enum class ContactMode : int { kOutside = 0, kPressing = 1, kSeparating = 2 };

struct ContactEvent {
  enum class Kind : int { kOnset = 0, kRelease = 1, kExit = 2, kRepress = 3 };
  double time = 0.0;  // [s], as located by the root finder
  Kind kind = Kind::kOnset;
  int frame = 0;      // arm frame 1..n
  int surface = 0;    // index into PlantConfig::surfaces
};

const char* toString(ContactEvent::Kind kind);  // "onset", "release", "exit", "repress"

// Contact quantities at a state, for outputs (under the current modes).
struct ContactOutputs {
  Eigen::Vector2d total_force = Eigen::Vector2d::Zero();  // on the whole arm [N]
  Eigen::Vector2d tip_force = Eigen::Vector2d::Zero();    // on frame n (the force sensor) [N]
  bool in_contact = false;                                // any pair PRESSING
  double penetration = 0.0;                               // max phi > 0 over pairs [m]
};

class PlantDynamics {
 public:
  explicit PlantDynamics(const PlantConfig& config);

  int n() const { return n_; }
  int stateSize() const { return 2 * n_; }  // [q, dq]
  int numPairs() const { return static_cast<int>(pair_frame_.size()); }
  int numRootFunctions() const { return 2 * numPairs(); }
  const Model& model() const { return model_; }
  Data& data() { return data_; }

  // The valve command held from time t on, clamped into [p_min, p_max] (2n
  // entries, finite; std::invalid_argument otherwise). t is not before the
  // last command's. Never allocates. Returns whether the held command changed
  // (then the right-hand side's time derivative jumps at t).
  bool setCommand(double t, const Eigen::Ref<const Eigen::VectorXd>& pressures);
  const Eigen::VectorXd& command() const { return valves_.command(); }
  void pressuresAt(double t, Eigen::Ref<Eigen::VectorXd> out) const { valves_.pressuresAt(t, out); }

  // ydot = f(t, y) in the current modes. Never allocates.
  void derivatives(double t, const double* y, double* ydot);

  // The 2 * numPairs() root functions of the current modes, and their directions
  // for CVodeSetRootDirection (+1 rising, -1 falling, 0 unused).
  void rootFunctions(const double* y, double* g);
  void rootDirections(int* directions) const;

  // Modes from the state alone (at the start): PRESSING where phi > 0 and
  // lambda > 0, SEPARATING where phi > 0 only, OUTSIDE elsewhere.
  void initializeModes(const double* y);

  // Mode switches for CVODE's rootsfound (one entry per root function) at time t;
  // each switch is appended to `events` (reserved by the caller). Returns the
  // number of switches.
  int applyRoots(double t, const int* roots_found, std::vector<ContactEvent>& events);

  ContactMode mode(int pair) const { return modes_[static_cast<size_t>(pair)]; }
  int pairFrame(int pair) const { return pair_frame_[static_cast<size_t>(pair)]; }
  int pairSurface(int pair) const { return pair_surface_[static_cast<size_t>(pair)]; }

  void contactOutputs(const double* y, ContactOutputs& out);
  // The same with the geometry at y already in data() (computeSegmentGeometry).
  void contactOutputsAtGeometry(const double* y, ContactOutputs& out);

  // Generalised friction force at (q, dq) alone (tests): sum_i J_ci^T f_i.
  const Eigen::VectorXd& frictionForce(const double* y);

 private:
  struct PairState {
    double phi = 0.0, lambda = 0.0;
    Eigen::Vector2d force = Eigen::Vector2d::Zero();  // on the arm, by the current mode
  };

  // Geometry, frame velocities and every pair's phi, lambda and force at y.
  void evaluate(const double* y, bool with_friction);
  // The same at the geometry already in data_; pressing_only skips the pairs
  // that exert no force (their phi, lambda are then stale).
  void evaluateAtGeometry(const Eigen::Ref<const Eigen::VectorXd>& dq, bool with_friction,
                          bool pressing_only);
  // Friction of the mass points into forces_ (velocities_ from evaluate()).
  void addFrictionForces();

  int n_;
  Model model_;
  Data data_;
  PressureMapping mapping_;  // only its torqueFromPressures (the one tau = alpha dp)
  ValveLag valves_;
  FrictionSettings friction_;
  ContactSettings contact_;
  std::vector<Surface> surfaces_;
  std::vector<int> pair_frame_, pair_surface_;
  std::vector<ContactMode> modes_;
  std::vector<PairState> pairs_;

  Eigen::VectorXd pressures_;    // (2n) p(t) scratch
  Eigen::Matrix2Xd velocities_;  // (2, n+1) frame velocities
  Eigen::Matrix2Xd forces_;      // (2, n+1) external forces at the frames
  Eigen::VectorXd tau_;          // (n) total generalised force
  Eigen::VectorXd tau_external_; // (n)
};

}  // namespace softarm::plant
