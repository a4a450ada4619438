#include "softarm/dynamics.hpp"

#include "kinematics_internal.hpp"
#include "softarm/kinematics.hpp"

namespace softarm {

namespace {

inline Eigen::Vector2d perp(const Eigen::Vector2d& x) { return {-x.y(), x.x()}; }  // S x
inline double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// The mass point of segment i is the midpoint of p_{i-1} and p_i, and its link
// turns at theta_{i-1} + q_i/2. With the Christoffel-symbol C,
//   C(q, dq) v + B(q) a + G(q) = sum_b J_b^T (M_b (J_b a + H_b[dq, v]) - M_b g)
// where H_b is the (symmetric) second derivative of body b's position map.
// Forward pass: the bilinear "acceleration" J_b a + H_b[dq, v] of each frame
// from its parent's; backward pass: J^T of the resulting forces, accumulated
// as a force sum and a moment about each frame. O(n), nothing formed.
void bilinearKernel(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& dq,
                    const Eigen::Ref<const Eigen::VectorXd>& v,
                    const Eigen::Ref<const Eigen::VectorXd>& a, bool with_gravity) {
  const int n = model.n();
  const Eigen::Vector2d g = with_gravity ? model.gravity() : Eigen::Vector2d::Zero();
  const double* mu = model.masses().data();
  const double* inertia = model.inertias().data();
  Eigen::Vector2d acc_prev = Eigen::Vector2d::Zero();
  double om_q = 0.0, om_v = 0.0, om_a = 0.0;  // variations of theta_{i-1} along dq, v, a
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d w = data.w.col(i), t = data.t.col(i), u = data.u.col(i);
    const Eigen::Vector2d acc = acc_prev + om_a * perp(w) - (om_q * om_v) * w +
                                (om_q * v[i] + om_v * dq[i]) * perp(t) + a[i] * t +
                                (dq[i] * v[i]) * u;
    data.force.col(i) = mu[i] * (0.5 * (acc_prev + acc) - g);
    data.moment[i] = inertia[i] * (om_a + 0.5 * a[i]);
    acc_prev = acc;
    om_q += dq[i];
    om_v += v[i];
    om_a += a[i];
  }
  Eigen::Vector2d f_sum = Eigen::Vector2d::Zero();  // forces on bodies distal of frame i
  double moment = 0.0;                              // their moment about p_i
  for (int i = n - 1; i >= 0; --i) {
    const Eigen::Vector2d t = data.t.col(i), w = data.w.col(i), f = data.force.col(i);
    // Body i itself sees dq_i through half its tip motion: dc_i/dq_i = t_i / 2.
    data.tau[i] = t.dot(f_sum + 0.5 * f) + moment + 0.5 * data.moment[i];
    moment += cross(w, f_sum) + 0.5 * cross(w, f) + data.moment[i];
    f_sum += f;
  }
}

void jacobianTransposeKernel(const Model& model, Data& data, const Eigen::Vector2d& f) {
  double moment = 0.0;  // of f (at p_n) about p_i
  for (int i = model.n() - 1; i >= 0; --i) {
    data.tau[i] = data.t.col(i).dot(f) + moment;
    moment += cross(data.w.col(i), f);
  }
}

// B column by column from the recursion specialised to a = e_l, dq = v = 0:
// frames before l do not move, frame l accelerates along t_l and every later
// frame turns with it. B is symmetric, so rows j < l are mirrored from the
// columns already done and the backward pass stops at l. Same result as
// bilinearKernel(model, data, 0, 0, e_l, false), at a fraction of the cost.
void fillInertia(const Model& model, Data& data) {
  const int n = model.n();
  const double* mu = model.masses().data();
  const double* inertia = model.inertias().data();
  for (int l = 0; l < n; ++l) {
    Eigen::Vector2d acc_prev = Eigen::Vector2d::Zero();
    for (int i = l; i < n; ++i) {
      const Eigen::Vector2d acc =
          i == l ? Eigen::Vector2d(data.t.col(i)) : Eigen::Vector2d(acc_prev + perp(data.w.col(i)));
      data.force.col(i) = mu[i] * 0.5 * (acc_prev + acc);
      data.moment[i] = inertia[i] * (i == l ? 0.5 : 1.0);
      acc_prev = acc;
    }
    Eigen::Vector2d f_sum = Eigen::Vector2d::Zero();
    double moment = 0.0;
    for (int i = n - 1; i >= l; --i) {
      const Eigen::Vector2d t = data.t.col(i), w = data.w.col(i), f = data.force.col(i);
      const double b = t.dot(f_sum + 0.5 * f) + moment + 0.5 * data.moment[i];
      data.B(i, l) = b;
      data.B(l, i) = b;
      moment += cross(w, f_sum) + 0.5 * cross(w, f) + data.moment[i];
      f_sum += f;
    }
  }
}

// C column by column: the recursion with v = e_j, a = 0, no gravity. Frames
// before j see no second variation, so the forward pass starts at j.
void fillCoriolis(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& dq) {
  const int n = model.n();
  const double* mu = model.masses().data();
  double om_q_at_j = 0.0;  // theta_{j-1} rate
  for (int j = 0; j < n; ++j) {
    Eigen::Vector2d acc_prev = Eigen::Vector2d::Zero();
    double om_q = om_q_at_j;
    for (int i = j; i < n; ++i) {
      const Eigen::Vector2d w = data.w.col(i), t = data.t.col(i), u = data.u.col(i);
      const Eigen::Vector2d acc =
          i == j ? Eigen::Vector2d(om_q * perp(t) + dq[i] * u)
                 : Eigen::Vector2d(acc_prev - om_q * w + dq[i] * perp(t));
      data.force.col(i) = mu[i] * 0.5 * (acc_prev + acc);
      acc_prev = acc;
      om_q += dq[i];
    }
    Eigen::Vector2d f_sum = Eigen::Vector2d::Zero();
    double moment = 0.0;
    for (int i = n - 1; i >= 0; --i) {
      const Eigen::Vector2d t = data.t.col(i), w = data.w.col(i);
      if (i >= j) {
        const Eigen::Vector2d f = data.force.col(i);
        data.C(i, j) = t.dot(f_sum + 0.5 * f) + moment;
        moment += cross(w, f_sum) + 0.5 * cross(w, f);
        f_sum += f;
      } else {
        data.C(i, j) = t.dot(f_sum) + moment;
        moment += cross(w, f_sum);
      }
    }
    om_q_at_j += dq[j];
  }
}

void fillGravity(const Model& model, Data& data) {
  bilinearKernel(model, data, data.zeros, data.zeros, data.zeros, true);
  data.G = data.tau;
}

}  // namespace

const Eigen::VectorXd& biasProductAtGeometry(const Model& model, Data& data,
                                             const Eigen::Ref<const Eigen::VectorXd>& dq,
                                             const Eigen::Ref<const Eigen::VectorXd>& v,
                                             const Eigen::Ref<const Eigen::VectorXd>& a) {
  bilinearKernel(model, data, dq, v, a, true);
  return data.tau;
}

const Eigen::VectorXd& jacobianTransposeTimesAtGeometry(const Model& model, Data& data,
                                                        const Eigen::Vector2d& f) {
  jacobianTransposeKernel(model, data, f);
  return data.tau;
}

const Eigen::VectorXd& biasProduct(const Model& model, Data& data,
                                   const Eigen::Ref<const Eigen::VectorXd>& q,
                                   const Eigen::Ref<const Eigen::VectorXd>& dq,
                                   const Eigen::Ref<const Eigen::VectorXd>& v,
                                   const Eigen::Ref<const Eigen::VectorXd>& a) {
  computeSegmentGeometry(model, data, q);
  return biasProductAtGeometry(model, data, dq, v, a);
}

const Eigen::VectorXd& jacobianTransposeTimes(const Model& model, Data& data,
                                              const Eigen::Ref<const Eigen::VectorXd>& q,
                                              const Eigen::Vector2d& f) {
  computeSegmentGeometry(model, data, q);
  return jacobianTransposeTimesAtGeometry(model, data, f);
}

const Eigen::MatrixXd& inertiaMatrix(const Model& model, Data& data,
                                     const Eigen::Ref<const Eigen::VectorXd>& q) {
  computeSegmentGeometry(model, data, q);
  fillInertia(model, data);
  return data.B;
}

const Eigen::MatrixXd& coriolisMatrix(const Model& model, Data& data,
                                      const Eigen::Ref<const Eigen::VectorXd>& q,
                                      const Eigen::Ref<const Eigen::VectorXd>& dq) {
  computeSegmentGeometry(model, data, q);
  fillCoriolis(model, data, dq);
  return data.C;
}

const Eigen::VectorXd& gravityVector(const Model& model, Data& data,
                                     const Eigen::Ref<const Eigen::VectorXd>& q) {
  computeSegmentGeometry(model, data, q);
  fillGravity(model, data);
  return data.G;
}

void computeAllTerms(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& dq) {
  computeSegmentGeometry(model, data, q);
  fillInertia(model, data);
  fillCoriolis(model, data, dq);
  fillGravity(model, data);
  detail::fillTipJacobian(model, data);
}

const Eigen::VectorXd& forwardDynamics(const Model& model, Data& data,
                                       const Eigen::Ref<const Eigen::VectorXd>& q,
                                       const Eigen::Ref<const Eigen::VectorXd>& dq,
                                       const Eigen::Ref<const Eigen::VectorXd>& tau,
                                       const Eigen::Vector2d& f_ext) {
  computeSegmentGeometry(model, data, q);
  return forwardDynamicsAtGeometry(model, data, q, dq, tau, f_ext);
}

const Eigen::VectorXd& forwardDynamicsAtGeometry(const Model& model, Data& data,
                                                 const Eigen::Ref<const Eigen::VectorXd>& q,
                                                 const Eigen::Ref<const Eigen::VectorXd>& dq,
                                                 const Eigen::Ref<const Eigen::VectorXd>& tau,
                                                 const Eigen::Vector2d& f_ext) {
  jacobianTransposeKernel(model, data, f_ext);
  data.rhs = tau + data.tau;
  bilinearKernel(model, data, dq, dq, data.zeros, true);  // C dq + G
  data.rhs -= data.tau;
  data.rhs.array() -= model.damping().array() * dq.array() + model.stiffness().array() * q.array();
  fillInertia(model, data);
  data.llt.compute(data.B);
  data.ddq = data.rhs;
  data.llt.solveInPlace(data.ddq);
  return data.ddq;
}

const Eigen::VectorXd& inverseDynamics(const Model& model, Data& data,
                                       const Eigen::Ref<const Eigen::VectorXd>& q,
                                       const Eigen::Ref<const Eigen::VectorXd>& dq,
                                       const Eigen::Ref<const Eigen::VectorXd>& ddq,
                                       const Eigen::Vector2d& f_ext) {
  computeSegmentGeometry(model, data, q);
  jacobianTransposeKernel(model, data, f_ext);
  data.rhs = data.tau;  // J^T f_ext
  bilinearKernel(model, data, dq, dq, ddq, true);
  data.tau.array() += model.damping().array() * dq.array() +
                      model.stiffness().array() * q.array() - data.rhs.array();
  return data.tau;
}

Energy energy(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
              const Eigen::Ref<const Eigen::VectorXd>& dq) {
  computeSegmentGeometry(model, data, q);
  Energy e;
  Eigen::Vector2d vel_prev = Eigen::Vector2d::Zero();
  double omega = 0.0;
  for (int i = 0; i < model.n(); ++i) {
    const Eigen::Vector2d vel = vel_prev + omega * perp(data.w.col(i)) + dq[i] * data.t.col(i);
    const Eigen::Vector2d vc = 0.5 * (vel_prev + vel);
    const double link_rate = omega + 0.5 * dq[i];
    e.kinetic += 0.5 * model.masses()[i] * vc.squaredNorm() +
                 0.5 * model.inertias()[i] * link_rate * link_rate;
    const Eigen::Vector2d c = 0.5 * (data.p.col(i) + data.p.col(i + 1));
    e.potential += -model.masses()[i] * model.gravity().dot(c) +
                   0.5 * model.stiffness()[i] * q[i] * q[i];
    vel_prev = vel;
    omega += dq[i];
  }
  return e;
}

}  // namespace softarm
