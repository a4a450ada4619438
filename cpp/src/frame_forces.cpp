#include "softarm/frame_forces.hpp"

#include <stdexcept>
#include <string>

#include "softarm/kinematics.hpp"

namespace softarm {
namespace {

inline double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}
inline Eigen::Vector2d perp(const Eigen::Vector2d& x) { return {-x.y(), x.x()}; }

void checkFrame(const Model& model, int frame) {
  if (frame < 0 || frame > model.n()) {
    throw std::out_of_range("frame " + std::to_string(frame) + " is not in [0, " +
                            std::to_string(model.n()) + "]");
  }
}

}  // namespace

const Eigen::VectorXd& frameJacobianTransposeTimesAtGeometry(const Model& model, Data& data,
                                                             int frame, const Eigen::Vector2d& f) {
  checkFrame(model, frame);
  const int n = model.n();
  // Segments at or beyond the frame do not move it.
  for (int j = frame; j < n; ++j) data.tau[j] = 0.0;
  double moment = 0.0;  // of f (at p_k) about p_{j+1}
  for (int j = frame - 1; j >= 0; --j) {
    data.tau[j] = data.t.col(j).dot(f) + moment;
    moment += cross(data.w.col(j), f);
  }
  return data.tau;
}

const Eigen::VectorXd& frameJacobianTransposeTimes(const Model& model, Data& data,
                                                   const Eigen::Ref<const Eigen::VectorXd>& q,
                                                   int frame, const Eigen::Vector2d& f) {
  checkFrame(model, frame);
  computeSegmentGeometry(model, data, q);
  return frameJacobianTransposeTimesAtGeometry(model, data, frame, f);
}

const Eigen::VectorXd& frameForcesTransposeTimesAtGeometry(
    const Model& model, Data& data, const Eigen::Ref<const Eigen::Matrix2Xd>& forces) {
  const int n = model.n();
  if (forces.cols() != n + 1) {
    throw std::invalid_argument("frameForcesTransposeTimes: forces must have " +
                                std::to_string(n + 1) + " columns, got " +
                                std::to_string(forces.cols()));
  }
  // Backward pass: F = sum of the forces at frames j+1..n, M = their moment
  // about p_{j+1}; tau_j = t_j . F + M. Stepping to j-1 adds the frame-j
  // force and moves the moment's pivot back by w_j.
  Eigen::Vector2d F = Eigen::Vector2d::Zero();
  double M = 0.0;
  for (int j = n - 1; j >= 0; --j) {
    if (j + 1 < n) M += cross(data.w.col(j + 1), F);  // pivot p_{j+2} -> p_{j+1}; F: frames > j+1
    F += forces.col(j + 1);
    data.tau[j] = data.t.col(j).dot(F) + M;
  }
  return data.tau;
}

void frameVelocitiesAtGeometry(const Model& model, const Data& data,
                               const Eigen::Ref<const Eigen::VectorXd>& dq,
                               Eigen::Ref<Eigen::Matrix2Xd> velocities) {
  const int n = model.n();
  velocities.col(0).setZero();
  double omega = 0.0;  // angular rate of frame j (sum of the dq before it)
  for (int j = 0; j < n; ++j) {
    velocities.col(j + 1) =
        velocities.col(j) + omega * perp(data.w.col(j)) + dq[j] * data.t.col(j);
    omega += dq[j];
  }
}

Eigen::MatrixXd frameJacobian(const Model& model, Data& data,
                              const Eigen::Ref<const Eigen::VectorXd>& q, int frame) {
  checkFrame(model, frame);
  computeSegmentGeometry(model, data, q);
  const int n = model.n();
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(2, n);
  for (int j = 0; j < frame; ++j) {
    J.col(j) = data.t.col(j) + perp(data.p.col(frame) - data.p.col(j + 1));
  }
  return J;
}

}  // namespace softarm
