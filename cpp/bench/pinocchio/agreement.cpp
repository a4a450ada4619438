#include "agreement.hpp"

#include <algorithm>
#include <random>

#include "../bench_arm.hpp"
#include "pinocchio_arm.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/kinematics.hpp"

namespace softarm::pinref {
namespace {

using bench::BenchState;
using bench::nominalArm;

struct Inputs {
  Eigen::VectorXd q, dq, v, a;
};

double maxAbs(const Eigen::Ref<const Eigen::MatrixXd>& x) { return x.cwiseAbs().maxCoeff(); }

void note(Agreement& out, int n, const std::string& quantity, double scaled) {
  out.worst[quantity] = std::max(out.worst[quantity], scaled);
  out.worst_by_n[n] = std::max(out.worst_by_n[n], scaled);
}

// Scales (the same as softarm.bench.report.check_agreement's where they
// overlap): lengths for xi, J_m, Jdot_m and J; max|B| for B; max|B| max|dq| for
// C, which vanishes at q = 0 by symmetry so its own size is no scale; for G
// its largest entry or its natural size sum mu L |g| when G is near zero; the
// bias product by the sizes of its three parts.
void compareAt(const Model& model, const PinocchioArm& arm, PinocchioArmData& pdata, const Inputs& in,
               Agreement& out) {
  const int n = model.n();
  Data data(model);

  augmentedMap(arm, pdata, in.q);
  augmentedMapDot(arm, pdata, in.dq);
  Eigen::MatrixXd jm = Eigen::MatrixXd::Zero(4 * n, n), jmdot = Eigen::MatrixXd::Zero(4 * n, n);
  for (int i = 0; i < n; ++i) {
    jm.block<4, 1>(4 * i, i) = pdata.jm.col(i);
    jmdot.block<4, 1>(4 * i, i) = pdata.jmdot.col(i);
  }
  const double length = model.lengths().maxCoeff();
  const double dq_size = std::max(in.dq.cwiseAbs().maxCoeff(), 1e-300);
  note(out, n, "xi", maxAbs(pdata.xi - softarm::augmentedMap(model, in.q)) / length);
  note(out, n, "J_m", maxAbs(jm - softarm::augmentedJacobian(model, in.q)) / length);
  note(out, n, "Jdot_m",
       maxAbs(jmdot - softarm::augmentedJacobianDot(model, in.q, in.dq)) / (length * dq_size));

  computeAllTerms(arm, pdata, in.q, in.dq);
  softarm::computeAllTerms(model, data, in.q, in.dq);
  const double b_size = maxAbs(data.B);
  const double g_natural = model.masses().dot(model.lengths()) * model.gravity().norm();
  const double g_size = std::max(maxAbs(data.G), g_natural);
  note(out, n, "B", maxAbs(pdata.B - data.B) / b_size);
  note(out, n, "C", maxAbs(pdata.C - data.C) / (b_size * dq_size));
  note(out, n, "G", g_size > 0.0 ? maxAbs(pdata.G - data.G) / g_size : maxAbs(pdata.G - data.G));
  note(out, n, "J", maxAbs(pdata.J - data.J) / model.lengths().sum());

  // The single-term calls, timed on their own, are checked on their own too.
  inertiaMatrix(arm, pdata, in.q);
  coriolisMatrix(arm, pdata, in.q, in.dq);
  gravityVector(arm, pdata, in.q);
  tipJacobian(arm, pdata, in.q);
  note(out, n, "B", maxAbs(pdata.B - data.B) / b_size);
  note(out, n, "C", maxAbs(pdata.C - data.C) / (b_size * dq_size));
  note(out, n, "G", g_size > 0.0 ? maxAbs(pdata.G - data.G) / g_size : maxAbs(pdata.G - data.G));
  note(out, n, "J", maxAbs(pdata.J - data.J) / model.lengths().sum());

  const Eigen::VectorXd ours = softarm::biasProduct(model, data, in.q, in.dq, in.v, in.a);
  const Eigen::VectorXd theirs = biasProduct(arm, pdata, in.q, in.dq, in.v, in.a);
  const double bias_size = b_size * (in.a.cwiseAbs().maxCoeff() +
                                     dq_size * in.v.cwiseAbs().maxCoeff()) * n + g_size;
  note(out, n, "bias product", maxAbs(theirs - ours) / bias_size);
  ++out.states_checked;
}

Inputs benchInputs(int n) {
  const BenchState s(n);
  return {s.q, s.dq, s.v, s.a};
}

Inputs randomInputs(int n, double q_range, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Inputs in{Eigen::VectorXd(n), Eigen::VectorXd(n), Eigen::VectorXd(n), Eigen::VectorXd(n)};
  for (int i = 0; i < n; ++i) {
    in.q[i] = q_range * u(rng), in.dq[i] = 2.0 * u(rng), in.v[i] = 2.0 * u(rng), in.a[i] = 5.0 * u(rng);
  }
  return in;
}

ModelParameters unevenArm(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ModelParameters p = nominalArm(n);
  for (int i = 0; i < n; ++i) {
    p.lengths[i] = 0.05 + 0.1 * u(rng);
    p.masses[i] = 0.02 + 0.08 * u(rng);
  }
  p.inertias = Eigen::VectorXd(n);
  for (int i = 0; i < n; ++i) p.inertias[i] = 1e-4 * u(rng);
  p.gravity = {3.0, -9.0};
  p.base = {0.1, -0.2, 0.7};
  return p;
}

}  // namespace

double Agreement::largest() const {
  double m = 0.0;
  for (const auto& [quantity, value] : worst) m = std::max(m, value);
  return m;
}

Agreement checkAgreement(const std::vector<int>& sizes, double mass_scale) {
  Agreement out;
  std::mt19937 rng(11);
  for (int n : sizes) {
    const Model nominal(nominalArm(n));
    const PinocchioArm nominal_chain(nominal, mass_scale);
    PinocchioArmData nominal_data(nominal_chain);
    compareAt(nominal, nominal_chain, nominal_data, benchInputs(n), out);

    Inputs straight = benchInputs(n);
    straight.q.setZero();
    compareAt(nominal, nominal_chain, nominal_data, straight, out);
    for (int i = 0; i < n; ++i) straight.q[i] = (i % 2 ? -1e-9 : 1e-9);
    compareAt(nominal, nominal_chain, nominal_data, straight, out);

    const Model uneven(unevenArm(n, rng));
    const PinocchioArm uneven_chain(uneven, mass_scale);
    PinocchioArmData uneven_data(uneven_chain);
    compareAt(uneven, uneven_chain, uneven_data, randomInputs(n, 3.0, rng), out);
  }
  return out;
}

}  // namespace softarm::pinref
