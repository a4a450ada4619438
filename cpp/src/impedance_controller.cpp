#include "softarm/impedance_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "kinematics_internal.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/kinematics.hpp"

namespace softarm {
namespace {

void requireNonNegative(double x, const std::string& name) {
  if (!(std::isfinite(x) && x >= 0.0)) throw InvalidParameter(name, "must be finite and >= 0");
}

}  // namespace

void validate(const ImpedanceGains& g, int n) {
  for (int i = 0; i < 2; ++i) {
    requireNonNegative(g.stiffness[i], "stiffness[" + std::to_string(i) + "]");
  }
  for (int i = 0; i < 2; ++i) {
    requireNonNegative(g.damping[i], "damping[" + std::to_string(i) + "]");
  }
  requireNonNegative(g.integral_gain, "integral_gain");
  // An infinite limit means "no clamp"; NaN and negatives are errors.
  if (!(g.integral_limit >= 0.0)) throw InvalidParameter("integral_limit", "must be >= 0");
  if (g.posture.size() != 0 && g.posture.size() != n) {
    throw InvalidParameter("posture", "must have " + std::to_string(n) + " entries, got " +
                                          std::to_string(g.posture.size()));
  }
  for (Eigen::Index i = 0; i < g.posture.size(); ++i) {
    if (!std::isfinite(g.posture[i])) {
      throw InvalidParameter("posture[" + std::to_string(i) + "]", "must be finite");
    }
  }
  requireNonNegative(g.null_stiffness, "null_stiffness");
  requireNonNegative(g.null_damping, "null_damping");
}

ImpedanceController::ImpedanceController(int n, const ImpedanceGains& gains)
    : n_(n), tau_(Eigen::VectorXd::Zero(std::max(n, 0))),
      null_tau_(Eigen::VectorXd::Zero(std::max(n, 0))) {
  if (n < 1) throw InvalidParameter("n", "must be >= 1");
  gains_.posture = Eigen::VectorXd::Zero(n);
  setGains(gains);
}

void ImpedanceController::setGains(const ImpedanceGains& gains) {
  validate(gains, n_);
  // Field by field so the posture buffer keeps its size n (no reallocation).
  gains_.stiffness = gains.stiffness;
  gains_.damping = gains.damping;
  gains_.integral_gain = gains.integral_gain;
  gains_.integral_limit = gains.integral_limit;
  gains_.null_space = gains.null_space;
  if (gains.posture.size() == n_) {
    gains_.posture = gains.posture;
  } else {
    gains_.posture.setZero();
  }
  gains_.null_stiffness = gains.null_stiffness;
  gains_.null_damping = gains.null_damping;
  integral_ = std::clamp(integral_, -gains_.integral_limit, gains_.integral_limit);
}

const Eigen::VectorXd& ImpedanceController::compute(const Model& model, Data& data,
                                                    const Eigen::Ref<const Eigen::VectorXd>& q,
                                                    const Eigen::Ref<const Eigen::VectorXd>& dq,
                                                    const Eigen::Vector2d& x_d,
                                                    const Eigen::Vector2d& n_par, bool integrate,
                                                    double dt) {
  if (model.n() != n_ || q.size() != n_ || dq.size() != n_) {
    throw std::invalid_argument("ImpedanceController::compute: model, q and dq must have n = " +
                                std::to_string(n_) + " entries");
  }
  computeSegmentGeometry(model, data, q);
  detail::fillTipJacobian(model, data);  // O(n); J is reused by J dq and the null space
  const Eigen::MatrixXd& J = data.J;

  tip_ = data.p.col(n_);
  tip_velocity_.setZero();
  for (int j = 0; j < n_; ++j) tip_velocity_ += J.col(j) * dq[j];

  const Eigen::Vector2d error = x_d - tip_;
  if (integrate) {
    integral_ = std::clamp(integral_ + n_par.dot(error) * dt, -gains_.integral_limit,
                           gains_.integral_limit);
  }

  // C dq + G + K q. biasProductAtGeometry and jacobianTransposeTimesAtGeometry
  // both write data.tau, so the first result is copied out before the second.
  tau_ = biasProductAtGeometry(model, data, dq, dq, data.zeros);
  tau_.array() += model.stiffness().array() * q.array();

  force_ = gains_.stiffness.cwiseProduct(error) - gains_.damping.cwiseProduct(tip_velocity_) +
           (gains_.integral_gain * integral_) * n_par;
  tau_ += jacobianTransposeTimesAtGeometry(model, data, force_);

  if (!gains_.null_space) {
    null_tau_.setZero();
    return tau_;
  }
  // tau0 = K_p (posture - q) - D_p dq, projected: tau0 - J^T (J J^T)^-1 J tau0.
  null_tau_ = gains_.null_stiffness * (gains_.posture - q) - gains_.null_damping * dq;
  Eigen::Vector2d j_tau0 = Eigen::Vector2d::Zero();
  double m00 = 0.0, m01 = 0.0, m11 = 0.0;  // J J^T, accumulated column by column
  for (int j = 0; j < n_; ++j) {
    const double a = J(0, j), b = J(1, j);
    j_tau0 += J.col(j) * null_tau_[j];
    m00 += a * a;
    m01 += a * b;
    m11 += b * b;
  }
  const double trace = m00 + m11;
  const double det = m00 * m11 - m01 * m01;
  const double half = 0.5 * trace;
  const double eig_min = half - std::sqrt(std::max(0.0, half * half - det));
  const double floor = kNullSpaceEigenFloor * trace;
  const double lambda = eig_min < floor ? floor - eig_min : 0.0;
  const double r00 = m00 + lambda, r11 = m11 + lambda;
  const double rdet = r00 * r11 - m01 * m01;
  const Eigen::Vector2d y((r11 * j_tau0.x() - m01 * j_tau0.y()) / rdet,
                          (r00 * j_tau0.y() - m01 * j_tau0.x()) / rdet);
  for (int j = 0; j < n_; ++j) null_tau_[j] -= J.col(j).dot(y);
  tau_ += null_tau_;
  return tau_;
}

}  // namespace softarm
