// Kinematics of the PCC arm and of its augmented rigid (RPPR) robot.
//
// Every function takes q and recomputes the segment geometry into `data`;
// the geometry costs n sin/cos pairs. Results that are matrices are returned
// by const reference into `data` (valid until the next call on that Data).
#pragma once

#include <Eigen/Core>

#include "softarm/model.hpp"

namespace softarm {

// theta, p, w, t, u of Data at q (the basis of everything else).
void computeSegmentGeometry(const Model& model, Data& data,
                            const Eigen::Ref<const Eigen::VectorXd>& q);

// (n+1, 3): [x, y, theta] of frames 0..n in the world plane.
Eigen::MatrixX3d forwardKinematics(const Model& model, Data& data,
                                   const Eigen::Ref<const Eigen::VectorXd>& q);

// Position of frame n (the end effector).
Eigen::Vector2d tipPosition(const Model& model, Data& data,
                            const Eigen::Ref<const Eigen::VectorXd>& q);

// (2, n) end-effector position Jacobian J(q) = J_xi J_m.
const Eigen::MatrixXd& tipJacobian(const Model& model, Data& data,
                                   const Eigen::Ref<const Eigen::VectorXd>& q);

// dJ/dt dq, the velocity-product part of the tip acceleration.
Eigen::Vector2d tipJacobianDotTimesVelocity(const Model& model, Data& data,
                                            const Eigen::Ref<const Eigen::VectorXd>& q,
                                            const Eigen::Ref<const Eigen::VectorXd>& dq);

// (2, n) positions of the mass points (chord midpoints).
Eigen::Matrix2Xd massPointPositions(const Model& model, Data& data,
                                    const Eigen::Ref<const Eigen::VectorXd>& q);

// The augmented map xi = m(q) in R^{4n}, per segment [q/2, d, d, q/2] with
// d = L sin(q/2)/q, its Jacobian J_m (4n, n) and its time derivative.
Eigen::VectorXd augmentedMap(const Model& model, const Eigen::Ref<const Eigen::VectorXd>& q);
Eigen::MatrixXd augmentedJacobian(const Model& model,
                                  const Eigen::Ref<const Eigen::VectorXd>& q);
Eigen::MatrixXd augmentedJacobianDot(const Model& model,
                                     const Eigen::Ref<const Eigen::VectorXd>& q,
                                     const Eigen::Ref<const Eigen::VectorXd>& dq);

}  // namespace softarm
