// Dynamics of the PCC arm projected from the RPPR rigid robot (SPEC 2):
//   B(q) ddq + (C(q, dq) + D) dq + G(q) + K q = tau + J(q)^T f_ext.
//
// The O(n) products (biasProduct, jacobianTransposeTimes) are what the control
// laws use every tick; they never form B or C. The matrices are built from the
// same recursion a column at a time (O(n^2)) for the API and the tests.
#pragma once

#include <Eigen/Core>

#include "softarm/model.hpp"

namespace softarm {

// C(q, dq) v + B(q) a + G(q) in O(n), with C the Christoffel-symbol matrix of B.
const Eigen::VectorXd& biasProduct(const Model& model, Data& data,
                                   const Eigen::Ref<const Eigen::VectorXd>& q,
                                   const Eigen::Ref<const Eigen::VectorXd>& dq,
                                   const Eigen::Ref<const Eigen::VectorXd>& v,
                                   const Eigen::Ref<const Eigen::VectorXd>& a);

// The same two products at the geometry already in `data` (computeSegmentGeometry
// at q was called last), for callers that need both at one q in one tick.
const Eigen::VectorXd& biasProductAtGeometry(const Model& model, Data& data,
                                             const Eigen::Ref<const Eigen::VectorXd>& dq,
                                             const Eigen::Ref<const Eigen::VectorXd>& v,
                                             const Eigen::Ref<const Eigen::VectorXd>& a);
const Eigen::VectorXd& jacobianTransposeTimesAtGeometry(const Model& model, Data& data,
                                                        const Eigen::Vector2d& f);

// J(q)^T f for a force f at the end effector, in O(n).
const Eigen::VectorXd& jacobianTransposeTimes(const Model& model, Data& data,
                                              const Eigen::Ref<const Eigen::VectorXd>& q,
                                              const Eigen::Vector2d& f);

const Eigen::MatrixXd& inertiaMatrix(const Model& model, Data& data,
                                     const Eigen::Ref<const Eigen::VectorXd>& q);
const Eigen::MatrixXd& coriolisMatrix(const Model& model, Data& data,
                                      const Eigen::Ref<const Eigen::VectorXd>& q,
                                      const Eigen::Ref<const Eigen::VectorXd>& dq);
const Eigen::VectorXd& gravityVector(const Model& model, Data& data,
                                     const Eigen::Ref<const Eigen::VectorXd>& q);

// B, C, G and J at (q, dq) from one geometry pass, into data.B/C/G/J.
void computeAllTerms(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& dq);

// ddq of the full model (elastic and damping terms included), into data.ddq,
// dense: B formed (O(n^2)) and Cholesky-factored (O(n^3)). The reference for
// the O(n) articulated-body recursion (articulated_body.hpp), which computes
// the same ddq and is the faster one at every n measured so far.
const Eigen::VectorXd& forwardDynamics(const Model& model, Data& data,
                                       const Eigen::Ref<const Eigen::VectorXd>& q,
                                       const Eigen::Ref<const Eigen::VectorXd>& dq,
                                       const Eigen::Ref<const Eigen::VectorXd>& tau,
                                       const Eigen::Vector2d& f_ext = Eigen::Vector2d::Zero());
// The same at the geometry already in `data` (computeSegmentGeometry at q was
// called last): the plant's right-hand side forms its external forces on that
// geometry first and must not pay for it twice.
const Eigen::VectorXd& forwardDynamicsAtGeometry(const Model& model, Data& data,
                                                 const Eigen::Ref<const Eigen::VectorXd>& q,
                                                 const Eigen::Ref<const Eigen::VectorXd>& dq,
                                                 const Eigen::Ref<const Eigen::VectorXd>& tau,
                                                 const Eigen::Vector2d& f_ext = Eigen::Vector2d::Zero());

// tau that produces ddq, in O(n), into data.tau.
const Eigen::VectorXd& inverseDynamics(const Model& model, Data& data,
                                       const Eigen::Ref<const Eigen::VectorXd>& q,
                                       const Eigen::Ref<const Eigen::VectorXd>& dq,
                                       const Eigen::Ref<const Eigen::VectorXd>& ddq,
                                       const Eigen::Vector2d& f_ext = Eigen::Vector2d::Zero());

struct Energy {
  double kinetic = 0.0;
  double potential = 0.0;  // gravity (-sum mu_i g.p_i) plus elastic (q^T K q / 2)
};
Energy energy(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
              const Eigen::Ref<const Eigen::VectorXd>& dq);

}  // namespace softarm
