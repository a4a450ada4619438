// The second-order torque filter: step responses against the analytic
// continuous-time response at the sample instants (ZOH discretisation is exact
// for a held input), and the discrete matrices against an independent
// matrix exponential (Taylor series) for arbitrary inputs.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>

#include "../../cpp/src/actuation_config.hpp"
#include "softarm/torque_filter.hpp"
#include "alloc_counter.hpp"
#include "test_util.hpp"

namespace {

using softarm::TorqueFilter;

// y(t) of ÿ + 2ζωẏ + ω²y = ω² u for a unit step u, from rest.
double analyticStep(double w, double zeta, double t) {
  if (zeta < 1.0) {
    const double wd = w * std::sqrt(1.0 - zeta * zeta);
    return 1.0 - std::exp(-zeta * w * t) *
                     (std::cos(wd * t) + zeta * w / wd * std::sin(wd * t));
  }
  if (zeta == 1.0) return 1.0 - std::exp(-w * t) * (1.0 + w * t);
  const double r = w * std::sqrt(zeta * zeta - 1.0);
  const double s1 = -zeta * w + r, s2 = -zeta * w - r;
  return 1.0 + (s2 * std::exp(s1 * t) - s1 * std::exp(s2 * t)) / (s1 - s2);
}

// exp(M) by scaling and squaring a long Taylor series in long double:
// independent of Eigen's Padé, and accurate beyond double so that it can judge it.
Eigen::Matrix3d taylorExp(const Eigen::Matrix3d& m) {
  using Matrix3l = Eigen::Matrix<long double, 3, 3>;
  int squarings = 0;
  double norm = m.cwiseAbs().rowwise().sum().maxCoeff();
  while (norm > 0.01) {
    norm /= 2;
    ++squarings;
  }
  const Matrix3l a = m.cast<long double>() / std::pow(2.0L, squarings);
  Matrix3l term = Matrix3l::Identity(), sum = Matrix3l::Identity();
  for (int k = 1; k < 30; ++k) {
    term = term * a / static_cast<long double>(k);
    sum += term;
  }
  for (int i = 0; i < squarings; ++i) sum = sum * sum;
  return sum.cast<double>();
}

TEST(TorqueFilter, StepResponseEqualsAnalyticForEveryDamping) {
  const double dt = 0.001;
  Eigen::VectorXd w(4), zeta(4);
  w << 2 * M_PI * 10, 2 * M_PI * 10, 2 * M_PI * 10, 2 * M_PI * 3;
  zeta << 0.3, 1.0, 2.5, 0.7;  // under, critical, over, the default
  TorqueFilter f(w, zeta, dt);
  const Eigen::VectorXd u = Eigen::VectorXd::Ones(4);
  double worst = 0.0;
  for (int k = 1; k <= 2000; ++k) {
    const Eigen::VectorXd& y = f.step(u);
    for (int i = 0; i < 4; ++i) {
      worst = std::max(worst, std::abs(y[i] - analyticStep(w[i], zeta[i], k * dt)));
    }
  }
  EXPECT_LT(worst, 1e-12);
  // DC gain 1: after 2 s every filter has settled on the input.
  EXPECT_LT((f.output() - u).lpNorm<Eigen::Infinity>(), 1e-6);
}

TEST(TorqueFilter, ScaledStepFromNonzeroStateIsLinear) {
  // From y0 at rest, a step to u gives y0 + (u − y0) s(t).
  Eigen::VectorXd w = Eigen::VectorXd::Constant(2, 40.0), zeta(2);
  zeta << 0.5, 1.7;
  TorqueFilter f(w, zeta, 0.002);
  const Eigen::Vector2d y0(0.3, -0.2), u(-0.1, 0.4);
  f.reset(y0);
  EXPECT_EQ(f.output(), Eigen::VectorXd(y0));
  for (int k = 1; k <= 300; ++k) {
    f.step(u);
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(f.output()[i], y0[i] + (u[i] - y0[i]) * analyticStep(w[i], zeta[i], k * 0.002),
                  1e-12);
    }
  }
}

TEST(TorqueFilter, ResetIsASteadyState) {
  TorqueFilter f(Eigen::VectorXd::Constant(3, 63.0), Eigen::VectorXd::Constant(3, 0.7), 0.001);
  const Eigen::Vector3d y0(0.1, -0.02, 0.3);
  f.reset(y0);
  // Written about the equilibrium, a held input is reproduced exactly.
  for (int k = 0; k < 500; ++k) f.step(y0);
  EXPECT_EQ(f.output(), Eigen::VectorXd(y0));
  EXPECT_TRUE(f.outputRate().isZero(0.0));
}

TEST(TorqueFilter, DiscreteSystemEqualsIndependentExponentialForAnyInput) {
  const double dt = 0.001;
  Eigen::VectorXd w(5), zeta(5);
  w << 62.8, 62.8, 62.8, 10.0, 500.0;
  zeta << 0.7, 1.0 - 1e-9, 1.0 + 1e-9, 0.05, 3.0;  // near-critical from both sides
  TorqueFilter f(w, zeta, dt);
  std::vector<Eigen::Matrix3d> e(5);
  for (int i = 0; i < 5; ++i) {
    Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
    m << 0, 1, 0, -w[i] * w[i], -2 * zeta[i] * w[i], w[i] * w[i], 0, 0, 0;
    e[i] = taylorExp(m * dt);
    // Relative to the size of the entries (ω² dt reaches 250 here).
    const double scale = e[i].cwiseAbs().maxCoeff();
    EXPECT_LT((f.discreteA(i) - e[i].topLeftCorner<2, 2>()).cwiseAbs().maxCoeff(), 1e-13 * scale)
        << i;
    EXPECT_LT((f.discreteB(i) - e[i].block<2, 1>(0, 2)).cwiseAbs().maxCoeff(), 1e-13 * scale)
        << i;
  }
  // A ramp plus a sine, simulated with the independent matrices.
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(2, 5);
  Eigen::VectorXd u(5);
  double worst = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * dt;
    for (int i = 0; i < 5; ++i) u[i] = 0.2 * t + 0.1 * std::sin(2 * M_PI * 4 * t + i);
    f.step(u);
    for (int i = 0; i < 5; ++i) {
      x.col(i) = e[i].topLeftCorner<2, 2>() * x.col(i) + e[i].block<2, 1>(0, 2) * u[i];
      worst = std::max(worst, std::abs(f.output()[i] - x(0, i)));
    }
  }
  EXPECT_LT(worst, 1e-11);
}

TEST(TorqueFilter, RejectsBadArgumentsByName) {
  const Eigen::VectorXd ok = Eigen::VectorXd::Constant(2, 1.0);
  auto rejected = [](const Eigen::VectorXd& w, const Eigen::VectorXd& z, double dt) {
    try {
      TorqueFilter f(w, z, dt);
    } catch (const softarm::InvalidParameter& e) {
      return e.parameter();
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(rejected(Eigen::Vector2d(1.0, 0.0), ok, 0.001), "omega_n[1]");
  EXPECT_EQ(rejected(Eigen::Vector2d(-1.0, 1.0), ok, 0.001), "omega_n[0]");
  EXPECT_EQ(rejected(ok, Eigen::Vector2d(0.7, 0.0), 0.001), "zeta[1]");
  EXPECT_EQ(rejected(ok, Eigen::VectorXd::Constant(3, 0.7), 0.001), "zeta");
  EXPECT_EQ(rejected(ok, ok, 0.0), "dt");
  EXPECT_EQ(rejected(ok, ok, std::numeric_limits<double>::infinity()), "dt");
  EXPECT_EQ(rejected(Eigen::VectorXd(0), Eigen::VectorXd(0), 0.001), "omega_n");
  TorqueFilter f(ok, ok, 0.001);
  EXPECT_THROW(f.step(Eigen::VectorXd::Zero(3)), std::invalid_argument);
  EXPECT_THROW(f.reset(Eigen::VectorXd::Zero(1)), std::invalid_argument);
}

TEST(TorqueFilterConfig, ParsesAndNamesBadKeys) {
  auto parse = [](const std::string& text) {
    return softarm::parseTorqueFilterConfig(
        softarm::detail::YamlSection(YAML::Load(text), "controller.filter", "test.yaml"), 3);
  };
  const auto c = parse("omega_n: 62.8\nzeta: [0.7, 0.8, 0.9]\n");
  EXPECT_EQ(c.omega_n, Eigen::Vector3d::Constant(62.8));
  EXPECT_EQ(c.zeta, Eigen::Vector3d(0.7, 0.8, 0.9));
  auto key = [&](const std::string& text) {
    return softarm::testing::configErrorKey([&] { parse(text); });
  };
  EXPECT_EQ(key("omega_n: 0\nzeta: 0.7\n"), "controller.filter.omega_n");
  EXPECT_EQ(key("omega_n: [1, 2, -3]\nzeta: 0.7\n"), "controller.filter.omega_n[2]");
  EXPECT_EQ(key("omega_n: 10\nzeta: 0\n"), "controller.filter.zeta");
  EXPECT_EQ(key("omega_n: 10\n"), "controller.filter.zeta");
  EXPECT_EQ(key("omega_n: 10\nzeta: 0.7\norder: 2\n"), "controller.filter.order");
}

TEST(TorqueFilter, StepAndResetDoNotAllocate) {
  TorqueFilter f(Eigen::VectorXd::Constant(5, 62.8), Eigen::VectorXd::Constant(5, 0.7), 0.001);
  const Eigen::VectorXd u = Eigen::VectorXd::LinSpaced(5, -0.2, 0.3);
  softarm::testing::AllocationCounter counter;
  f.reset(u);
  for (int k = 0; k < 100; ++k) f.step(u);
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace
