#include "softarm/curvature_reference.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "softarm/model.hpp"

namespace softarm {
namespace {

void requireFinite(const Eigen::Ref<const Eigen::MatrixXd>& m, const char* name) {
  for (Eigen::Index j = 0; j < m.cols(); ++j) {
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      if (!std::isfinite(m(i, j))) {
        const std::string where = m.cols() == 1 ? "[" + std::to_string(i) + "]"
                                                : "[" + std::to_string(i) + ", " +
                                                      std::to_string(j) + "]";
        throw InvalidParameter(name + where, "is not finite");
      }
    }
  }
}

void requireOutputSize(Eigen::Index size, int n, const char* name) {
  if (size != n) {
    throw std::invalid_argument(std::string("CurvatureReference::evaluate: ") + name + " has " +
                                std::to_string(size) + " entries, expected " +
                                std::to_string(n));
  }
}

}  // namespace

CurvatureReference CurvatureReference::constant(const Eigen::VectorXd& q) {
  if (q.size() < 1) throw InvalidParameter("q", "needs at least one segment");
  requireFinite(q, "q");
  CurvatureReference r;
  r.kind_ = Kind::kConstant;
  r.n_ = static_cast<int>(q.size());
  r.value_ = q;
  return r;
}

CurvatureReference CurvatureReference::cosine(int n, double offset, double amplitude,
                                              double period) {
  if (n < 1) throw InvalidParameter("n", "needs at least one segment");
  return cosine(Eigen::VectorXd::Constant(n, offset), Eigen::VectorXd::Constant(n, amplitude),
                period);
}

CurvatureReference CurvatureReference::cosine(const Eigen::VectorXd& offset,
                                              const Eigen::VectorXd& amplitude, double period) {
  if (offset.size() < 1) throw InvalidParameter("offset", "needs at least one segment");
  if (amplitude.size() != offset.size()) {
    throw InvalidParameter("amplitude", "has " + std::to_string(amplitude.size()) +
                                            " entries, expected " +
                                            std::to_string(offset.size()));
  }
  requireFinite(offset, "offset");
  requireFinite(amplitude, "amplitude");
  if (!(std::isfinite(period) && period > 0.0)) {
    throw InvalidParameter("period", "must be finite and > 0, got " + std::to_string(period));
  }
  CurvatureReference r;
  r.kind_ = Kind::kCosine;
  r.n_ = static_cast<int>(offset.size());
  r.value_ = offset;
  r.amplitude_ = amplitude;
  r.period_ = period;
  return r;
}

CurvatureReference CurvatureReference::sampled(const Eigen::VectorXd& times,
                                               const Eigen::MatrixXd& values) {
  if (times.size() < 1) throw InvalidParameter("times", "needs at least one sample");
  if (values.rows() != times.size()) {
    throw InvalidParameter("values", "has " + std::to_string(values.rows()) +
                                         " rows (samples), expected " +
                                         std::to_string(times.size()) + " (one per time)");
  }
  if (values.cols() < 1) throw InvalidParameter("values", "needs at least one segment (column)");
  requireFinite(times, "times");
  requireFinite(values, "values");
  for (Eigen::Index k = 1; k < times.size(); ++k) {
    if (!(times[k] > times[k - 1])) {
      throw InvalidParameter("times[" + std::to_string(k) + "]",
                             "must be greater than the previous time (strictly increasing)");
    }
  }
  CurvatureReference r;
  r.kind_ = Kind::kSampled;
  r.n_ = static_cast<int>(values.cols());
  r.times_ = times;
  r.values_ = values;
  return r;
}

double CurvatureReference::maxAbs() const {
  switch (kind_) {
    case Kind::kConstant: return value_.cwiseAbs().maxCoeff();
    case Kind::kCosine: return (value_.cwiseAbs() + amplitude_.cwiseAbs()).maxCoeff();
    case Kind::kSampled: return values_.cwiseAbs().maxCoeff();
  }
  return 0.0;
}

double CurvatureReference::startTime() const {
  return kind_ == Kind::kSampled ? times_[0] : 0.0;
}

double CurvatureReference::endTime() const {
  switch (kind_) {
    case Kind::kConstant:
      return 0.0;
    case Kind::kCosine:
      return std::numeric_limits<double>::infinity();
    case Kind::kSampled:
      break;
  }
  return times_[times_.size() - 1];
}

void CurvatureReference::evaluate(double t, Eigen::Ref<Eigen::VectorXd> q,
                                  Eigen::Ref<Eigen::VectorXd> dq,
                                  Eigen::Ref<Eigen::VectorXd> ddq) const {
  requireOutputSize(q.size(), n_, "q");
  requireOutputSize(dq.size(), n_, "dq");
  requireOutputSize(ddq.size(), n_, "ddq");
  if (std::isnan(t)) {
    // A broken clock must not be hidden behind a plausible posture: NaN makes
    // the caller's finiteness check fail.
    const double nan = std::numeric_limits<double>::quiet_NaN();
    q.setConstant(nan);
    dq.setConstant(nan);
    ddq.setConstant(nan);
    return;
  }
  switch (kind_) {
    case Kind::kConstant:
      q = value_;
      dq.setZero();
      ddq.setZero();
      return;
    case Kind::kCosine: {
      const double w = 2.0 * kPi / period_;
      const double c = std::cos(w * t);
      const double s = std::sin(w * t);
      q = value_ - c * amplitude_;
      dq = (w * s) * amplitude_;
      ddq = (w * w * c) * amplitude_;
      return;
    }
    case Kind::kSampled:
      break;
  }
  ddq.setZero();
  const Eigen::Index count = times_.size();
  const double* begin = times_.data();
  // First sample strictly after t; the interval [t_k, t_{k+1}) holds t, so at
  // an interior sample time the slope of the interval that starts there is used.
  const Eigen::Index after = std::upper_bound(begin, begin + count, t) - begin;
  if (after == 0) {
    q = values_.row(0).transpose();
    dq.setZero();
    return;
  }
  if (after == count) {
    q = values_.row(count - 1).transpose();
    dq.setZero();
    return;
  }
  const Eigen::Index k = after - 1;
  const double h = times_[after] - times_[k];
  const double s = (t - times_[k]) / h;
  dq = (values_.row(after) - values_.row(k)).transpose() / h;
  q = ((1.0 - s) * values_.row(k) + s * values_.row(after)).transpose();
}

}  // namespace softarm
