#include "softarm/curvature_controller.hpp"

#include <cmath>
#include <string>

#include "softarm/dynamics.hpp"

namespace softarm {
namespace {

void requireGain(const Eigen::VectorXd& v, int n, const char* name, bool allow_infinite) {
  if (v.size() != n) {
    throw InvalidParameter(name, "has " + std::to_string(v.size()) + " entries, expected " +
                                     std::to_string(n) + " (one per segment)");
  }
  for (int i = 0; i < n; ++i) {
    const bool ok = v[i] >= 0.0 && (allow_infinite || std::isfinite(v[i]));
    if (!ok) {
      throw InvalidParameter(std::string(name) + "[" + std::to_string(i) + "]",
                             std::string("must be ") + (allow_infinite ? "" : "finite and ") +
                                 ">= 0, got " + std::to_string(v[i]));
    }
  }
}

void requireSize(Eigen::Index size, int n, const char* name) {
  if (size != n) {
    throw std::invalid_argument(std::string("CurvatureController::compute: ") + name + " has " +
                                std::to_string(size) + " entries, expected " +
                                std::to_string(n));
  }
}

}  // namespace

CurvatureController::CurvatureController(int n, const CurvatureGains& gains)
    : n_(n), gains_(gains) {
  if (n < 1) throw InvalidParameter("n", "needs at least one segment");
  requireGain(gains_.integral_gain, n, "integral_gain", false);
  // An infinite limit means "no clamp", which is meaningful for analysis runs.
  requireGain(gains_.integral_limit, n, "integral_limit", true);
  integral_ = Eigen::VectorXd::Zero(n);
  tau_ = Eigen::VectorXd::Zero(n);
}

void CurvatureController::setIntegral(const Eigen::Ref<const Eigen::VectorXd>& value) {
  if (value.size() != n_) {
    throw InvalidParameter("integral", "has " + std::to_string(value.size()) +
                                           " entries, expected " + std::to_string(n_));
  }
  for (int i = 0; i < n_; ++i) {
    if (!std::isfinite(value[i])) {
      throw InvalidParameter("integral[" + std::to_string(i) + "]", "is not finite");
    }
  }
  integral_ = value.cwiseMax(-gains_.integral_limit).cwiseMin(gains_.integral_limit);
}

const Eigen::VectorXd& CurvatureController::compute(
    const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
    const Eigen::Ref<const Eigen::VectorXd>& dq, const Eigen::Ref<const Eigen::VectorXd>& q_ref,
    const Eigen::Ref<const Eigen::VectorXd>& dq_ref,
    const Eigen::Ref<const Eigen::VectorXd>& ddq_ref, bool integrate, double dt) {
  requireSize(model.n(), n_, "model");
  requireSize(q.size(), n_, "q");
  requireSize(dq.size(), n_, "dq");
  requireSize(q_ref.size(), n_, "q_ref");
  requireSize(dq_ref.size(), n_, "dq_ref");
  requireSize(ddq_ref.size(), n_, "ddq_ref");
  if (integrate) {
    if (!(std::isfinite(dt) && dt >= 0.0)) {
      throw std::invalid_argument("CurvatureController::compute: dt must be finite and >= 0");
    }
    for (int i = 0; i < n_; ++i) {
      const double next = integral_[i] + (q_ref[i] - q[i]) * dt;
      // A non-finite error (bad estimate) must not poison the integral for the
      // rest of the run: τ goes non-finite through the other terms anyway and
      // the daemon faults on it; the integral keeps its last good value.
      if (std::isfinite(next)) {
        const double lim = gains_.integral_limit[i];
        integral_[i] = next > lim ? lim : (next < -lim ? -lim : next);
      }
    }
  }
  // C(q, q̇) q̄̇ + B(q) q̄̈ + G(q) in O(n).
  const Eigen::VectorXd& bias = biasProduct(model, data, q, dq, dq_ref, ddq_ref);
  tau_ = bias + model.stiffness().cwiseProduct(q_ref) + model.damping().cwiseProduct(dq_ref) +
         gains_.integral_gain.cwiseProduct(integral_);
  return tau_;
}

}  // namespace softarm
