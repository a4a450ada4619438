// Curvature control (SPEC 3, notes Fig. 7):
//
//   τ = K q̄ + D q̄̇ + C(q, q̇) q̄̇ + B(q) q̄̈ + G(q) + I_q ∫ (q̄ − q) dt
//
// Substituted into the dynamics this leaves a PID on the curvature error whose
// proportional and derivative gains are the arm's own K and D (notes Fig. 8),
// so I_q is the only gain to tune: it removes the error that the model
// mismatch leaves. The dynamics terms come from biasProduct (O(n), no B or C
// formed); the integral is clamped per segment (anti-windup).
#pragma once

#include <Eigen/Core>

#include "softarm/model.hpp"

namespace softarm {

struct CurvatureGains {
  Eigen::VectorXd integral_gain;   // I_q diagonal, >= 0 [N m / (rad s)]
  Eigen::VectorXd integral_limit;  // clamp of the integral state ∫(q̄ − q)dt, >= 0 [rad s]
};

class CurvatureController {
 public:
  // Throws InvalidParameter (a std::invalid_argument) naming the bad gain.
  CurvatureController(int n, const CurvatureGains& gains);

  // τ for the current state and reference. With `integrate` the integral state
  // first advances by (q̄ − q) dt (rectangle rule at the current error) and is
  // clamped to ±integral_limit; without it the integral is frozen (FAULT, HOLD,
  // or while the actuators saturate). The model's n and every input's size
  // must equal n() (std::invalid_argument otherwise); dt must be finite and
  // >= 0 when integrating. Never allocates.
  const Eigen::VectorXd& compute(const Model& model, Data& data,
                                 const Eigen::Ref<const Eigen::VectorXd>& q,
                                 const Eigen::Ref<const Eigen::VectorXd>& dq,
                                 const Eigen::Ref<const Eigen::VectorXd>& q_ref,
                                 const Eigen::Ref<const Eigen::VectorXd>& dq_ref,
                                 const Eigen::Ref<const Eigen::VectorXd>& ddq_ref, bool integrate,
                                 double dt);

  int n() const { return n_; }
  const CurvatureGains& gains() const { return gains_; }
  const Eigen::VectorXd& torque() const { return tau_; }  // the last compute()
  const Eigen::VectorXd& integral() const { return integral_; }
  void resetIntegral() { integral_.setZero(); }
  // Sets the integral state (bumpless transfer, tests), clamped to the limits.
  void setIntegral(const Eigen::Ref<const Eigen::VectorXd>& value);

 private:
  int n_;
  CurvatureGains gains_;
  Eigen::VectorXd integral_;
  Eigen::VectorXd tau_;
};

}  // namespace softarm
