#include "softarm/kinematics.hpp"

#include <cmath>

#include "kinematics_internal.hpp"
#include "softarm/pcc_series.hpp"

namespace softarm {
namespace {

inline Eigen::Vector2d rotate(double c, double s, double x, double y) {
  return {c * x - s * y, s * x + c * y};
}

// d_i(q) = L sin(q/2)/q = (L/2) sinc(q/2), with its first two derivatives.
struct HalfChord {
  double d, d1, d2;
};
inline HalfChord halfChord(double length, double q) {
  const Derivatives3 s = sincDerivatives(0.5 * q);
  return {0.5 * length * s.f, 0.25 * length * s.d1, 0.125 * length * s.d2};
}

}  // namespace

void computeSegmentGeometry(const Model& model, Data& data,
                            const Eigen::Ref<const Eigen::VectorXd>& q) {
  const int n = model.n();
  const Eigen::Vector3d& base = model.base();
  data.theta[0] = base[2];
  data.p.col(0) = base.head<2>();
  // (c, s) = (cos, sin) of theta_i, carried from frame to frame by the segment's
  // own rotation: sin q = q sinc(q), cos q = 1 - q versc(q) come with the series
  // for free, so only the base needs a sincos (an error of a few ulp per
  // segment, like the sum that forms theta itself).
  double c = std::cos(base[2]), s = std::sin(base[2]);
  for (int i = 0; i < n; ++i) {
    const double L = model.lengths()[i];
    const Derivatives3 a = sincDerivatives(q[i]);
    const Derivatives3 b = verscDerivatives(q[i]);
    // Tip of segment i in frame i-1 is L [sinc, versc] (the notes' T matrix).
    data.w.col(i) = rotate(c, s, L * a.f, L * b.f);
    data.t.col(i) = rotate(c, s, L * a.d1, L * b.d1);
    data.u.col(i) = rotate(c, s, L * a.d2, L * b.d2);
    data.p.col(i + 1) = data.p.col(i) + data.w.col(i);
    data.theta[i + 1] = data.theta[i] + q[i];
    const double sin_q = q[i] * a.f, cos_q = 1.0 - q[i] * b.f;
    const double c_next = c * cos_q - s * sin_q;
    s = s * cos_q + c * sin_q;
    c = c_next;
  }
}

Eigen::MatrixX3d forwardKinematics(const Model& model, Data& data,
                                   const Eigen::Ref<const Eigen::VectorXd>& q) {
  computeSegmentGeometry(model, data, q);
  Eigen::MatrixX3d frames(model.n() + 1, 3);
  frames.col(0) = data.p.row(0).transpose();
  frames.col(1) = data.p.row(1).transpose();
  frames.col(2) = data.theta;
  return frames;
}

Eigen::Vector2d tipPosition(const Model& model, Data& data,
                            const Eigen::Ref<const Eigen::VectorXd>& q) {
  computeSegmentGeometry(model, data, q);
  return data.p.col(model.n());
}

namespace detail {
void fillTipJacobian(const Model& model, Data& data) {
  const int n = model.n();
  const Eigen::Vector2d tip = data.p.col(n);
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector2d r = tip - data.p.col(j + 1);
    data.J(0, j) = data.t(0, j) - r.y();
    data.J(1, j) = data.t(1, j) + r.x();
  }
}
}  // namespace detail

const Eigen::MatrixXd& tipJacobian(const Model& model, Data& data,
                                   const Eigen::Ref<const Eigen::VectorXd>& q) {
  computeSegmentGeometry(model, data, q);
  detail::fillTipJacobian(model, data);
  return data.J;
}

Eigen::Vector2d tipJacobianDotTimesVelocity(const Model& model, Data& data,
                                            const Eigen::Ref<const Eigen::VectorXd>& q,
                                            const Eigen::Ref<const Eigen::VectorXd>& dq) {
  computeSegmentGeometry(model, data, q);
  // Second variation of p_n along (dq, dq): the bilinear recursion with a = 0.
  Eigen::Vector2d acc = Eigen::Vector2d::Zero();
  double omega = 0.0;  // theta_{i-1} rate
  for (int i = 0; i < model.n(); ++i) {
    const Eigen::Vector2d w = data.w.col(i), t = data.t.col(i), u = data.u.col(i);
    const Eigen::Vector2d St(-t.y(), t.x());
    acc += -omega * omega * w + 2.0 * omega * dq[i] * St + u * dq[i] * dq[i];
    omega += dq[i];
  }
  return acc;
}

Eigen::Matrix2Xd massPointPositions(const Model& model, Data& data,
                                    const Eigen::Ref<const Eigen::VectorXd>& q) {
  computeSegmentGeometry(model, data, q);
  const int n = model.n();
  return 0.5 * (data.p.leftCols(n) + data.p.rightCols(n));
}

Eigen::VectorXd augmentedMap(const Model& model, const Eigen::Ref<const Eigen::VectorXd>& q) {
  const int n = model.n();
  Eigen::VectorXd xi(4 * n);
  for (int i = 0; i < n; ++i) {
    const HalfChord h = halfChord(model.lengths()[i], q[i]);
    xi.segment<4>(4 * i) << 0.5 * q[i], h.d, h.d, 0.5 * q[i];
  }
  return xi;
}

Eigen::MatrixXd augmentedJacobian(const Model& model,
                                  const Eigen::Ref<const Eigen::VectorXd>& q) {
  const int n = model.n();
  Eigen::MatrixXd Jm = Eigen::MatrixXd::Zero(4 * n, n);
  for (int i = 0; i < n; ++i) {
    const HalfChord h = halfChord(model.lengths()[i], q[i]);
    Jm.block<4, 1>(4 * i, i) << 0.5, h.d1, h.d1, 0.5;
  }
  return Jm;
}

Eigen::MatrixXd augmentedJacobianDot(const Model& model,
                                     const Eigen::Ref<const Eigen::VectorXd>& q,
                                     const Eigen::Ref<const Eigen::VectorXd>& dq) {
  const int n = model.n();
  Eigen::MatrixXd dJm = Eigen::MatrixXd::Zero(4 * n, n);
  for (int i = 0; i < n; ++i) {
    const HalfChord h = halfChord(model.lengths()[i], q[i]);
    dJm.block<4, 1>(4 * i, i) << 0.0, h.d2 * dq[i], h.d2 * dq[i], 0.0;
  }
  return dJm;
}

}  // namespace softarm
