// Torque → chamber pressures: exact round trip inside the limits, the shift
// that keeps the differential, saturation of the differential, slew limiting,
// non-finite inputs, the pass-through, and the actuation config section.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>
#include <random>

#include "../../cpp/src/actuation_config.hpp"
#include "softarm/pressure_mapping.hpp"
#include "alloc_counter.hpp"
#include "test_util.hpp"

namespace {

using softarm::PressureLimits;
using softarm::PressureMapping;

PressureLimits nominal(int n) {
  PressureLimits l;
  l.alpha = Eigen::VectorXd::Constant(n, 0.004);
  return l;  // p_bias 50, p in [0, 150], no slew limit
}

Eigen::VectorXd torqueOf(const PressureLimits& l, const Eigen::VectorXd& p) {
  Eigen::VectorXd tau(l.alpha.size());
  for (int i = 0; i < tau.size(); ++i) tau[i] = l.alpha[i] * (p[2 * i] - p[2 * i + 1]);
  return tau;
}

TEST(PressureMapping, RoundTripsTorqueInsideTheLimits) {
  PressureLimits l = nominal(4);
  l.alpha << 0.004, 0.002, 0.01, 0.005;
  PressureMapping m(l, 0.001);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> frac(-0.999, 0.999);
  Eigen::VectorXd tau(4), back(4);
  for (int trial = 0; trial < 200; ++trial) {
    for (int i = 0; i < 4; ++i) tau[i] = frac(rng) * l.alpha[i] * 150.0;  // |Δp| < p_max − p_min
    const Eigen::VectorXd& p = m.map(tau);
    EXPECT_FALSE(m.anySaturated());
    EXPECT_LT((torqueOf(l, p) - tau).lpNorm<Eigen::Infinity>(), 1e-14);
    m.torqueFromPressures(p, back);
    EXPECT_LT((back - tau).lpNorm<Eigen::Infinity>(), 1e-14);
    EXPECT_GE(p.minCoeff(), 0.0);
    EXPECT_LE(p.maxCoeff(), 150.0);
  }
}

TEST(PressureMapping, CentresOnTheBiasWhenNoShiftIsNeeded) {
  PressureMapping m(nominal(2), 0.001);
  const Eigen::VectorXd& p = m.map(Eigen::Vector2d(0.2, -0.12));  // Δp = 50, −30 kPa
  EXPECT_NEAR(p[0], 75.0, 1e-12);
  EXPECT_NEAR(p[1], 25.0, 1e-12);
  EXPECT_NEAR(p[2], 35.0, 1e-12);
  EXPECT_NEAR(p[3], 65.0, 1e-12);
  EXPECT_FALSE(m.anySaturated());
}

TEST(PressureMapping, ShiftsIntoTheRangeKeepingTheDifferential) {
  PressureMapping m(nominal(2), 0.001);
  // Δp = 125 kPa: centred would be 112.5 / −12.5, below p_min; shifted up by 12.5.
  const Eigen::VectorXd& p = m.map(Eigen::Vector2d(0.5, -0.5));
  EXPECT_NEAR(p[0], 125.0, 1e-12);
  EXPECT_NEAR(p[1], 0.0, 1e-12);
  EXPECT_NEAR(p[2], 0.0, 1e-12);
  EXPECT_NEAR(p[3], 125.0, 1e-12);
  EXPECT_FALSE(m.anySaturated());
  EXPECT_LT((torqueOf(m.limits(), p) - Eigen::Vector2d(0.5, -0.5)).norm(), 1e-14);

  // A bias near the top: the shift goes down.
  PressureLimits hi = nominal(1);
  hi.p_bias = 140.0;
  PressureMapping mh(hi, 0.001);
  const Eigen::VectorXd& ph = mh.map(Eigen::VectorXd::Constant(1, 0.004 * 60.0));  // Δp = 60
  EXPECT_NEAR(ph[0], 150.0, 1e-12);
  EXPECT_NEAR(ph[1], 90.0, 1e-12);
  EXPECT_FALSE(mh.anySaturated());
}

TEST(PressureMapping, SaturatesTheDifferentialAndFlagsIt) {
  PressureMapping m(nominal(3), 0.001);
  const Eigen::VectorXd& p = m.map(Eigen::Vector3d(1.0, 0.1, -7.0));
  EXPECT_DOUBLE_EQ(p[0], 150.0);
  EXPECT_DOUBLE_EQ(p[1], 0.0);
  EXPECT_NEAR(p[2], 62.5, 1e-12);
  EXPECT_NEAR(p[3], 37.5, 1e-12);
  EXPECT_DOUBLE_EQ(p[4], 0.0);
  EXPECT_DOUBLE_EQ(p[5], 150.0);
  EXPECT_TRUE(m.saturated()[0]);
  EXPECT_FALSE(m.saturated()[1]);
  EXPECT_TRUE(m.saturated()[2]);
  EXPECT_TRUE(m.anySaturated());
  const Eigen::Vector3d tau = torqueOf(m.limits(), p);
  EXPECT_NEAR(tau[0], 0.004 * 150.0, 1e-14);  // α (p_max − p_min)
  EXPECT_NEAR(tau[2], -0.004 * 150.0, 1e-14);
  EXPECT_DOUBLE_EQ(m.maxTorque(0), 0.004 * 150.0);
  // Back inside: the flag clears.
  m.map(Eigen::Vector3d(0.0, 0.0, 0.0));
  EXPECT_FALSE(m.anySaturated());
  EXPECT_TRUE(m.pressures().isConstant(50.0, 1e-12));
}

TEST(PressureMapping, SlewLimitBindsPerChamberAndIsReported) {
  PressureLimits l = nominal(1);
  l.slew_rate = 2000.0;  // 2 kPa per 1 ms tick
  PressureMapping m(l, 0.001);
  const Eigen::VectorXd tau = Eigen::VectorXd::Constant(1, 0.004 * 41.0);  // 70.5 / 29.5 kPa
  for (int k = 1; k <= 10; ++k) {
    const Eigen::VectorXd& p = m.map(tau);
    EXPECT_NEAR(p[0], 50.0 + 2.0 * k, 1e-12);
    EXPECT_NEAR(p[1], 50.0 - 2.0 * k, 1e-12);
    EXPECT_TRUE(m.anySaturated());
  }
  const Eigen::VectorXd& p = m.map(tau);  // 72/28 would overshoot: the target is reached
  EXPECT_NEAR(p[0], 70.5, 1e-12);
  EXPECT_NEAR(p[1], 29.5, 1e-12);
  EXPECT_FALSE(m.anySaturated());
  // reset() moves the limiter's state; the next command slews from there.
  m.reset(Eigen::Vector2d(100.0, 200.0));  // 200 is clamped to p_max
  EXPECT_EQ(m.pressures(), Eigen::Vector2d(100.0, 150.0));
  m.map(Eigen::VectorXd::Zero(1));
  EXPECT_NEAR(m.pressures()[0], 98.0, 1e-12);
  EXPECT_NEAR(m.pressures()[1], 148.0, 1e-12);
}

TEST(PressureMapping, NonFiniteTorqueGivesNaNAndKeepsTheSlewState) {
  PressureLimits l = nominal(2);
  l.slew_rate = 1000.0;
  PressureMapping m(l, 0.001);
  m.map(Eigen::Vector2d(0.0, 0.4));
  const Eigen::VectorXd before = m.pressures();
  m.map(Eigen::Vector2d(0.0, std::numeric_limits<double>::quiet_NaN()));
  EXPECT_TRUE(std::isnan(m.pressures()[2]) && std::isnan(m.pressures()[3]));
  EXPECT_FALSE(m.saturated()[0]);
  EXPECT_TRUE(m.saturated()[1]);
  m.map(Eigen::Vector2d(0.0, 0.4));
  EXPECT_NEAR(m.pressures()[2], before[2] + 1.0, 1e-12);  // continues from the last good one
  EXPECT_NEAR(m.pressures()[3], before[3] - 1.0, 1e-12);
  EXPECT_THROW(m.map(Eigen::VectorXd::Zero(3)), std::invalid_argument);
  EXPECT_THROW(m.reset(Eigen::Vector4d(1, 2, 3, std::numeric_limits<double>::infinity())),
               std::invalid_argument);
}

TEST(PressureMapping, PassThroughClampsAndSlews) {
  PressureMapping m(nominal(2), 0.001);
  const Eigen::VectorXd& p = m.passThrough(Eigen::Vector4d(10.0, 20.0, -5.0, 170.0));
  EXPECT_EQ(p, Eigen::Vector4d(10.0, 20.0, 0.0, 150.0));
  EXPECT_FALSE(m.saturated()[0]);
  EXPECT_TRUE(m.saturated()[1]);

  Eigen::Vector4d direct(-1.0, 75.0, 151.0, std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(softarm::clampChamberPressures(nominal(2), direct));
  EXPECT_EQ(direct.head<3>(), Eigen::Vector3d(0.0, 75.0, 150.0));
  EXPECT_TRUE(std::isnan(direct[3]));
  Eigen::Vector2d inside(0.0, 150.0);
  EXPECT_FALSE(softarm::clampChamberPressures(nominal(1), inside));
}

TEST(PressureMapping, RejectsBadLimitsByName) {
  auto rejected = [](const PressureLimits& l, double dt = 0.001) {
    try {
      PressureMapping m(l, dt);
    } catch (const softarm::InvalidParameter& e) {
      return e.parameter();
    }
    return std::string("(accepted)");
  };
  PressureLimits l = nominal(3);
  l.alpha[1] = 0.0;
  EXPECT_EQ(rejected(l), "alpha[1]");
  l = nominal(3);
  l.p_max = 0.0;
  EXPECT_EQ(rejected(l), "p_max");
  l = nominal(3);
  l.p_bias = 151.0;
  EXPECT_EQ(rejected(l), "p_bias");
  l = nominal(3);
  l.slew_rate = -1.0;
  EXPECT_EQ(rejected(l), "slew_rate");
  EXPECT_EQ(rejected(nominal(3), 0.0), "dt");
  EXPECT_EQ(rejected(nominal(0)), "alpha");
}

TEST(ActuationConfig, ParsesAndNamesBadKeys) {
  const Eigen::VectorXd alpha = Eigen::VectorXd::Constant(3, 0.004);
  auto parse = [&](const std::string& text) {
    return softarm::parsePressureLimits(
        softarm::detail::YamlSection(YAML::Load(text), "controller.actuation", "test.yaml"), 3,
        alpha);
  };
  const auto l = parse("p_bias: 40\np_min: 5\np_max: 120\nslew_rate: 500\n");
  EXPECT_EQ(l.alpha, alpha);
  EXPECT_EQ(l.p_bias, 40.0);
  EXPECT_EQ(l.p_min, 5.0);
  EXPECT_EQ(l.p_max, 120.0);
  EXPECT_EQ(l.slew_rate, 500.0);
  EXPECT_EQ(parse("p_bias: 50\np_min: 0\np_max: 150\n").slew_rate, 0.0);
  auto key = [&](const std::string& text) {
    return softarm::testing::configErrorKey([&] { parse(text); });
  };
  EXPECT_EQ(key("p_bias: 50\np_min: 10\np_max: 10\n"), "controller.actuation.p_max");
  EXPECT_EQ(key("p_bias: 200\np_min: 0\np_max: 150\n"), "controller.actuation.p_bias");
  EXPECT_EQ(key("p_bias: 50\np_min: 0\np_max: 150\nslew_rate: -1\n"),
            "controller.actuation.slew_rate");
  EXPECT_EQ(key("p_bias: 50\np_max: 150\n"), "controller.actuation.p_min");
  EXPECT_EQ(key("p_bias: 50\np_min: 0\np_max: 150\nalpha: 1\n"), "controller.actuation.alpha");
}

TEST(PressureMapping, MapAndPassThroughDoNotAllocate) {
  PressureLimits l = nominal(5);
  l.slew_rate = 500.0;
  PressureMapping m(l, 0.001);
  const Eigen::VectorXd tau = Eigen::VectorXd::LinSpaced(5, -1.0, 1.0);
  Eigen::VectorXd direct = Eigen::VectorXd::LinSpaced(10, -10.0, 200.0), back(5);
  softarm::testing::AllocationCounter counter;
  for (int k = 0; k < 100; ++k) {
    m.map(tau);
    m.passThrough(direct);
    m.torqueFromPressures(m.pressures(), back);
  }
  softarm::clampChamberPressures(l, direct);
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace
