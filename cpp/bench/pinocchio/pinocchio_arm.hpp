// softarm's arm as Pinocchio sees it: the augmented RPPR rigid chain of SPEC 2
// built as a pinocchio::Model, and the same quantities softarm's core computes
// (xi = m(q), J_m, Jdot_m; C v + B a + G; B, C, G, J), obtained the way a
// Pinocchio user would: RNEA, CRBA, the Coriolis matrix, generalized gravity and
// a frame Jacobian on the rigid chain, projected to q through m(q).
//
// This is the same-run reference of `softarm bench --pinocchio` (issue 15). It
// shares nothing with softarm's algorithms but the parameters it is built
// from: m(q) and its derivatives are implemented here again on purpose, so
// that the agreement check (agreement.hpp) compares two independent results.
//
// Same split as the core: PinocchioArm is constant, PinocchioArmData the
// workspace sized once, the algorithms free functions over the two. The
// Pinocchio objects themselves stay inside pinocchio_arm.cpp (Chain,
// Workspace): its headers cost minutes of compile time per file that
// includes them, and only that file needs them.
#pragma once

#include <Eigen/Core>
#include <memory>

#include "softarm/model.hpp"

namespace softarm::pinref {

struct Chain;      // the pinocchio::Model pair (pinocchio_arm.cpp)
struct Workspace;  // their pinocchio::Data

const char* pinocchioVersion();

struct PinocchioArm {
  // Builds the chain of `model`: per segment a revolute joint about z (q_i/2),
  // a prismatic joint along its x (d_i), the segment's body (point mass mu_i
  // with rotational inertia I_i about z) at the end of that joint, a second
  // prismatic (d_i) and a second revolute (q_i/2); frame 0 at `base`, a "tip"
  // frame at the end of the last joint. `mass_scale` multiplies every mass
  // (1 except in the test that shows a wrong chain fails the check).
  explicit PinocchioArm(const Model& model, double mass_scale = 1.0);
  ~PinocchioArm();

  int n = 0;
  Eigen::VectorXd lengths;
  // with the arm's in-plane gravity, and the same with gravity 0 (RNEA's
  // second pass); the tip frame's index
  std::unique_ptr<const Chain> chain;
};

struct PinocchioArmData {
  explicit PinocchioArmData(const PinocchioArm& arm);
  ~PinocchioArmData();

  std::unique_ptr<Workspace> work;

  // The augmented map at the last q: xi = m(q) (4n) and J_m, Jdot_m, which are
  // block diagonal with one 4-column per segment, kept as (4, n) columns.
  Eigen::VectorXd xi;
  Eigen::Matrix4Xd jm;     // column i: d xi_i / d q_i = [1/2, d', d', 1/2]
  Eigen::Matrix4Xd jmdot;  // column i: [0, d'' dq_i, d'' dq_i, 0]

  // Rigid-chain vectors (4n) of the bias product.
  Eigen::VectorXd xi_rate, sum_rate, diff_rate, xi_acc, rigid_zero, rigid_tau;
  Eigen::Matrix<double, 6, Eigen::Dynamic> frame_jacobian;  // (6, 4n), LOCAL_WORLD_ALIGNED

  // Results in q coordinates.
  Eigen::MatrixXd B, C;  // (n, n)
  Eigen::VectorXd G;     // (n)
  Eigen::MatrixXd J;     // (2, n)
  Eigen::VectorXd tau;   // (n) C(q, dq) v + B a + G
};

// xi = m(q), J_m and (with dq) Jdot_m into data.
void augmentedMap(const PinocchioArm& arm, PinocchioArmData& data,
                  const Eigen::Ref<const Eigen::VectorXd>& q);
void augmentedMapDot(const PinocchioArm& arm, PinocchioArmData& data,
                     const Eigen::Ref<const Eigen::VectorXd>& dq);

// C(q, dq) v + B(q) a + G(q) through two RNEA passes; into data.tau.
const Eigen::VectorXd& biasProduct(const PinocchioArm& arm, PinocchioArmData& data,
                                   const Eigen::Ref<const Eigen::VectorXd>& q,
                                   const Eigen::Ref<const Eigen::VectorXd>& dq,
                                   const Eigen::Ref<const Eigen::VectorXd>& v,
                                   const Eigen::Ref<const Eigen::VectorXd>& a);

// The single terms and all four together, into data.B / C / G / J.
void inertiaMatrix(const PinocchioArm& arm, PinocchioArmData& data,
                   const Eigen::Ref<const Eigen::VectorXd>& q);
void coriolisMatrix(const PinocchioArm& arm, PinocchioArmData& data,
                    const Eigen::Ref<const Eigen::VectorXd>& q,
                    const Eigen::Ref<const Eigen::VectorXd>& dq);
void gravityVector(const PinocchioArm& arm, PinocchioArmData& data,
                   const Eigen::Ref<const Eigen::VectorXd>& q);
void tipJacobian(const PinocchioArm& arm, PinocchioArmData& data,
                 const Eigen::Ref<const Eigen::VectorXd>& q);
void computeAllTerms(const PinocchioArm& arm, PinocchioArmData& data,
                     const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& dq);

}  // namespace softarm::pinref
