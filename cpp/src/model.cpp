#include "softarm/model.hpp"

#include <cmath>

namespace softarm {
namespace {

void requireSize(const Eigen::VectorXd& v, int n, const char* name) {
  if (v.size() != n) {
    throw InvalidParameter(name, "has " + std::to_string(v.size()) + " entries, expected " +
                                     std::to_string(n) + " (one per segment)");
  }
}

void requireFinite(const Eigen::VectorXd& v, const char* name) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      throw InvalidParameter(std::string(name) + "[" + std::to_string(i) + "]", "is not finite");
    }
  }
}

void requireSign(const Eigen::VectorXd& v, const char* name, bool strictly_positive) {
  requireFinite(v, name);
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    const bool bad = strictly_positive ? !(v[i] > 0.0) : !(v[i] >= 0.0);
    if (bad) {
      throw InvalidParameter(std::string(name) + "[" + std::to_string(i) + "]",
                             std::string("must be ") + (strictly_positive ? "> 0" : ">= 0") +
                                 ", got " + std::to_string(v[i]));
    }
  }
}

}  // namespace

Model::Model(const ModelParameters& parameters) : p_(parameters) {
  n_ = static_cast<int>(p_.lengths.size());
  if (n_ < 1) throw InvalidParameter("lengths", "needs at least one segment");
  if (p_.inertias.size() == 0) p_.inertias = Eigen::VectorXd::Zero(n_);
  requireSize(p_.masses, n_, "masses");
  requireSize(p_.stiffness, n_, "stiffness");
  requireSize(p_.damping, n_, "damping");
  requireSize(p_.inertias, n_, "inertias");
  requireSign(p_.lengths, "lengths", true);
  requireSign(p_.masses, "masses", true);
  requireSign(p_.stiffness, "stiffness", false);
  requireSign(p_.damping, "damping", false);
  requireSign(p_.inertias, "inertias", false);
  requireFinite(p_.gravity, "gravity");
  requireFinite(p_.base, "base");
}

Eigen::MatrixXd Model::stiffnessMatrix() const { return p_.stiffness.asDiagonal(); }
Eigen::MatrixXd Model::dampingMatrix() const { return p_.damping.asDiagonal(); }

Data::Data(const Model& model)
    : theta(model.n() + 1),
      p(2, model.n() + 1),
      w(2, model.n()),
      t(2, model.n()),
      u(2, model.n()),
      acc(2, model.n() + 1),
      force(2, model.n()),
      moment(model.n()),
      aba_U(3, model.n()),
      aba_D(model.n()),
      aba_u(model.n()),
      aba_c(2, model.n()),
      B(model.n(), model.n()),
      C(model.n(), model.n()),
      G(model.n()),
      J(2, model.n()),
      tau(model.n()),
      rhs(model.n()),
      ddq(model.n()),
      zeros(Eigen::VectorXd::Zero(model.n())),
      unit(Eigen::VectorXd::Zero(model.n())),
      llt(model.n()) {
  theta.setZero();
  p.setZero();
  w.setZero();
  t.setZero();
  u.setZero();
  acc.setZero();
  force.setZero();
  moment.setZero();
  aba_U.setZero();
  aba_D.setZero();
  aba_u.setZero();
  aba_c.setZero();
  B.setZero();
  C.setZero();
  G.setZero();
  J.setZero();
  tau.setZero();
  rhs.setZero();
  ddq.setZero();
}

}  // namespace softarm
