#include "softarm/torque_filter.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>
#include <string>

#include "softarm/model.hpp"

namespace softarm {
namespace {

void requirePositive(const Eigen::VectorXd& v, const char* name) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (!(std::isfinite(v[i]) && v[i] > 0.0)) {
      throw InvalidParameter(std::string(name) + "[" + std::to_string(i) + "]",
                             "must be finite and > 0, got " + std::to_string(v[i]));
    }
  }
}

void requireSize(Eigen::Index size, Eigen::Index n, const char* what) {
  if (size != n) {
    throw std::invalid_argument(std::string("TorqueFilter::") + what + " has " +
                                std::to_string(size) + " entries, expected " +
                                std::to_string(n));
  }
}

}  // namespace

TorqueFilter::TorqueFilter(const Eigen::VectorXd& omega_n, const Eigen::VectorXd& zeta, double dt)
    : omega_n_(omega_n), zeta_(zeta), dt_(dt) {
  if (omega_n.size() < 1) throw InvalidParameter("omega_n", "needs at least one segment");
  if (zeta.size() != omega_n.size()) {
    throw InvalidParameter("zeta", "has " + std::to_string(zeta.size()) + " entries, expected " +
                                       std::to_string(omega_n.size()) + " (one per segment)");
  }
  requirePositive(omega_n, "omega_n");
  requirePositive(zeta, "zeta");
  if (!(std::isfinite(dt) && dt > 0.0)) {
    throw InvalidParameter("dt", "must be finite and > 0, got " + std::to_string(dt));
  }
  const Eigen::Index n = omega_n.size();
  a11_.resize(n);
  a12_.resize(n);
  a21_.resize(n);
  a22_.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double w = omega_n[i];
    // Eigen's scaled-and-squared Padé exponential: accurate for any damping,
    // with no case split (the closed forms lose accuracy near ζ = 1).
    Eigen::Matrix2d a;
    a << 0.0, 1.0, -w * w, -2.0 * zeta[i] * w;
    const Eigen::Matrix2d e = (a * dt).exp();
    a11_[i] = e(0, 0);
    a12_[i] = e(0, 1);
    a21_[i] = e(1, 0);
    a22_[i] = e(1, 1);
  }
  y_ = Eigen::VectorXd::Zero(n);
  dy_ = Eigen::VectorXd::Zero(n);
}

const Eigen::VectorXd& TorqueFilter::step(const Eigen::Ref<const Eigen::VectorXd>& u) {
  requireSize(u.size(), y_.size(), "step: u");
  // ZOH input column: b_d = A⁻¹(A_d − I) b = (I − A_d) [1, 0]ᵀ, because
  // A [−1, 0]ᵀ = b = [0, ω²]ᵀ. So x_{k+1} = [u, 0] + A_d (x_k − [u, 0]): the
  // same system, written about the equilibrium for u, which keeps the DC gain
  // exactly 1 (a held input is reproduced to the last bit, no drift).
  for (Eigen::Index i = 0; i < y_.size(); ++i) {
    const double e = y_[i] - u[i];
    const double dy = dy_[i];
    y_[i] = u[i] + a11_[i] * e + a12_[i] * dy;
    dy_[i] = a21_[i] * e + a22_[i] * dy;
  }
  return y_;
}

void TorqueFilter::reset(const Eigen::Ref<const Eigen::VectorXd>& y0) {
  requireSize(y0.size(), y_.size(), "reset: y0");
  y_ = y0;
  dy_.setZero();
}

Eigen::Matrix2d TorqueFilter::discreteA(int i) const {
  Eigen::Matrix2d a;
  a << a11_[i], a12_[i], a21_[i], a22_[i];
  return a;
}

Eigen::Vector2d TorqueFilter::discreteB(int i) const { return {1.0 - a11_[i], -a21_[i]}; }

}  // namespace softarm
