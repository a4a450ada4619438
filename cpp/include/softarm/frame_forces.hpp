// Point forces anywhere on the arm's frames, mapped to generalised forces, and
// the frame velocities they need, all in O(n) from the segment geometry.
//
// Frame k (0..n) is the tip of segment k (frame 0 the fixed base). Its
// position Jacobian is J_k = dp_k/dq, with columns
//   dp_k/dq_j = t_j + S (p_k - p_{j+1})   for j < k,   0 for j >= k
// (0-based segments j; t_j = Data::t, S the +90 degree rotation). The tip
// Jacobian of kinematics.hpp is J_n. A force at a segment's mass point (the
// chord midpoint, (p_j + p_{j+1})/2) acts as half the force at each end frame,
// since the midpoint's Jacobian is (J_j + J_{j+1})/2.
//
// Used by the plant for contact at every segment tip and for the friction of
// the mass points on the plane. The *AtGeometry variants read the geometry
// already in `data` (computeSegmentGeometry at q called last) and allocate
// nothing.
#pragma once

#include <Eigen/Core>

#include "softarm/model.hpp"

namespace softarm {

// J_k(q)^T f for a force f at frame k in [0, n], into data.tau (frame 0: zero).
// Throws std::out_of_range for a bad k.
const Eigen::VectorXd& frameJacobianTransposeTimes(const Model& model, Data& data,
                                                   const Eigen::Ref<const Eigen::VectorXd>& q,
                                                   int frame, const Eigen::Vector2d& f);
const Eigen::VectorXd& frameJacobianTransposeTimesAtGeometry(const Model& model, Data& data,
                                                             int frame, const Eigen::Vector2d& f);

// sum_k J_k^T f_k for forces (2, n+1) at frames 0..n, into data.tau.
const Eigen::VectorXd& frameForcesTransposeTimesAtGeometry(
    const Model& model, Data& data, const Eigen::Ref<const Eigen::Matrix2Xd>& forces);

// Velocities J_k dq of frames 0..n into `velocities` (2, n+1).
void frameVelocitiesAtGeometry(const Model& model, const Data& data,
                               const Eigen::Ref<const Eigen::VectorXd>& dq,
                               Eigen::Ref<Eigen::Matrix2Xd> velocities);

// (2, n) J_k(q), formed column by column (tests and tools; not O(n)).
Eigen::MatrixXd frameJacobian(const Model& model, Data& data,
                              const Eigen::Ref<const Eigen::VectorXd>& q, int frame);

}  // namespace softarm
