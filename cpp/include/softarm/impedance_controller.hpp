// Cartesian impedance law of the surface-following task (notes Eq. 1, SPEC 3):
//
//   tau = J^T (K_c (x_d - x) - D_c J dq) + C(q, dq) dq + G(q) + K q
//         + I_c J^T n_par s,            s = integral of n_par^T (x_d - x) dt
//         [+ N (K_p (posture - q) - D_p dq),  N = I - J^T (J J^T)^-1 J]
//
// x is the end-effector position of the controller's (nominal) model at q.
// K_c, D_c are diagonal; the tangential integral s is a scalar, accumulated
// only while exploring (compute(..., integrate = true, dt)) by explicit Euler
// with this tick's error before the law is evaluated, and clamped to
// |s| <= integral_limit (anti-windup). With integrate = false s is held, and
// its term still acts along the n_par passed in (zero while approaching, the
// arrival tangent once arrived).
//
// The optional null-space posture term (off by default) stiffens the n - 2
// directions the Cartesian law leaves to the arm's own damping. Near a
// kinematic singularity (e.g. the straight arm, where J has rank 1) J J^T is
// regularised: its smallest eigenvalue is lifted to at least
// kNullSpaceEigenFloor * trace(J J^T) by adding a multiple of I (continuous in
// q; J^T (J J^T + lambda I)^-1 J has eigenvalues in [0, 1], so the term stays
// bounded and only leaks partly into the task space near the singularity).
//
// Cost O(n): one segment-geometry pass, J from it, the O(n) bias product for
// C dq + G and one O(n) J^T product for the whole Cartesian force. compute()
// never allocates (buffers are sized in the constructor).
#pragma once

#include <Eigen/Core>

#include "softarm/model.hpp"

namespace softarm {

struct ImpedanceGains {
  Eigen::Vector2d stiffness = Eigen::Vector2d::Zero();  // K_c diagonal [N/m], >= 0
  Eigen::Vector2d damping = Eigen::Vector2d::Zero();    // D_c diagonal [N s/m], >= 0
  double integral_gain = 0.0;   // I_c [N/(m s)], >= 0
  double integral_limit = 0.05; // clamp of |s| [m s], >= 0
  bool null_space = false;      // add the null-space posture term
  Eigen::VectorXd posture;      // (n) [rad]; empty = zeros
  double null_stiffness = 0.0;  // K_p [N m/rad], >= 0
  double null_damping = 0.0;    // D_p [N m s/rad], >= 0
};

// Throws InvalidParameter naming the first bad field ("stiffness[1]", "posture", ...).
void validate(const ImpedanceGains& gains, int n);

class ImpedanceController {
 public:
  static constexpr double kNullSpaceEigenFloor = 1e-6;

  ImpedanceController(int n, const ImpedanceGains& gains);

  // tau of the law at (q, dq) for the references of this tick; a reference
  // into the controller, valid until the next call. model.n(), q and dq must
  // match n (std::invalid_argument otherwise: a wiring error, not a runtime
  // condition). `data` is the model's workspace and is overwritten.
  const Eigen::VectorXd& compute(const Model& model, Data& data,
                                 const Eigen::Ref<const Eigen::VectorXd>& q,
                                 const Eigen::Ref<const Eigen::VectorXd>& dq,
                                 const Eigen::Vector2d& x_d, const Eigen::Vector2d& n_par,
                                 bool integrate, double dt);

  // Replaces the gains (validated; the integral is kept, re-clamped to the new limit).
  void setGains(const ImpedanceGains& gains);
  const ImpedanceGains& gains() const { return gains_; }
  int n() const { return n_; }

  double integral() const { return integral_; }  // s [m s]
  void resetIntegral() { integral_ = 0.0; }

  // Of the last compute():
  const Eigen::VectorXd& torque() const { return tau_; }
  const Eigen::Vector2d& tip() const { return tip_; }                  // x
  const Eigen::Vector2d& tipVelocity() const { return tip_velocity_; } // J dq
  // K_c (x_d - x) - D_c J dq + I_c n_par s: the force J^T maps to torque.
  const Eigen::Vector2d& cartesianForce() const { return force_; }
  const Eigen::VectorXd& nullSpaceTorque() const { return null_tau_; }  // zero when off

 private:
  int n_;
  ImpedanceGains gains_;
  double integral_ = 0.0;
  Eigen::VectorXd tau_;
  Eigen::VectorXd null_tau_;
  Eigen::Vector2d tip_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d tip_velocity_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d force_ = Eigen::Vector2d::Zero();
};

}  // namespace softarm
