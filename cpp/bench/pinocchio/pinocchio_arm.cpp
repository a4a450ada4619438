#include "pinocchio_arm.hpp"

#include <cmath>
#include <string>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace softarm::pinref {

struct Chain {
  pinocchio::Model gravity;
  pinocchio::Model no_gravity;
  pinocchio::FrameIndex tip = 0;
};

struct Workspace {
  explicit Workspace(const Chain& chain) : gravity(chain.gravity), no_gravity(chain.no_gravity) {}
  pinocchio::Data gravity;
  pinocchio::Data no_gravity;
};

const char* pinocchioVersion() { return PINOCCHIO_VERSION; }

namespace {

// sinc(x) = sin(x)/x and its first two derivatives. Near 0 the closed forms
// cancel catastrophically, so below |x| = 0.1 the Taylor series (truncation
// error < 1e-13 relative there) is used instead; both branches are smooth
// through 0, as SPEC 2 asks of every function of q.
struct Sinc {
  double f, d1, d2;
};
Sinc sinc(double x) {
  const double x2 = x * x;
  if (std::abs(x) < 0.1) {
    return {1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))),
            x * (-1.0 / 3.0 + x2 * (1.0 / 30.0 - x2 * (1.0 / 840.0 - x2 * (1.0 / 45360.0 - x2 / 3991680.0)))),
            -1.0 / 3.0 + x2 * (1.0 / 10.0 - x2 * (1.0 / 168.0 - x2 * (1.0 / 6480.0 - x2 / 443520.0)))};
  }
  const double s = std::sin(x), c = std::cos(x);
  return {s / x, (x * c - s) / x2, ((2.0 - x2) * s - 2.0 * x * c) / (x2 * x)};
}

pinocchio::Inertia massPoint(double mass, double inertia_z) {
  Eigen::Matrix3d rotational = Eigen::Matrix3d::Zero();
  rotational(2, 2) = inertia_z;
  return pinocchio::Inertia(mass, Eigen::Vector3d::Zero(), rotational);
}

// Rigid-chain matrices are assembled into q coordinates block by block: J_m
// is block diagonal, so (J_m^T X J_m)_ij = jm_i^T X_ij jm_j with X_ij the
// 4 x 4 block of segments i and j. Forming J_m densely and multiplying would
// cost O(n^3) and make the reference slower than it has to be.
template <class Rigid>
double project(const Rigid& X, const Eigen::Matrix4Xd& left, const Eigen::Matrix4Xd& right, int i,
               int j) {
  return left.col(i).dot(X.template block<4, 4>(4 * i, 4 * j) * right.col(j));
}

void symmetrizeUpper(Eigen::MatrixXd& M) {
  // CRBA fills the upper triangle only.
  M.triangularView<Eigen::StrictlyLower>() = M.transpose();
}

void projectInertia(PinocchioArmData& d, int n) {
  for (int i = 0; i < n; ++i) {
    for (int j = i; j < n; ++j) d.B(i, j) = d.B(j, i) = project(d.work->gravity.M, d.jm, d.jm, i, j);
  }
}

// C = J_m^T C_xi J_m + J_m^T B_xi Jdot_m (SPEC 2).
void projectCoriolis(PinocchioArmData& d, int n) {
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      d.C(i, j) = project(d.work->gravity.C, d.jm, d.jm, i, j) + project(d.work->gravity.M, d.jm, d.jmdot, i, j);
    }
  }
}

template <class Rigid>
void projectVector(const Rigid& x, const Eigen::Matrix4Xd& jm, Eigen::VectorXd& out, int n) {
  for (int i = 0; i < n; ++i) out[i] = jm.col(i).dot(x.template segment<4>(4 * i));
}

void projectJacobian(PinocchioArmData& d, int n) {
  for (int j = 0; j < n; ++j) {
    d.J.col(j) = d.frame_jacobian.block<2, 4>(0, 4 * j) * d.jm.col(j);
  }
}

}  // namespace

PinocchioArm::PinocchioArm(const Model& model, double mass_scale)
    : n(model.n()), lengths(model.lengths()) {
  auto built = std::make_unique<Chain>();
  pinocchio::Model& rigid = built->gravity;
  const Eigen::Vector3d& base = model.base();
  pinocchio::SE3 placement(Eigen::AngleAxisd(base[2], Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                           Eigen::Vector3d(base[0], base[1], 0.0));
  pinocchio::JointIndex parent = 0;  // the universe
  for (int i = 0; i < n; ++i) {
    const std::string s = std::to_string(i);
    const auto bend_in = rigid.addJoint(parent, pinocchio::JointModelRZ(), placement, "bend_in_" + s);
    const auto chord_in =
        rigid.addJoint(bend_in, pinocchio::JointModelPX(), pinocchio::SE3::Identity(), "chord_in_" + s);
    rigid.appendBodyToJoint(chord_in, massPoint(mass_scale * model.masses()[i], model.inertias()[i]));
    const auto chord_out =
        rigid.addJoint(chord_in, pinocchio::JointModelPX(), pinocchio::SE3::Identity(), "chord_out_" + s);
    parent = rigid.addJoint(chord_out, pinocchio::JointModelRZ(), pinocchio::SE3::Identity(),
                            "bend_out_" + s);
    placement = pinocchio::SE3::Identity();
  }
  built->tip =
      rigid.addFrame(pinocchio::Frame("tip", parent, pinocchio::SE3::Identity(), pinocchio::OP_FRAME));
  rigid.gravity.setZero();
  built->no_gravity = rigid;
  rigid.gravity.linear() << model.gravity()[0], model.gravity()[1], 0.0;
  this->chain = std::move(built);
}

PinocchioArm::~PinocchioArm() = default;

PinocchioArmData::PinocchioArmData(const PinocchioArm& arm)
    : work(std::make_unique<Workspace>(*arm.chain)),
      xi(Eigen::VectorXd::Zero(4 * arm.n)),
      jm(Eigen::Matrix4Xd::Zero(4, arm.n)),
      jmdot(Eigen::Matrix4Xd::Zero(4, arm.n)),
      xi_rate(Eigen::VectorXd::Zero(4 * arm.n)),
      sum_rate(Eigen::VectorXd::Zero(4 * arm.n)),
      diff_rate(Eigen::VectorXd::Zero(4 * arm.n)),
      xi_acc(Eigen::VectorXd::Zero(4 * arm.n)),
      rigid_zero(Eigen::VectorXd::Zero(4 * arm.n)),
      rigid_tau(Eigen::VectorXd::Zero(4 * arm.n)),
      frame_jacobian(Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, 4 * arm.n)),
      B(Eigen::MatrixXd::Zero(arm.n, arm.n)),
      C(Eigen::MatrixXd::Zero(arm.n, arm.n)),
      G(Eigen::VectorXd::Zero(arm.n)),
      J(Eigen::MatrixXd::Zero(2, arm.n)),
      tau(Eigen::VectorXd::Zero(arm.n)) {}

PinocchioArmData::~PinocchioArmData() = default;

void augmentedMap(const PinocchioArm& arm, PinocchioArmData& data,
                  const Eigen::Ref<const Eigen::VectorXd>& q) {
  // d(q) = L sin(q/2)/q = (L/2) sinc(q/2); d' = (L/4) sinc'(q/2), d'' = (L/8) sinc''(q/2).
  for (int i = 0; i < arm.n; ++i) {
    const Sinc s = sinc(0.5 * q[i]);
    const double L = arm.lengths[i];
    const double d = 0.5 * L * s.f, d1 = 0.25 * L * s.d1, d2 = 0.125 * L * s.d2;
    data.xi.segment<4>(4 * i) << 0.5 * q[i], d, d, 0.5 * q[i];
    data.jm.col(i) << 0.5, d1, d1, 0.5;
    data.jmdot.col(i) << 0.0, d2, d2, 0.0;  // times dq_i in augmentedMapDot
  }
}

void augmentedMapDot(const PinocchioArm& arm, PinocchioArmData& data,
                     const Eigen::Ref<const Eigen::VectorXd>& dq) {
  for (int i = 0; i < arm.n; ++i) data.jmdot.col(i) *= dq[i];
}

// With xi = m(q): xi_dot = J_m dq, and the projected bias product is
//   C v + B a + G = J_m^T [ C_xi(xi, xi_dot) J_m v + B_xi (Jdot_m v + J_m a) + G_xi ].
// RNEA evaluates B_xi acc + h(u) + G_xi with h(u) = C_xi(xi, u) u, quadratic in
// the velocity u. The Christoffel form c(x, y) = C_xi(x) y is symmetric in x and
// y (the symbols are symmetric in their two velocity indices), so with
// w = J_m v it follows from two quadratic forms by polarization,
//   c(xi_dot, w) = h((xi_dot + w)/2) - h((xi_dot - w)/2),
// and one RNEA pass with gravity and acceleration Jdot_m v + J_m a at velocity
// (xi_dot + w)/2, less one pass without gravity or acceleration at velocity
// (xi_dot - w)/2, is the whole bracket. (v = dq would need only the first pass,
// at velocity xi_dot; the bench times the general case the control laws use.)
const Eigen::VectorXd& biasProduct(const PinocchioArm& arm, PinocchioArmData& data,
                                   const Eigen::Ref<const Eigen::VectorXd>& q,
                                   const Eigen::Ref<const Eigen::VectorXd>& dq,
                                   const Eigen::Ref<const Eigen::VectorXd>& v,
                                   const Eigen::Ref<const Eigen::VectorXd>& a) {
  augmentedMap(arm, data, q);  // jmdot holds d'' per segment: Jdot_m v = d'' dq_i v_i
  for (int i = 0; i < arm.n; ++i) {
    const Eigen::Vector4d rate = data.jm.col(i) * dq[i];
    const Eigen::Vector4d w = data.jm.col(i) * v[i];
    data.sum_rate.segment<4>(4 * i) = 0.5 * (rate + w);
    data.diff_rate.segment<4>(4 * i) = 0.5 * (rate - w);
    data.xi_acc.segment<4>(4 * i) = data.jmdot.col(i) * (dq[i] * v[i]) + data.jm.col(i) * a[i];
  }
  data.rigid_tau = pinocchio::rnea(arm.chain->gravity, data.work->gravity, data.xi, data.sum_rate, data.xi_acc);
  data.rigid_tau -= pinocchio::rnea(arm.chain->no_gravity, data.work->no_gravity, data.xi,
                                    data.diff_rate, data.rigid_zero);
  projectVector(data.rigid_tau, data.jm, data.tau, arm.n);
  return data.tau;
}

void inertiaMatrix(const PinocchioArm& arm, PinocchioArmData& data,
                   const Eigen::Ref<const Eigen::VectorXd>& q) {
  augmentedMap(arm, data, q);
  pinocchio::crba(arm.chain->gravity, data.work->gravity, data.xi, pinocchio::Convention::WORLD);
  symmetrizeUpper(data.work->gravity.M);
  projectInertia(data, arm.n);
}

namespace {

// m(q), J_m, Jdot_m, then B_xi (CRBA) and C_xi (Pinocchio's Coriolis matrix,
// the Christoffel-symbol one) at xi, xi_dot = J_m dq.
void rigidInertiaAndCoriolis(const PinocchioArm& arm, PinocchioArmData& data,
                             const Eigen::Ref<const Eigen::VectorXd>& q,
                             const Eigen::Ref<const Eigen::VectorXd>& dq) {
  augmentedMap(arm, data, q);
  augmentedMapDot(arm, data, dq);
  for (int i = 0; i < arm.n; ++i) data.xi_rate.segment<4>(4 * i) = data.jm.col(i) * dq[i];
  pinocchio::crba(arm.chain->gravity, data.work->gravity, data.xi, pinocchio::Convention::WORLD);
  symmetrizeUpper(data.work->gravity.M);
  pinocchio::computeCoriolisMatrix(arm.chain->gravity, data.work->gravity, data.xi, data.xi_rate);
}

}  // namespace

void coriolisMatrix(const PinocchioArm& arm, PinocchioArmData& data,
                    const Eigen::Ref<const Eigen::VectorXd>& q,
                    const Eigen::Ref<const Eigen::VectorXd>& dq) {
  // The projected C needs B_xi as well (its J_m^T B_xi Jdot_m part).
  rigidInertiaAndCoriolis(arm, data, q, dq);
  projectCoriolis(data, arm.n);
}

void gravityVector(const PinocchioArm& arm, PinocchioArmData& data,
                   const Eigen::Ref<const Eigen::VectorXd>& q) {
  augmentedMap(arm, data, q);
  pinocchio::computeGeneralizedGravity(arm.chain->gravity, data.work->gravity, data.xi);
  projectVector(data.work->gravity.g, data.jm, data.G, arm.n);
}

void tipJacobian(const PinocchioArm& arm, PinocchioArmData& data,
                 const Eigen::Ref<const Eigen::VectorXd>& q) {
  augmentedMap(arm, data, q);
  // Rows 0-1 in LOCAL_WORLD_ALIGNED: the world-plane velocity of the tip point.
  pinocchio::computeFrameJacobian(arm.chain->gravity, data.work->gravity, data.xi, arm.chain->tip,
                                  pinocchio::LOCAL_WORLD_ALIGNED, data.frame_jacobian);
  projectJacobian(data, arm.n);
}

void computeAllTerms(const PinocchioArm& arm, PinocchioArmData& data,
                     const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& dq) {
  rigidInertiaAndCoriolis(arm, data, q, dq);
  pinocchio::computeGeneralizedGravity(arm.chain->gravity, data.work->gravity, data.xi);
  pinocchio::computeFrameJacobian(arm.chain->gravity, data.work->gravity, data.xi, arm.chain->tip,
                                  pinocchio::LOCAL_WORLD_ALIGNED, data.frame_jacobian);
  projectInertia(data, arm.n);
  projectCoriolis(data, arm.n);
  projectVector(data.work->gravity.g, data.jm, data.G, arm.n);
  projectJacobian(data, arm.n);
}

}  // namespace softarm::pinref
