// Curvature control law against the equation of notes Fig. 7 formed from the
// model's matrices B, C, G, K, D; the integral and its clamp; the config section.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>
#include <random>

#include "../../cpp/src/actuation_config.hpp"
#include "softarm/curvature_controller.hpp"
#include "softarm/dynamics.hpp"
#include "alloc_counter.hpp"
#include "test_util.hpp"

namespace {

using softarm::CurvatureController;
using softarm::CurvatureGains;
using softarm::testing::randomParameters;
using softarm::testing::randomVector;

CurvatureGains gains(int n, double gain, double limit) {
  return {Eigen::VectorXd::Constant(n, gain), Eigen::VectorXd::Constant(n, limit)};
}

TEST(CurvatureController, MatchesTheEquationWithFullMatrices) {
  std::mt19937 rng(11);
  for (int n : {1, 2, 5, 9}) {
    const softarm::Model model(randomParameters(n, rng));
    softarm::Data data(model), check(model);
    CurvatureGains g{randomVector(n, rng, 2.0).cwiseAbs(), Eigen::VectorXd::Constant(n, 10.0)};
    CurvatureController c(n, g);
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::VectorXd q = randomVector(n, rng, 1.5), dq = randomVector(n, rng, 3.0),
                            qr = randomVector(n, rng, 1.5), dqr = randomVector(n, rng, 3.0),
                            ddqr = randomVector(n, rng, 10.0), w = randomVector(n, rng, 0.5);
      c.setIntegral(w);
      const double dt = 0.01;
      const Eigen::VectorXd expected_integral = w + (qr - q) * dt;
      const Eigen::VectorXd& tau = c.compute(model, data, q, dq, qr, dqr, ddqr, true, dt);
      const Eigen::MatrixXd B = softarm::inertiaMatrix(model, check, q);
      const Eigen::MatrixXd C = softarm::coriolisMatrix(model, check, q, dq);
      const Eigen::VectorXd G = softarm::gravityVector(model, check, q);
      const Eigen::VectorXd expected = model.stiffnessMatrix() * qr +
                                       model.dampingMatrix() * dqr + C * dqr + B * ddqr + G +
                                       g.integral_gain.asDiagonal() * expected_integral;
      EXPECT_LT((c.integral() - expected_integral).norm(), 1e-15);
      EXPECT_LT((tau - expected).norm(), 1e-10 * (1.0 + expected.norm())) << "n=" << n;
    }
  }
}

TEST(CurvatureController, AtRestOnTheReferenceItBalancesStiffnessAndGravity) {
  // q = q̄, q̇ = q̄̇ = q̄̈ = 0: the closed loop is at equilibrium iff τ = K q + G(q).
  std::mt19937 rng(5);
  const softarm::Model model(randomParameters(4, rng));
  softarm::Data data(model), check(model);
  CurvatureController c(4, gains(4, 1.0, 1.0));
  const Eigen::VectorXd q = randomVector(4, rng, 1.0), z = Eigen::VectorXd::Zero(4);
  const Eigen::VectorXd& tau = c.compute(model, data, q, z, q, z, z, true, 0.001);
  const Eigen::VectorXd expected =
      model.stiffness().cwiseProduct(q) + softarm::gravityVector(model, check, q);
  EXPECT_LT((tau - expected).norm(), 1e-12);
  EXPECT_TRUE(c.integral().isZero(0.0));
}

TEST(CurvatureController, IntegralAccumulatesClampsFreezesAndResets) {
  const int n = 3;
  std::mt19937 rng(3);
  const softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  CurvatureGains g = gains(n, 2.0, 0.0);
  g.integral_limit << 0.05, 0.1, 1.0;
  CurvatureController c(n, g);
  const Eigen::VectorXd z = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd q(n), qr(n);
  q << 0.1, -0.2, 0.3;
  qr << 0.6, 0.3, 0.5;  // errors 0.5, 0.5, 0.2
  const double dt = 0.01;
  for (int k = 1; k <= 5; ++k) {
    c.compute(model, data, q, z, qr, z, z, true, dt);
    EXPECT_NEAR(c.integral()[0], std::min(0.05, 0.005 * k), 1e-15);
    EXPECT_NEAR(c.integral()[1], std::min(0.1, 0.005 * k), 1e-15);
    EXPECT_NEAR(c.integral()[2], 0.002 * k, 1e-15);
  }
  for (int k = 0; k < 100; ++k) c.compute(model, data, q, z, qr, z, z, true, dt);
  EXPECT_DOUBLE_EQ(c.integral()[0], 0.05);
  EXPECT_DOUBLE_EQ(c.integral()[1], 0.1);
  EXPECT_NEAR(c.integral()[2], 0.21, 1e-13);
  // The negative side clamps too, and the integral unwinds at once (no windup).
  for (int k = 0; k < 60; ++k) c.compute(model, data, qr, z, q, z, z, true, dt);
  EXPECT_DOUBLE_EQ(c.integral()[0], -0.05);
  EXPECT_DOUBLE_EQ(c.integral()[1], -0.1);
  EXPECT_NEAR(c.integral()[2], 0.21 - 60 * 0.002, 1e-13);
  // Frozen: the state stays, and τ still uses it.
  const Eigen::VectorXd held = c.integral();
  const Eigen::VectorXd tau_frozen = c.compute(model, data, q, z, qr, z, z, false, dt);
  EXPECT_EQ(c.integral(), held);
  c.resetIntegral();
  const Eigen::VectorXd tau_zero = c.compute(model, data, q, z, qr, z, z, false, dt);
  EXPECT_TRUE(c.integral().isZero(0.0));
  EXPECT_LT((tau_frozen - tau_zero - 2.0 * held).norm(), 1e-14);
  // setIntegral clamps to the limits as well.
  c.setIntegral(Eigen::Vector3d(1.0, -1.0, 0.5));
  EXPECT_EQ(c.integral(), Eigen::Vector3d(0.05, -0.1, 0.5));
}

TEST(CurvatureController, RejectsBadGainsAndSizes) {
  EXPECT_THROW(CurvatureController(3, gains(2, 1.0, 1.0)), std::invalid_argument);
  CurvatureGains g = gains(3, 1.0, 1.0);
  g.integral_gain[1] = -0.1;
  try {
    CurvatureController c(3, g);
    FAIL() << "accepted a negative gain";
  } catch (const softarm::InvalidParameter& e) {
    EXPECT_EQ(e.parameter(), "integral_gain[1]");
  }
  g = gains(3, 1.0, 1.0);
  g.integral_limit[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(CurvatureController(3, g), softarm::InvalidParameter);
  g.integral_limit[2] = std::numeric_limits<double>::infinity();  // "no clamp" is allowed
  EXPECT_NO_THROW(CurvatureController(3, g));

  std::mt19937 rng(1);
  const softarm::Model model(randomParameters(4, rng));
  softarm::Data data(model);
  CurvatureController c(3, gains(3, 1.0, 1.0));
  const Eigen::VectorXd z3 = Eigen::VectorXd::Zero(3), z4 = Eigen::VectorXd::Zero(4);
  EXPECT_THROW(c.compute(model, data, z4, z4, z4, z4, z4, true, 0.001), std::invalid_argument);
  const softarm::Model model3(randomParameters(3, rng));
  softarm::Data data3(model3);
  EXPECT_THROW(c.compute(model3, data3, z3, z3, z4, z3, z3, true, 0.001), std::invalid_argument);
  EXPECT_THROW(c.compute(model3, data3, z3, z3, z3, z3, z3, true, -0.001), std::invalid_argument);
}

softarm::detail::YamlSection section(const std::string& text) {
  return softarm::detail::YamlSection(YAML::Load(text), "controller.curvature", "test.yaml");
}

std::string configErrorKey(const std::string& text, int n) {
  return softarm::testing::configErrorKey([&] { softarm::parseCurvatureGains(section(text), n); });
}

TEST(CurvatureConfig, ParsesScalarsAndListsAndNamesBadKeys) {
  const auto g = softarm::parseCurvatureGains(
      section("integral_gain: 1.5\nintegral_limit: [0.1, 0.2, 0.3]\n"), 3);
  EXPECT_EQ(g.integral_gain, Eigen::Vector3d::Constant(1.5));
  EXPECT_EQ(g.integral_limit, Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(configErrorKey("integral_gain: -1\nintegral_limit: 1\n", 3),
            "controller.curvature.integral_gain");
  EXPECT_EQ(configErrorKey("integral_gain: [1, 2]\nintegral_limit: 1\n", 3),
            "controller.curvature.integral_gain");
  EXPECT_EQ(configErrorKey("integral_gain: 1\nintegral_limit: [1, -1, 1]\n", 3),
            "controller.curvature.integral_limit[1]");
  EXPECT_EQ(configErrorKey("integral_gain: 1\n", 3), "controller.curvature.integral_limit");
  EXPECT_EQ(configErrorKey("integral_gain: 1\nintegral_limit: 1\ngain: 2\n", 3),
            "controller.curvature.gain");
}

TEST(CurvatureController, ComputeDoesNotAllocate) {
  std::mt19937 rng(2);
  const int n = 5;
  const softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  CurvatureController c(n, gains(n, 1.0, 0.5));
  const Eigen::VectorXd q = randomVector(n, rng, 1.0), dq = randomVector(n, rng, 1.0),
                        qr = randomVector(n, rng, 1.0), dqr = randomVector(n, rng, 1.0),
                        ddqr = randomVector(n, rng, 1.0);
  softarm::testing::AllocationCounter counter;
  for (int k = 0; k < 100; ++k) c.compute(model, data, q, dq, qr, dqr, ddqr, k % 2 == 0, 0.001);
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace
