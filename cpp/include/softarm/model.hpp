// The planar piecewise-constant-curvature arm (SPEC section 2).
//
// Pinocchio's split: `Model` holds the constant parameters of the arm and is
// validated once at construction; `Data` is the mutable workspace the
// algorithms write into, sized once for a model so that no algorithm
// allocates after construction. Algorithms are free functions over the two
// (kinematics.hpp, dynamics.hpp).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <stdexcept>
#include <string>

namespace softarm {

// Thrown for an invalid parameter; `what()` starts with the parameter's name.
class InvalidParameter : public std::invalid_argument {
 public:
  InvalidParameter(const std::string& parameter, const std::string& problem)
      : std::invalid_argument(parameter + ": " + problem), parameter_(parameter) {}
  const std::string& parameter() const { return parameter_; }

 private:
  std::string parameter_;
};

struct ModelParameters {
  Eigen::VectorXd lengths;    // L_i > 0 [m]
  Eigen::VectorXd masses;     // mu_i > 0 [kg], at the midpoint of the chord
  Eigen::VectorXd stiffness;  // k_i >= 0 [N m / rad]
  Eigen::VectorXd damping;    // d_i >= 0 [N m s / rad]
  Eigen::VectorXd inertias;   // I_i >= 0 [kg m^2] about the mass point; empty = zeros
  Eigen::Vector2d gravity = Eigen::Vector2d::Zero();  // in the world plane [m/s^2]
  Eigen::Vector3d base = Eigen::Vector3d::Zero();     // x0, y0, theta0 of frame 0
};

class Model {
 public:
  // Validates every parameter; throws InvalidParameter naming the first bad one.
  explicit Model(const ModelParameters& parameters);

  int n() const { return n_; }
  const Eigen::VectorXd& lengths() const { return p_.lengths; }
  const Eigen::VectorXd& masses() const { return p_.masses; }
  const Eigen::VectorXd& stiffness() const { return p_.stiffness; }
  const Eigen::VectorXd& damping() const { return p_.damping; }
  const Eigen::VectorXd& inertias() const { return p_.inertias; }
  const Eigen::Vector2d& gravity() const { return p_.gravity; }
  const Eigen::Vector3d& base() const { return p_.base; }
  const ModelParameters& parameters() const { return p_; }

  Eigen::MatrixXd stiffnessMatrix() const;  // K = diag(k)
  Eigen::MatrixXd dampingMatrix() const;    // D = diag(d)

 private:
  ModelParameters p_;
  int n_ = 0;
};

// Workspace of the algorithms. Every buffer is sized in the constructor.
struct Data {
  explicit Data(const Model& model);

  // Kinematics at the last q (computeSegmentGeometry).
  Eigen::VectorXd theta;   // (n+1) absolute frame angles theta_0..theta_n
  Eigen::Matrix2Xd p;      // (2, n+1) frame origins p_0..p_n
  Eigen::Matrix2Xd w;      // (2, n) p_i - p_{i-1}: R(theta_{i-1}) r_i(q_i)
  Eigen::Matrix2Xd t;      // (2, n) R(theta_{i-1}) dr_i/dq_i
  Eigen::Matrix2Xd u;      // (2, n) R(theta_{i-1}) d2r_i/dq_i^2

  // Recursion scratch.
  Eigen::Matrix2Xd acc;    // (2, n+1) frame "accelerations" of the bilinear recursion
  Eigen::Matrix2Xd force;  // (2, n) force on each mass point
  Eigen::VectorXd moment;  // (n) moment on each mass link

  // Articulated-body forward dynamics (articulated_body.hpp), per segment i:
  Eigen::Matrix3Xd aba_U;  // (3, n) coupling of ddq_i to frame i's acceleration (angular, x, y)
  Eigen::VectorXd aba_D;   // (n) articulated inertia along the joint
  Eigen::VectorXd aba_u;   // (n) joint force left after the subtree's bias
  Eigen::Matrix2Xd aba_c;  // (2, n) velocity-product acceleration of frame i+1 over frame i

  // Outputs of the matrix-forming algorithms.
  Eigen::MatrixXd B;       // (n, n)
  Eigen::MatrixXd C;       // (n, n)
  Eigen::VectorXd G;       // (n)
  Eigen::MatrixXd J;       // (2, n)
  Eigen::VectorXd tau;     // (n) result of the O(n) products
  Eigen::VectorXd rhs;     // (n) forward-dynamics right-hand side
  Eigen::VectorXd ddq;     // (n) forward-dynamics result
  Eigen::VectorXd zeros;   // (n) all zero, never written
  Eigen::VectorXd unit;    // (n) scratch unit vector for column-wise matrix assembly
  Eigen::LLT<Eigen::MatrixXd> llt;
};

}  // namespace softarm
