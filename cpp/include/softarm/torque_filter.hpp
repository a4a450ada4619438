// Second-order low-pass on the commanded torque, one per segment (SPEC 3):
//
//   ÿ + 2 ζ ω_n ẏ + ω_n² y = ω_n² u
//
// discretised exactly for a zero-order-held input at the loop period dt:
// x = [y, ẏ], x_{k+1} = A_d x_k + b_d u_k with A_d = exp(A dt) (any damping:
// under, critical, over) and b_d = (I − A_d)[1, 0]ᵀ, the ZOH input column of
// this system. A_d is computed once in the constructor; step() is a few
// multiply-adds per segment and never allocates.
#pragma once

#include <Eigen/Core>

namespace softarm {

// The filter's parameters as read from config (controller.filter); the
// period comes from the loop rate.
struct TorqueFilterConfig {
  Eigen::VectorXd omega_n;  // ω_n > 0 per segment [rad/s]
  Eigen::VectorXd zeta;     // ζ > 0 per segment
};

class TorqueFilter {
 public:
  // omega_n > 0 [rad/s] and zeta > 0 per segment (same size), dt > 0 [s].
  // Throws InvalidParameter (a std::invalid_argument) naming the bad argument.
  TorqueFilter(const Eigen::VectorXd& omega_n, const Eigen::VectorXd& zeta, double dt);

  // Advances one period with u held over it; returns y at the next sample.
  // u must have n() entries (std::invalid_argument otherwise). A non-finite u
  // leaves the state non-finite until reset(): the caller faults on it.
  const Eigen::VectorXd& step(const Eigen::Ref<const Eigen::VectorXd>& u);

  // y = y0, ẏ = 0: the steady state for a held input u = y0 (so a filter
  // started at the current torque does not kick).
  void reset(const Eigen::Ref<const Eigen::VectorXd>& y0);

  const Eigen::VectorXd& output() const { return y_; }
  const Eigen::VectorXd& outputRate() const { return dy_; }
  int n() const { return static_cast<int>(y_.size()); }
  double dt() const { return dt_; }
  const Eigen::VectorXd& omegaN() const { return omega_n_; }
  const Eigen::VectorXd& zeta() const { return zeta_; }

  // The discrete system of segment i: A_d (2×2) and b_d (2).
  Eigen::Matrix2d discreteA(int i) const;
  Eigen::Vector2d discreteB(int i) const;

 private:
  Eigen::VectorXd omega_n_, zeta_;
  double dt_;
  // A_d = [a11 a12; a21 a22], one entry per segment (b_d follows from A_d).
  Eigen::VectorXd a11_, a12_, a21_, a22_;
  Eigen::VectorXd y_, dy_;
};

}  // namespace softarm
