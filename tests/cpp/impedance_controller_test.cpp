// The Cartesian impedance law against the equation evaluated independently
// from the full matrices B, C, G, J of the model (column-wise assembly, a
// different code path from the O(n) products the law uses); the YAML of the
// impedance section.
#include "softarm/impedance_controller.hpp"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>

#include "../../cpp/src/impedance_config.hpp"
#include "alloc_counter.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/kinematics.hpp"
#include "test_util.hpp"

namespace {

using softarm::Data;
using softarm::ImpedanceController;
using softarm::ImpedanceGains;
using softarm::Model;
using V2 = Eigen::Vector2d;
using Eigen::MatrixXd;
using Eigen::VectorXd;

ImpedanceGains randomGains(int n, std::mt19937& rng, bool null_space) {
  std::uniform_real_distribution<double> k(2.0, 30.0), d(0.2, 3.0), i(1.0, 50.0), p(-0.5, 0.5);
  ImpedanceGains g;
  g.stiffness = V2(k(rng), k(rng));
  g.damping = V2(d(rng), d(rng));
  g.integral_gain = i(rng);
  g.integral_limit = 0.02;
  g.null_space = null_space;
  g.posture = softarm::testing::randomVector(n, rng, 0.5);
  g.null_stiffness = k(rng) * 0.01;
  g.null_damping = d(rng) * 0.01;
  return g;
}

// The law written out with the full matrices (B does not enter it: the law
// has no acceleration feed-forward), the integral s already updated.
VectorXd referenceTorque(const Model& model, const VectorXd& q, const VectorXd& dq, const V2& x_d,
                         const V2& n_par, double s, const ImpedanceGains& g) {
  Data data(model);
  const MatrixXd C = softarm::coriolisMatrix(model, data, q, dq);
  const VectorXd G = softarm::gravityVector(model, data, q);
  const MatrixXd J = softarm::tipJacobian(model, data, q);
  const V2 x = softarm::tipPosition(model, data, q);
  const MatrixXd K = model.stiffnessMatrix();
  const Eigen::Matrix2d Kc = g.stiffness.asDiagonal(), Dc = g.damping.asDiagonal();
  VectorXd tau = J.transpose() * (Kc * (x_d - x) - Dc * J * dq) + C * dq + G + K * q +
                 g.integral_gain * J.transpose() * n_par * s;
  if (g.null_space) {
    const int n = model.n();
    const MatrixXd N =
        MatrixXd::Identity(n, n) - J.transpose() * (J * J.transpose()).inverse() * J;
    tau += N * (g.null_stiffness * (g.posture - q) - g.null_damping * dq);
  }
  return tau;
}

double relError(const VectorXd& a, const VectorXd& b) {
  return (a - b).norm() / std::max(1e-300, b.norm());
}

TEST(ImpedanceController, MatchesTheLawOnRandomStates) {
  std::mt19937 rng(2024);
  for (int n : {1, 2, 3, 5, 8}) {
    for (int trial = 0; trial < 10; ++trial) {
      const Model model(softarm::testing::randomParameters(n, rng));
      Data data(model);
      const ImpedanceGains g = randomGains(n, rng, false);
      ImpedanceController c(n, g);
      const VectorXd q = softarm::testing::randomVector(n, rng, 1.0);
      const VectorXd dq = softarm::testing::randomVector(n, rng, 2.0);
      const V2 x_d = softarm::tipPosition(model, data, q) + V2(0.03, -0.02);
      const double phi = 0.7 * trial;
      const V2 n_par(std::cos(phi), std::sin(phi));
      // Not integrating: s stays 0, the integral term vanishes.
      const VectorXd tau = c.compute(model, data, q, dq, x_d, n_par, false, 1e-3);
      EXPECT_EQ(c.integral(), 0.0);
      const VectorXd ref = referenceTorque(model, q, dq, x_d, n_par, 0.0, g);
      EXPECT_LT(relError(tau, ref), 1e-11) << "n=" << n;
      // tip() and tipVelocity() of the same tick.
      Data d2(model);
      EXPECT_LT((c.tip() - softarm::tipPosition(model, d2, q)).norm(), 1e-14);
      EXPECT_LT((c.tipVelocity() - softarm::tipJacobian(model, d2, q) * dq).norm(), 1e-12);
    }
  }
}

TEST(ImpedanceController, TangentialIntegralAccumulatesClampsAndHolds) {
  std::mt19937 rng(77);
  const int n = 5;
  const Model model(softarm::testing::randomParameters(n, rng));
  Data data(model);
  ImpedanceGains g = randomGains(n, rng, false);
  g.integral_limit = 0.004;
  ImpedanceController c(n, g);
  const double dt = 1e-3;
  double s = 0.0;  // the integral, kept independently
  double s_max = 0.0;
  V2 n_par(0.6, -0.8);
  for (int k = 0; k < 400; ++k) {
    const VectorXd q = softarm::testing::randomVector(n, rng, 0.8);
    const VectorXd dq = softarm::testing::randomVector(n, rng, 1.0);
    Data d2(model);
    const V2 x = softarm::tipPosition(model, d2, q);
    // n_par^T (x_d - x) = 0.028 - 0.0004 k: accumulates up, then down into the clamp.
    const V2 x_d = x + V2(0.02, -0.02 + 0.0005 * k);
    const bool integrate = k < 300;
    if (integrate) s = std::clamp(s + n_par.dot(x_d - x) * dt, -0.004, 0.004);
    const VectorXd tau = c.compute(model, data, q, dq, x_d, n_par, integrate, dt);
    ASSERT_NEAR(c.integral(), s, 1e-15) << "tick " << k;
    s_max = std::max(s_max, s);
    EXPECT_LT(relError(tau, referenceTorque(model, q, dq, x_d, n_par, s, g)), 1e-11);
  }
  EXPECT_GT(s_max, 5e-4);                   // it accumulated upward first
  EXPECT_DOUBLE_EQ(c.integral(), -0.004);  // then reached the clamp
  // Held with integrate = false; n_par = 0 removes the term, not the state.
  const VectorXd q = softarm::testing::randomVector(n, rng, 0.8);
  const VectorXd dq = VectorXd::Zero(n);
  const V2 x_d(0.1, 0.2);
  const VectorXd tau = c.compute(model, data, q, dq, x_d, V2::Zero(), false, dt);
  EXPECT_DOUBLE_EQ(c.integral(), -0.004);
  EXPECT_LT(relError(tau, referenceTorque(model, q, dq, x_d, V2::Zero(), 0.0, g)), 1e-11);
  c.resetIntegral();
  EXPECT_EQ(c.integral(), 0.0);
}

TEST(ImpedanceController, NullSpacePostureTermMatchesProjector) {
  std::mt19937 rng(99);
  for (int n : {2, 3, 5, 8}) {
    for (int trial = 0; trial < 8; ++trial) {
      const Model model(softarm::testing::randomParameters(n, rng));
      Data data(model);
      const ImpedanceGains g = randomGains(n, rng, true);
      ImpedanceController c(n, g);
      const VectorXd q = softarm::testing::randomVector(n, rng, 1.0);
      const VectorXd dq = softarm::testing::randomVector(n, rng, 2.0);
      Data d2(model);
      const MatrixXd J = softarm::tipJacobian(model, d2, q);
      Eigen::JacobiSVD<MatrixXd> svd(J);
      // Random states are far from singular; the exact projector applies.
      ASSERT_GT(svd.singularValues()(1), 1e-3 * svd.singularValues()(0));
      const V2 x_d = softarm::tipPosition(model, d2, q) + V2(-0.01, 0.04);
      const V2 n_par(0.0, 1.0);
      for (int k = 0; k < 3; ++k) c.compute(model, data, q, dq, x_d, n_par, true, 1e-3);
      const double s = c.integral();
      const VectorXd tau = c.compute(model, data, q, dq, x_d, n_par, false, 1e-3);
      EXPECT_LT(relError(tau, referenceTorque(model, q, dq, x_d, n_par, s, g)), 1e-10)
          << "n=" << n;
      // The posture term produces no tip force: J N tau0 = 0.
      EXPECT_LT((J * c.nullSpaceTorque()).norm(), 1e-12 * (1.0 + c.nullSpaceTorque().norm()));
      if (n == 2) {
        EXPECT_LT(c.nullSpaceTorque().norm(), 1e-12);  // square J: no null space
      }
    }
  }
}

TEST(ImpedanceController, NullSpaceTermStaysBoundedAtTheStraightArm) {
  // q = 0: every column of J is along the base's y axis, J J^T has rank 1.
  const int n = 5;
  softarm::ModelParameters p;
  p.lengths = VectorXd::Constant(n, 0.1);
  p.masses = VectorXd::Constant(n, 0.05);
  p.stiffness = VectorXd::Constant(n, 0.4);
  p.damping = VectorXd::Constant(n, 0.03);
  const Model model(p);
  Data data(model);
  ImpedanceGains g;
  g.stiffness = V2(10.0, 10.0);
  g.damping = V2(1.0, 1.0);
  g.null_space = true;
  g.posture = VectorXd::LinSpaced(n, 0.1, 0.5);
  g.null_stiffness = 0.05;
  g.null_damping = 0.01;
  ImpedanceController c(n, g);
  const VectorXd q = VectorXd::Zero(n), dq = VectorXd::LinSpaced(n, -0.3, 0.2);
  Data d2(model);
  const MatrixXd J = softarm::tipJacobian(model, d2, q);
  ASSERT_LT(std::abs((J * J.transpose()).determinant()), 1e-20);
  c.compute(model, data, q, dq, V2(0.4, 0.1), V2::Zero(), false, 1e-3);
  const VectorXd tau0 = g.null_stiffness * (g.posture - q) - g.null_damping * dq;
  const VectorXd& nt = c.nullSpaceTorque();
  ASSERT_TRUE(nt.allFinite());
  // J^T (J J^T + lambda I)^-1 J has eigenvalues in [0, 1]: |N tau0| <= |tau0|.
  EXPECT_LE(nt.norm(), tau0.norm() * (1.0 + 1e-12));
  // Along the range of J the lifted eigenvalue floor (1e-6 trace) leaks at most
  // ~1e-6 of J tau0 into the task space.
  EXPECT_LE((J * nt).norm(), 2e-6 * (J * tau0).norm());
  // And the direction J does not reach is untouched: the part of tau0 orthogonal
  // to the row space of J passes unchanged.
  Eigen::JacobiSVD<MatrixXd> svd(J, Eigen::ComputeFullV);
  const VectorXd row = svd.matrixV().col(0);
  const VectorXd orthogonal = tau0 - row * row.dot(tau0);
  EXPECT_LT((nt - orthogonal).norm(), 1e-5 * tau0.norm());
}

TEST(ImpedanceController, ComputeDoesNotAllocate) {
  std::mt19937 rng(5);
  const int n = 6;
  const Model model(softarm::testing::randomParameters(n, rng));
  Data data(model);
  ImpedanceController c(n, randomGains(n, rng, true));
  const VectorXd q = softarm::testing::randomVector(n, rng, 1.0);
  const VectorXd dq = softarm::testing::randomVector(n, rng, 1.0);
  double sink = 0.0;
  softarm::testing::AllocationCounter counter;
  for (int k = 0; k < 100; ++k) {
    sink += c.compute(model, data, q, dq, V2(0.1, 0.2), V2(1.0, 0.0), k % 2 == 0, 1e-3)[0];
  }
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(sink));
}

TEST(ImpedanceController, RejectsBadGainsAndSizes) {
  auto rejection = [](const std::function<void(ImpedanceGains&)>& edit) -> std::string {
    ImpedanceGains g;
    g.stiffness = V2(10.0, 10.0);
    g.damping = V2(1.0, 1.0);
    edit(g);
    try {
      ImpedanceController c(3, g);
    } catch (const softarm::InvalidParameter& e) {
      return e.parameter();
    }
    return "(accepted)";
  };
  EXPECT_EQ(rejection([](ImpedanceGains&) {}), "(accepted)");
  EXPECT_EQ(rejection([](ImpedanceGains& g) { g.stiffness[1] = -1.0; }), "stiffness[1]");
  EXPECT_EQ(rejection([](ImpedanceGains& g) { g.damping[0] = NAN; }), "damping[0]");
  EXPECT_EQ(rejection([](ImpedanceGains& g) { g.integral_gain = -1.0; }), "integral_gain");
  EXPECT_EQ(rejection([](ImpedanceGains& g) { g.integral_limit = NAN; }), "integral_limit");
  EXPECT_EQ(rejection([](ImpedanceGains& g) { g.posture = VectorXd::Zero(2); }), "posture");
  EXPECT_EQ(rejection([](ImpedanceGains& g) { g.posture = VectorXd::Constant(3, INFINITY); }),
            "posture[0]");
  EXPECT_EQ(rejection([](ImpedanceGains& g) { g.null_stiffness = -0.1; }), "null_stiffness");
  EXPECT_EQ(rejection([](ImpedanceGains& g) { g.null_damping = -0.1; }), "null_damping");

  std::mt19937 rng(1);
  const Model model(softarm::testing::randomParameters(4, rng));
  Data data(model);
  ImpedanceController c(3, ImpedanceGains{});
  EXPECT_THROW(c.compute(model, data, VectorXd::Zero(4), VectorXd::Zero(4), V2::Zero(),
                         V2::Zero(), false, 1e-3),
               std::invalid_argument);
}

// ---- YAML: controller.impedance ----

ImpedanceGains parseGains(const std::string& impedance_body) {
  const YAML::Node doc = YAML::Load("controller:\n  impedance:\n" + impedance_body);
  const softarm::detail::YamlSection root(doc, "", "test.yaml");
  return softarm::parseImpedanceGains(root.section("controller").section("impedance"), 3);
}

std::string gainsErrorKey(const std::string& body) {
  return softarm::testing::configErrorKey([&] { parseGains(body); });
}

const char* kGains =
    "    stiffness: [10.0, 12.0]\n    damping: 1.5\n    integral_gain: 20.0\n"
    "    integral_limit: 0.05\n";

TEST(ImpedanceGainsYaml, ParsesEveryKey) {
  const ImpedanceGains g = parseGains(
      std::string(kGains) +
      "    null_space:\n      enabled: true\n      posture: [0.1, 0.2, 0.3]\n"
      "      stiffness: 0.05\n      damping: 0.01\n");
  EXPECT_EQ(g.stiffness, V2(10.0, 12.0));
  EXPECT_EQ(g.damping, V2(1.5, 1.5));
  EXPECT_EQ(g.integral_gain, 20.0);
  EXPECT_EQ(g.integral_limit, 0.05);
  EXPECT_TRUE(g.null_space);
  EXPECT_EQ(g.posture, Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(g.null_stiffness, 0.05);
  EXPECT_EQ(g.null_damping, 0.01);
  const ImpedanceGains plain = parseGains(kGains);
  EXPECT_FALSE(plain.null_space);
  EXPECT_EQ(plain.posture, VectorXd::Zero(3));
}

TEST(ImpedanceGainsYaml, ErrorsNameTheirKey) {
  EXPECT_EQ(gainsErrorKey(kGains), "(accepted)");
  EXPECT_EQ(gainsErrorKey("    stiffness: [10.0, -1.0]\n    damping: 1.5\n    integral_gain: 20.0\n"
                          "    integral_limit: 0.05\n"),
            "controller.impedance.stiffness[1]");
  EXPECT_EQ(gainsErrorKey("    stiffness: [10.0]\n    damping: 1.5\n    integral_gain: 20.0\n"
                          "    integral_limit: 0.05\n"),
            "controller.impedance.stiffness");
  EXPECT_EQ(gainsErrorKey("    damping: 1.5\n    integral_gain: 20.0\n    integral_limit: 0.05\n"),
            "controller.impedance.stiffness");
  EXPECT_EQ(gainsErrorKey("    stiffness: 10\n    damping: x\n    integral_gain: 20.0\n"
                          "    integral_limit: 0.05\n"),
            "controller.impedance.damping");
  EXPECT_EQ(gainsErrorKey("    stiffness: 10\n    damping: 1\n    integral_gain: -2\n"
                          "    integral_limit: 0.05\n"),
            "controller.impedance.integral_gain");
  EXPECT_EQ(gainsErrorKey("    stiffness: 10\n    damping: 1\n    integral_gain: 2\n"),
            "controller.impedance.integral_limit");
  EXPECT_EQ(gainsErrorKey(std::string(kGains) + "    gain: 3\n"), "controller.impedance.gain");
  EXPECT_EQ(gainsErrorKey(std::string(kGains) + "    null_space:\n      posture: 0.0\n"),
            "controller.impedance.null_space.enabled");
  EXPECT_EQ(gainsErrorKey(std::string(kGains) +
                          "    null_space:\n      enabled: true\n      posture: [0, 0]\n"),
            "controller.impedance.null_space.posture");
  EXPECT_EQ(gainsErrorKey(std::string(kGains) +
                          "    null_space:\n      enabled: yes please\n"),
            "controller.impedance.null_space.enabled");
  EXPECT_EQ(gainsErrorKey(std::string(kGains) +
                          "    null_space:\n      enabled: true\n      stiffness: -1\n"),
            "controller.impedance.null_space.stiffness");
}

}  // namespace
