#include "softarm/articulated_body.hpp"

#include "softarm/kinematics.hpp"

namespace softarm {

namespace {

inline Eigen::Vector2d perp(const Eigen::Vector2d& x) { return {-x.y(), x.x()}; }  // S x
inline double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Planar spatial quantities are (angular, linear) at a point of the world
// plane: a motion (alpha, a) with a the acceleration of that point, a wrench
// (n, f) with n the moment about that point. Moving the point by r maps a
// motion at P to P + r as X(r) = [[1, 0], [S r, 1]] and a wrench at P + r
// back to P as X(r)^T: (n, f) -> (n + r x f, f).
//
// The articulated inertia of everything distal of a frame, at the frame's
// origin: the symmetric [[a, b^T], [b, M]], W = IA A + pA for the wrench W the
// subtree needs to follow the frame's acceleration A.
struct ArticulatedInertia {
  double a = 0.0;
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  Eigen::Matrix2d M = Eigen::Matrix2d::Zero();

  // IA (alpha, lin): the wrench for a motion.
  void apply(double alpha, const Eigen::Vector2d& lin, double& n, Eigen::Vector2d& f) const {
    n = a * alpha + b.dot(lin);
    f = alpha * b + M * lin;
  }
  // IA <- X(r)^T IA X(r): the same subtree seen from a point r before.
  void shift(const Eigen::Vector2d& r) {
    const Eigen::Vector2d s = perp(r), Ms = M * s;
    a += 2.0 * b.dot(s) + s.dot(Ms);
    b += Ms;
  }
};

}  // namespace

const Eigen::VectorXd& articulatedBodyForwardDynamicsAtGeometry(
    const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
    const Eigen::Ref<const Eigen::VectorXd>& dq, const Eigen::Ref<const Eigen::VectorXd>& tau,
    const Eigen::Vector2d& f_ext) {
  const int n = model.n();
  const double* mu = model.masses().data();
  const double* inertia = model.inertias().data();
  const double* damping = model.damping().data();
  const double* stiffness = model.stiffness().data();
  const Eigen::Vector2d g = model.gravity();

  // Velocity-product acceleration of frame i+1 relative to frame i's motion
  // (the terms of bilinearKernel with v = dq, a = 0), needs theta_i's rate.
  double omega = 0.0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d w = data.w.col(i), t = data.t.col(i), u = data.u.col(i);
    data.aba_c.col(i) = -(omega * omega) * w + (2.0 * omega * dq[i]) * perp(t) + (dq[i] * dq[i]) * u;
    omega += dq[i];
  }

  // Backward: the articulated inertia and bias of the subtree beyond each
  // frame, eliminating ddq_i by its joint equation
  //   S_i . W_{i+1} + S_b . W_body = tau_i - d_i dq_i - k_i q_i,
  // with S_i = (1, t_i) at frame i+1 and S_b = (1/2, t_i/2) at the body's mass point.
  ArticulatedInertia IA;                      // beyond frame n: nothing,
  double pn = 0.0;                            // and the tip force,
  Eigen::Vector2d pf = -f_ext;                // which the subtree need not supply
  for (int i = n - 1; i >= 0; --i) {
    const Eigen::Vector2d w = data.w.col(i), t = data.t.col(i), c = data.aba_c.col(i);
    const Eigen::Vector2d half_w = 0.5 * w;
    // Bias wrench at frame i+1 (with its velocity product) and of the body.
    double cn;
    Eigen::Vector2d cf;
    IA.apply(0.0, c, cn, cf);
    cn += pn;
    cf += pf;
    const Eigen::Vector2d body_f = mu[i] * (0.5 * c - g);
    // IA S and M_body S_b, then U = X(w)^T IA S + X(w/2)^T M_body S_b.
    double sn;
    Eigen::Vector2d sf;
    IA.apply(1.0, t, sn, sf);
    const Eigen::Vector2d body_sf = (0.5 * mu[i]) * t;
    const double D = sn + t.dot(sf) + 0.25 * (inertia[i] + mu[i] * t.squaredNorm());
    const double Un = sn + cross(w, sf) + 0.5 * inertia[i] + cross(half_w, body_sf);
    const Eigen::Vector2d Uf = sf + body_sf;
    const double u = tau[i] - damping[i] * dq[i] - stiffness[i] * q[i] - (cn + t.dot(cf)) -
                     0.5 * t.dot(body_f);
    data.aba_U.col(i) << Un, Uf;
    data.aba_D[i] = D;
    data.aba_u[i] = u;
    // To frame i: shift the subtree, add the body, eliminate ddq_i.
    IA.shift(w);
    const Eigen::Vector2d s = perp(half_w);
    IA.a += inertia[i] + mu[i] * s.squaredNorm();
    IA.b += mu[i] * s;
    IA.M.diagonal().array() += mu[i];
    const double inv_d = 1.0 / D;
    IA.a -= Un * Un * inv_d;
    IA.b -= (Un * inv_d) * Uf;
    IA.M -= (inv_d * Uf) * Uf.transpose();
    const double k = u * inv_d;
    pn = cn + cross(w, cf) + cross(half_w, body_f) + k * Un;
    pf = cf + body_f + k * Uf;
  }

  // Forward: ddq_i from frame i's acceleration, then frame i+1's (the base is fixed).
  double alpha = 0.0;
  Eigen::Vector2d lin = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d U = data.aba_U.col(i).tail<2>();
    const double ddq = (data.aba_u[i] - data.aba_U(0, i) * alpha - U.dot(lin)) / data.aba_D[i];
    data.ddq[i] = ddq;
    lin += alpha * perp(data.w.col(i)) + ddq * data.t.col(i) + data.aba_c.col(i);
    alpha += ddq;
  }
  return data.ddq;
}

const Eigen::VectorXd& articulatedBodyForwardDynamics(
    const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
    const Eigen::Ref<const Eigen::VectorXd>& dq, const Eigen::Ref<const Eigen::VectorXd>& tau,
    const Eigen::Vector2d& f_ext) {
  computeSegmentGeometry(model, data, q);
  return articulatedBodyForwardDynamicsAtGeometry(model, data, q, dq, tau, f_ext);
}

}  // namespace softarm
