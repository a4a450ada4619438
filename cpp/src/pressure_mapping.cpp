#include "softarm/pressure_mapping.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "softarm/model.hpp"

namespace softarm {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void requireSize(Eigen::Index size, Eigen::Index n, const char* what) {
  if (size != n) {
    throw std::invalid_argument(std::string("PressureMapping::") + what + " has " +
                                std::to_string(size) + " entries, expected " +
                                std::to_string(n));
  }
}

double clampTo(double x, double lo, double hi) { return x > hi ? hi : (x < lo ? lo : x); }

}  // namespace

void validatePressureLimits(const PressureLimits& l) {
  if (l.alpha.size() < 1) throw InvalidParameter("alpha", "needs at least one segment");
  for (Eigen::Index i = 0; i < l.alpha.size(); ++i) {
    if (!(std::isfinite(l.alpha[i]) && l.alpha[i] > 0.0)) {
      throw InvalidParameter("alpha[" + std::to_string(i) + "]",
                             "must be finite and > 0, got " + std::to_string(l.alpha[i]));
    }
  }
  if (!std::isfinite(l.p_min)) throw InvalidParameter("p_min", "must be finite");
  if (!(std::isfinite(l.p_max) && l.p_max > l.p_min)) {
    throw InvalidParameter("p_max", "must be finite and > p_min (" + std::to_string(l.p_min) +
                                        "), got " + std::to_string(l.p_max));
  }
  if (!(std::isfinite(l.p_bias) && l.p_bias >= l.p_min && l.p_bias <= l.p_max)) {
    throw InvalidParameter("p_bias", "must be in [p_min, p_max], got " + std::to_string(l.p_bias));
  }
  if (!(std::isfinite(l.slew_rate) && l.slew_rate >= 0.0)) {
    throw InvalidParameter("slew_rate",
                           "must be finite and >= 0 (0 = off), got " + std::to_string(l.slew_rate));
  }
}

bool clampChamberPressures(const PressureLimits& limits, Eigen::Ref<Eigen::VectorXd> pressures) {
  bool changed = false;
  for (Eigen::Index j = 0; j < pressures.size(); ++j) {
    const double p = pressures[j];
    const double c = clampTo(p, limits.p_min, limits.p_max);  // NaN passes through
    changed = changed || c != p;  // NaN != NaN: a NaN counts as "changed"
    pressures[j] = c;
  }
  return changed;
}

PressureMapping::PressureMapping(const PressureLimits& limits, double dt)
    : limits_(limits), dt_(dt) {
  validatePressureLimits(limits_);
  if (!(std::isfinite(dt) && dt > 0.0)) {
    throw InvalidParameter("dt", "must be finite and > 0, got " + std::to_string(dt));
  }
  max_step_ = limits_.slew_rate > 0.0 ? limits_.slew_rate * dt_
                                      : std::numeric_limits<double>::infinity();
  const Eigen::Index n = limits_.alpha.size();
  pressures_ = Eigen::VectorXd::Constant(2 * n, limits_.p_bias);
  last_ = pressures_;
  saturated_ = Eigen::Array<bool, Eigen::Dynamic, 1>::Constant(n, false);
}

bool PressureMapping::slew(Eigen::Index j, double target) {
  const double lo = last_[j] - max_step_;
  const double hi = last_[j] + max_step_;
  const double p = clampTo(target, lo, hi);
  pressures_[j] = p;
  last_[j] = p;
  return p != target;
}

const Eigen::VectorXd& PressureMapping::map(const Eigen::Ref<const Eigen::VectorXd>& tau) {
  requireSize(tau.size(), saturated_.size(), "map: tau");
  const double span = limits_.p_max - limits_.p_min;
  for (Eigen::Index i = 0; i < tau.size(); ++i) {
    const Eigen::Index a = 2 * i, b = 2 * i + 1;
    if (!std::isfinite(tau[i])) {
      pressures_[a] = pressures_[b] = kNaN;
      saturated_[i] = true;
      continue;
    }
    double diff = tau[i] / limits_.alpha[i];  // p_a − p_b
    bool sat = false;
    if (diff > span) {
      diff = span;
      sat = true;
    } else if (diff < -span) {
      diff = -span;
      sat = true;
    }
    double pa = limits_.p_bias + 0.5 * diff;
    double pb = limits_.p_bias - 0.5 * diff;
    // Shift both chambers by the same amount: the differential, and with it
    // the torque, is kept; only the common-mode pressure moves.
    const double hi = std::max(pa, pb), lo = std::min(pa, pb);
    double shift = 0.0;
    if (hi > limits_.p_max) {
      shift = limits_.p_max - hi;
    } else if (lo < limits_.p_min) {
      shift = limits_.p_min - lo;
    }
    // The final clamp only removes rounding (|diff| <= span already).
    pa = clampTo(pa + shift, limits_.p_min, limits_.p_max);
    pb = clampTo(pb + shift, limits_.p_min, limits_.p_max);
    const bool slew_a = slew(a, pa);
    const bool slew_b = slew(b, pb);
    saturated_[i] = sat || slew_a || slew_b;
  }
  return pressures_;
}

const Eigen::VectorXd& PressureMapping::passThrough(
    const Eigen::Ref<const Eigen::VectorXd>& pressures) {
  requireSize(pressures.size(), pressures_.size(), "passThrough: pressures");
  for (Eigen::Index i = 0; i < saturated_.size(); ++i) {
    const Eigen::Index a = 2 * i, b = 2 * i + 1;
    if (!std::isfinite(pressures[a]) || !std::isfinite(pressures[b])) {
      pressures_[a] = pressures_[b] = kNaN;
      saturated_[i] = true;
      continue;
    }
    const double pa = clampTo(pressures[a], limits_.p_min, limits_.p_max);
    const double pb = clampTo(pressures[b], limits_.p_min, limits_.p_max);
    const bool clamped = pa != pressures[a] || pb != pressures[b];
    const bool slew_a = slew(a, pa);
    const bool slew_b = slew(b, pb);
    saturated_[i] = clamped || slew_a || slew_b;
  }
  return pressures_;
}

void PressureMapping::torqueFromPressures(const Eigen::Ref<const Eigen::VectorXd>& pressures,
                                          Eigen::Ref<Eigen::VectorXd> tau) const {
  requireSize(pressures.size(), pressures_.size(), "torqueFromPressures: pressures");
  requireSize(tau.size(), saturated_.size(), "torqueFromPressures: tau");
  for (Eigen::Index i = 0; i < tau.size(); ++i) {
    tau[i] = limits_.alpha[i] * (pressures[2 * i] - pressures[2 * i + 1]);
  }
}

void PressureMapping::reset(const Eigen::Ref<const Eigen::VectorXd>& pressures) {
  requireSize(pressures.size(), pressures_.size(), "reset: pressures");
  for (Eigen::Index j = 0; j < pressures.size(); ++j) {
    if (!std::isfinite(pressures[j])) {
      throw InvalidParameter("pressures[" + std::to_string(j) + "]", "is not finite");
    }
  }
  pressures_ = pressures;
  clampChamberPressures(limits_, pressures_);
  last_ = pressures_;
  saturated_.setConstant(false);
}

}  // namespace softarm
