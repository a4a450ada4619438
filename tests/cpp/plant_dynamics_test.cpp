// The plant's right-hand side against independent assemblies of the same
// physics: the core's forwardDynamics with the tip force f_ext (a different
// code path from the plant's frame forces), Jacobians by central differences of
// the kinematics, the penalty and friction laws written out here; the contact
// modes, the valve lag and the no-allocation property.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/kinematics.hpp"
#include "softarm/plant/plant_dynamics.hpp"
#include "softarm/plant/valve_lag.hpp"
#include "test_util.hpp"

namespace {

using softarm::plant::ContactMode;
using softarm::plant::PlantConfig;
using softarm::plant::PlantDynamics;

std::string exact(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

// Three segments, a horizontal wall y = wall_y (outward -y: the arm is below).
std::string config3(double wall_y, const std::string& points, const std::string& friction) {
  return "robot: {segments: 3, lengths: [0.1, 0.12, 0.08], masses: [0.05, 0.04, 0.03], "
         "inertias: [1e-5, 2e-5, 1e-5], stiffness: [0.4, 0.5, 0.3], damping: [0.03, 0.02, 0.04], "
         "actuator_gain: [0.004, 0.003, 0.005], gravity: [0.5, -2.0], base: [0.01, -0.02, 0.1]}\n"
         "surfaces: [{type: line, a: [1.0, " + exact(wall_y) + "], b: [-1.0, " + exact(wall_y) +
         "]}]\n"
         "plant:\n  period: 0.001\n"
         "  initial: {pressures: [60, 40, 55, 45, 30, 70]}\n"
         "  contact: {points: " + points + ", stiffness: 800.0, damping: 3.0, friction: 0.3, "
         "regularization_velocity: 0.01}\n"
         "  friction: " + friction + "\n";
}

const std::string kNoFriction = "{viscous: 0.0, coulomb: 0.0}";


// The penalty law for the wall y = wall_y with outward normal -y.
Eigen::Vector2d wallForce(const Eigen::Vector2d& x, const Eigen::Vector2d& v, double wall_y) {
  const Eigen::Vector2d normal(0.0, -1.0);
  const double phi = x.y() - wall_y, phi_dot = v.y();
  const double fn = 800.0 * phi + 3.0 * phi_dot;
  if (phi <= 0.0 || fn <= 0.0) return Eigen::Vector2d::Zero();
  const Eigen::Vector2d vt(v.x(), 0.0);
  return fn * normal - 0.3 * fn * vt / std::sqrt(vt.squaredNorm() + 1e-4);
}

struct Arm {
  explicit Arm(const PlantConfig& c) : model(c.robot.model), data(model) {}
  softarm::Model model;
  softarm::Data data;
};

Eigen::VectorXd actuatorTorque(const PlantConfig& c, const Eigen::VectorXd& p) {
  Eigen::VectorXd tau(c.n());
  for (int i = 0; i < c.n(); ++i) tau[i] = c.robot.actuator_gain[i] * (p[2 * i] - p[2 * i + 1]);
  return tau;
}

TEST(PlantDynamics, TipContactEqualsForwardDynamicsWithTipForce) {
  const Eigen::VectorXd q = (Eigen::VectorXd(3) << 0.6, 0.7, 0.5).finished();
  const Eigen::VectorXd dq = (Eigen::VectorXd(3) << 0.3, -0.8, 1.1).finished();
  Arm arm(softarm::plant::parsePlantConfigText(config3(0.0, "tip", kNoFriction), "t"));
  const Eigen::Vector2d tip = softarm::tipPosition(arm.model, arm.data, q);
  const double wall_y = tip.y() - 0.004;  // 4 mm penetration
  const PlantConfig c = softarm::plant::parsePlantConfigText(config3(wall_y, "tip", kNoFriction), "t");
  PlantDynamics dyn(c);
  Eigen::VectorXd y(6), ydot(6);
  y << q, dq;
  dyn.initializeModes(y.data());
  ASSERT_EQ(dyn.mode(0), ContactMode::kPressing);
  dyn.derivatives(0.0, y.data(), ydot.data());

  const Eigen::Vector2d v = softarm::tipJacobian(arm.model, arm.data, q) * dq;
  const Eigen::Vector2d f = wallForce(tip, v, wall_y);
  ASSERT_GT(-f.y(), 0.0);
  const Eigen::VectorXd expected =
      softarm::forwardDynamics(arm.model, arm.data, q, dq, actuatorTorque(c, c.initial_pressures), f);
  EXPECT_EQ(ydot.head(3), dq);
  EXPECT_LT((ydot.tail(3) - expected).norm(), 1e-10 * expected.norm());

  softarm::plant::ContactOutputs out;
  dyn.contactOutputs(y.data(), out);
  EXPECT_TRUE(out.in_contact);
  EXPECT_NEAR(out.penetration, 0.004, 1e-12);
  EXPECT_LT((out.tip_force - f).norm(), 1e-12);
  EXPECT_LT((out.total_force - f).norm(), 1e-12);
}

TEST(PlantDynamics, EveryTipContactSumsFrameJacobianForces) {
  const Eigen::VectorXd q = (Eigen::VectorXd(3) << 0.9, 0.2, -0.9).finished();
  const Eigen::VectorXd dq = (Eigen::VectorXd(3) << -0.4, 0.6, 0.9).finished();
  Arm arm(softarm::plant::parsePlantConfigText(config3(0.0, "all_tips", kNoFriction), "t"));
  const Eigen::MatrixX3d frames = softarm::forwardKinematics(arm.model, arm.data, q);
  // The wall just below the highest of frames 1..3, above at least one other.
  const double wall_y = frames.col(1).tail(3).maxCoeff() - 0.01;
  const PlantConfig c =
      softarm::plant::parsePlantConfigText(config3(wall_y, "all_tips", kNoFriction), "t");
  PlantDynamics dyn(c);
  Eigen::VectorXd y(6), ydot(6);
  y << q, dq;
  dyn.initializeModes(y.data());
  dyn.derivatives(0.0, y.data(), ydot.data());

  Eigen::VectorXd tau = actuatorTorque(c, c.initial_pressures);
  int pressing = 0;
  for (int k = 1; k <= 3; ++k) {
    const Eigen::MatrixXd Jk = softarm::testing::frameJacobianByDifferences(arm.model, arm.data, q, k);
    const Eigen::Vector2d xk = frames.row(k).head<2>().transpose();
    const Eigen::Vector2d f = wallForce(xk, Jk * dq, wall_y);
    pressing += f.squaredNorm() > 0.0 ? 1 : 0;
    tau += Jk.transpose() * f;
  }
  ASSERT_GE(pressing, 1);
  const Eigen::VectorXd expected = softarm::forwardDynamics(arm.model, arm.data, q, dq, tau);
  EXPECT_LT((ydot.tail(3) - expected).norm(), 1e-7 * expected.norm());
}

TEST(PlantDynamics, FrictionIsTheMassPointsForcesThroughTheirJacobians) {
  const std::string friction = "{viscous: [0.05, 0.02, 0.08], coulomb: 0.03, "
                               "normal_acceleration: 9.81, regularization_velocity: 0.02}";
  const PlantConfig c = softarm::plant::parsePlantConfigText(config3(5.0, "tip", friction), "t");
  Arm arm(c);
  PlantDynamics dyn(c);
  const Eigen::VectorXd q = (Eigen::VectorXd(3) << 0.4, -1.1, 0.8).finished();
  const Eigen::VectorXd dq = (Eigen::VectorXd(3) << 0.7, 0.2, -1.5).finished();
  Eigen::VectorXd y(6);
  y << q, dq;
  const Eigen::VectorXd got = dyn.frictionForce(y.data());

  const double h = 1e-6;
  Eigen::VectorXd expected = Eigen::VectorXd::Zero(3);
  std::vector<Eigen::MatrixXd> Jc(3, Eigen::MatrixXd(2, 3));
  for (int j = 0; j < 3; ++j) {
    Eigen::VectorXd qp = q, qm = q;
    qp[j] += h;
    qm[j] -= h;
    const Eigen::Matrix2Xd cp = softarm::massPointPositions(arm.model, arm.data, qp);
    const Eigen::Matrix2Xd cm = softarm::massPointPositions(arm.model, arm.data, qm);
    for (int i = 0; i < 3; ++i) Jc[i].col(j) = (cp.col(i) - cm.col(i)) / (2 * h);
  }
  const double viscous[3] = {0.05, 0.02, 0.08};
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2d v = Jc[i] * dq;
    const double coulomb = 0.03 * c.robot.model.masses[i] * 9.81;
    const Eigen::Vector2d f = -viscous[i] * v - coulomb * v / std::sqrt(v.squaredNorm() + 4e-4);
    expected += Jc[i].transpose() * f;
  }
  EXPECT_LT((got - expected).norm(), 1e-8 * expected.norm());

  // derivatives() applies exactly that generalised force.
  Eigen::VectorXd ydot(6);
  dyn.derivatives(0.0, y.data(), ydot.data());
  const Eigen::VectorXd ddq = softarm::forwardDynamics(
      arm.model, arm.data, q, dq, actuatorTorque(c, c.initial_pressures) + expected);
  EXPECT_LT((ydot.tail(3) - ddq).norm(), 1e-7 * ddq.norm());
}

TEST(PlantDynamics, ModesRootsAndTransitions) {
  const PlantConfig c = softarm::plant::parsePlantConfigText(config3(0.0, "tip", kNoFriction), "t");
  Arm arm(c);
  const Eigen::VectorXd q = (Eigen::VectorXd(3) << 0.6, 0.7, 0.5).finished();
  const double tip_y = softarm::tipPosition(arm.model, arm.data, q).y();
  const double vy_per_unit = (softarm::tipJacobian(arm.model, arm.data, q) * Eigen::Vector3d(0, 0, 1)).y();
  auto dynamicsAt = [&](double wall_y) {
    return PlantDynamics(softarm::plant::parsePlantConfigText(config3(wall_y, "tip", kNoFriction), "t"));
  };
  Eigen::VectorXd y(6);
  double g[2];
  int dir[2];
  {  // outside: root = phi (< 0), rising
    PlantDynamics d = dynamicsAt(tip_y + 0.01);
    y << q, Eigen::VectorXd::Zero(3);
    d.initializeModes(y.data());
    EXPECT_EQ(d.mode(0), ContactMode::kOutside);
    d.rootFunctions(y.data(), g);
    d.rootDirections(dir);
    EXPECT_NEAR(g[0], -0.01, 1e-12);
    EXPECT_EQ(g[1], 1.0);
    EXPECT_EQ(dir[0], 1);
    EXPECT_EQ(dir[1], 0);
    std::vector<softarm::plant::ContactEvent> events;
    const int found[2] = {1, 0};
    EXPECT_EQ(d.applyRoots(0.25, found, events), 1);
    EXPECT_EQ(d.mode(0), ContactMode::kPressing);
    ASSERT_EQ(events.size(), 1u);
    EXPECT_EQ(events[0].kind, softarm::plant::ContactEvent::Kind::kOnset);
    EXPECT_EQ(events[0].time, 0.25);
    EXPECT_EQ(events[0].frame, 3);
  }
  {  // penetrating but retracting fast: SEPARATING, roots phi (falling) and lambda (rising)
    PlantDynamics d = dynamicsAt(tip_y - 0.001);
    const double dq3 = -10.0 / vy_per_unit;  // tip velocity -10 m/s in y: lambda = 0.8 - 30 < 0
    y << q, 0.0, 0.0, dq3;
    d.initializeModes(y.data());
    EXPECT_EQ(d.mode(0), ContactMode::kSeparating);
    d.rootFunctions(y.data(), g);
    d.rootDirections(dir);
    EXPECT_NEAR(g[0], 0.001, 1e-12);
    EXPECT_NEAR(g[1], 800.0 * 0.001 + 3.0 * (-10.0), 1e-9);
    EXPECT_EQ(dir[0], -1);
    EXPECT_EQ(dir[1], 1);
    softarm::plant::ContactOutputs out;
    d.contactOutputs(y.data(), out);
    EXPECT_FALSE(out.in_contact);  // the surface does not pull
    EXPECT_EQ(out.tip_force, Eigen::Vector2d::Zero());
    EXPECT_NEAR(out.penetration, 0.001, 1e-12);
  }
  {  // pressing: root = lambda, falling; release then SEPARATING (d_n > 0)
    PlantDynamics d = dynamicsAt(tip_y - 0.001);
    y << q, Eigen::VectorXd::Zero(3);
    d.initializeModes(y.data());
    EXPECT_EQ(d.mode(0), ContactMode::kPressing);
    d.rootFunctions(y.data(), g);
    EXPECT_NEAR(g[0], 0.8, 1e-9);
    std::vector<softarm::plant::ContactEvent> events;
    const int found[2] = {-1, 0};
    d.applyRoots(0.5, found, events);
    EXPECT_EQ(d.mode(0), ContactMode::kSeparating);
    EXPECT_EQ(events.back().kind, softarm::plant::ContactEvent::Kind::kRelease);
  }
}

// Valve limits [0, 150] kPa for `segments` segments (2 chambers each).
softarm::PressureLimits valveLimits(int segments) {
  softarm::PressureLimits limits;
  limits.alpha = Eigen::VectorXd::Constant(segments, 0.004);
  limits.p_min = 0.0;
  limits.p_max = 150.0;
  limits.p_bias = 0.0;
  return limits;
}

TEST(ValveLag, ClosedFormAndClamp) {
  const softarm::PressureLimits limits = valveLimits(1);
  const Eigen::Vector2d tau(0.02, 0.05);
  softarm::plant::ValveLag lag(limits, tau, Eigen::Vector2d(50.0, 50.0));
  Eigen::VectorXd p(2);
  lag.pressuresAt(3.0, p);
  EXPECT_EQ(p, Eigen::Vector2d(50.0, 50.0));
  lag.command(1.0, Eigen::Vector2d(200.0, 20.0));  // 200 is clamped to 150
  EXPECT_EQ(lag.command(), Eigen::VectorXd(Eigen::Vector2d(150.0, 20.0)));
  lag.pressuresAt(1.03, p);
  EXPECT_NEAR(p[0], 150.0 - 100.0 * std::exp(-0.03 / 0.02), 1e-12);
  EXPECT_NEAR(p[1], 20.0 + 30.0 * std::exp(-0.03 / 0.05), 1e-12);
  // A later command continues from the pressures reached, without a jump.
  lag.command(1.03, Eigen::Vector2d(0.0, 0.0));
  Eigen::VectorXd q(2);
  lag.pressuresAt(1.03, q);
  EXPECT_NEAR((q - p).norm(), 0.0, 1e-12);
}

// Equal time constants take the one-exponential path; it is the same lag.
TEST(ValveLag, EqualTimeConstantsAreTheSameLag) {
  const softarm::PressureLimits limits = valveLimits(2);
  const Eigen::Vector4d tau = Eigen::Vector4d::Constant(0.03);
  const Eigen::Vector4d start(10.0, 20.0, 30.0, 40.0), target(100.0, 0.0, 60.0, 140.0);
  softarm::plant::ValveLag lag(limits, tau, start);
  lag.command(0.5, target);
  Eigen::VectorXd p(4);
  lag.pressuresAt(0.52, p);
  for (int j = 0; j < 4; ++j) {
    EXPECT_NEAR(p[j], target[j] + (start[j] - target[j]) * std::exp(-0.02 / 0.03), 1e-12) << j;
  }
}

TEST(PlantDynamics, RightHandSideAndRootsDoNotAllocate) {
  const std::string friction = "{viscous: 0.05, coulomb: 0.03}";
  const PlantConfig c = softarm::plant::parsePlantConfigText(config3(0.1, "all_tips", friction), "t");
  PlantDynamics dyn(c);
  Eigen::VectorXd y(6), ydot(6), g(dyn.numRootFunctions());
  y << 0.9, 0.2, -0.9, 0.1, 0.2, 0.3;
  dyn.initializeModes(y.data());
  dyn.derivatives(0.0, y.data(), ydot.data());  // warm-up
  softarm::testing::AllocationCounter counter;
  for (int i = 0; i < 10; ++i) {
    dyn.derivatives(0.001 * i, y.data(), ydot.data());
    dyn.rootFunctions(y.data(), g.data());
    dyn.setCommand(0.001 * i, c.initial_pressures);
  }
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace
