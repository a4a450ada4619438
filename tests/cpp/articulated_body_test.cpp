// The O(n) articulated-body forward dynamics against the dense reference
// (forwardDynamics: B formed and Cholesky-factored) for n = 1..128, against
// inverseDynamics (its residual, no solve involved), at q = 0 exactly, at
// q_i ~ 1e-9 and with large dq; smoothness through q_i = 0; no allocation.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "alloc_counter.hpp"
#include "softarm/articulated_body.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/kinematics.hpp"
#include "test_util.hpp"

namespace {

using softarm::testing::randomParameters;
using softarm::testing::randomVector;

constexpr double kTolerance = 1e-10;

struct State {
  const char* name;
  Eigen::VectorXd q, dq, tau;
  Eigen::Vector2d f;
};

// The states the brief names: generic, q = 0 exactly, q ~ 1e-9, large dq, and
// a mix of exact zeros, tiny and large curvatures in one arm.
std::vector<State> states(int n, std::mt19937& rng) {
  std::vector<State> s;
  auto tau = [&] { return randomVector(n, rng, 0.5); };
  auto f = [&] { return Eigen::Vector2d(randomVector(2, rng, 1.0)); };
  s.push_back({"generic", randomVector(n, rng, 1.5), randomVector(n, rng, 1.0), tau(), f()});
  s.push_back({"q = 0", Eigen::VectorXd::Zero(n), randomVector(n, rng, 1.0), tau(), f()});
  s.push_back({"q ~ 1e-9", randomVector(n, rng, 1e-9), randomVector(n, rng, 1.0), tau(), f()});
  s.push_back({"large dq", randomVector(n, rng, 2.0), randomVector(n, rng, 30.0), tau(), f()});
  Eigen::VectorXd mixed = randomVector(n, rng, 3.0);
  for (int i = 0; i < n; i += 3) mixed[i] = 0.0;
  for (int i = 1; i < n; i += 3) mixed[i] *= 1e-9;
  s.push_back({"mixed", mixed, randomVector(n, rng, 5.0), tau(), f()});
  return s;
}

// Scaled difference: ||B (ddq - ddq_dense)|| / (||B|| (1 + ||ddq_dense||)), the
// difference in the force space where both algorithms are backward stable. The
// plain relative difference of ddq grows with cond(B) (about 1e9 at n = 128 for
// these arms), and it is the dense Cholesky solve that loses those digits: its
// inverse-dynamics residual is 100x the recursion's there (next test).
struct Difference {
  double scaled;  // as above
  double plain;   // ||ddq - ddq_dense|| / (1 + ||ddq_dense||)
};

Difference againstDense(const softarm::Model& model, const State& s) {
  softarm::Data dense(model), aba(model);
  const Eigen::VectorXd ref = softarm::forwardDynamics(model, dense, s.q, s.dq, s.tau, s.f);
  const Eigen::VectorXd ddq = softarm::articulatedBodyForwardDynamics(model, aba, s.q, s.dq, s.tau, s.f);
  const Eigen::MatrixXd B = softarm::inertiaMatrix(model, dense, s.q);
  const double size = 1.0 + ref.lpNorm<Eigen::Infinity>();
  return {(B * (ddq - ref)).lpNorm<Eigen::Infinity>() / (B.lpNorm<Eigen::Infinity>() * size),
          (ddq - ref).lpNorm<Eigen::Infinity>() / size};
}

TEST(ArticulatedBody, EqualsDenseForwardDynamicsUpTo128Segments) {
  std::mt19937 rng(1500);
  double worst = 0.0;
  for (int n = 1; n <= 128; ++n) {
    softarm::Model model(randomParameters(n, rng));
    for (const State& s : states(n, rng)) {
      const Difference d = againstDense(model, s);
      worst = std::max(worst, d.scaled);
      EXPECT_LE(d.scaled, kTolerance) << "n " << n << ", " << s.name;
      // Where B is well conditioned the accelerations themselves agree.
      if (n <= 8) {
        EXPECT_LE(d.plain, kTolerance) << "n " << n << ", " << s.name;
      }
    }
  }
  RecordProperty("worst_scaled_difference", std::to_string(worst));
}

// Independent of any factorisation: tau back through the O(n) inverse dynamics
// (its own recursion, no solve) at the recursion's ddq. Scaled by the sizes of
// the terms that cancel in it.
TEST(ArticulatedBody, InverseDynamicsOfItsAccelerationGivesBackTau) {
  std::mt19937 rng(1501);
  for (int n : {1, 2, 3, 7, 16, 33, 64, 128}) {
    softarm::Model model(randomParameters(n, rng));
    softarm::Data data(model);
    for (const State& s : states(n, rng)) {
      const Eigen::VectorXd ddq =
          softarm::articulatedBodyForwardDynamics(model, data, s.q, s.dq, s.tau, s.f);
      const Eigen::MatrixXd B = softarm::inertiaMatrix(model, data, s.q);
      const Eigen::VectorXd bias = softarm::biasProduct(model, data, s.q, s.dq, s.dq, data.zeros);
      const double scale = s.tau.lpNorm<Eigen::Infinity>() +
                           (B.cwiseAbs() * ddq.cwiseAbs()).lpNorm<Eigen::Infinity>() +
                           bias.lpNorm<Eigen::Infinity>() + 1e-3;
      const Eigen::VectorXd back = softarm::inverseDynamics(model, data, s.q, s.dq, ddq, s.f);
      EXPECT_LE((back - s.tau).lpNorm<Eigen::Infinity>(), 1e-12 * scale) << "n " << n << ", " << s.name;
    }
  }
}

TEST(ArticulatedBody, WithoutGravityInertiaOrDampingToo) {
  std::mt19937 rng(1502);
  for (int n : {1, 4, 25}) {
    softarm::ModelParameters p = randomParameters(n, rng, /*with_gravity=*/false, /*with_inertia=*/false);
    p.damping.setZero();
    p.stiffness.setZero();
    softarm::Model model(p);
    for (const State& s : states(n, rng)) {
      EXPECT_LE(againstDense(model, s).scaled, kTolerance) << "n " << n << ", " << s.name;
    }
  }
}

TEST(ArticulatedBody, AtGeometryEqualsFullCall) {
  std::mt19937 rng(1503);
  softarm::Model model(randomParameters(9, rng));
  softarm::Data a(model), b(model);
  for (const State& s : states(9, rng)) {
    const Eigen::VectorXd full =
        softarm::articulatedBodyForwardDynamics(model, a, s.q, s.dq, s.tau, s.f);
    softarm::computeSegmentGeometry(model, b, s.q);
    const Eigen::VectorXd at =
        softarm::articulatedBodyForwardDynamicsAtGeometry(model, b, s.q, s.dq, s.tau, s.f);
    EXPECT_EQ(full, at) << s.name;
  }
}

// Through q_i = 0 the recursion's ddq is the same smooth function the dense
// one is: values at +-1e-9 lie on the slope at 0 to rounding, slopes agree on
// both sides, and the one-sided slopes match the dense reference's.
TEST(ArticulatedBody, SmoothThroughZeroCurvature) {
  std::mt19937 rng(1504);
  const int n = 4;
  softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model), dense(model);
  const Eigen::VectorXd base = randomVector(n, rng, 0.5), dq = randomVector(n, rng, 1.0),
                        tau = randomVector(n, rng, 0.5);
  const Eigen::Vector2d f(0.2, -0.4);
  for (int seg = 0; seg < n; ++seg) {
    auto at = [&](double x) {
      Eigen::VectorXd q = base;
      q[seg] = x;
      return Eigen::VectorXd(softarm::articulatedBodyForwardDynamics(model, data, q, dq, tau, f));
    };
    auto ref = [&](double x) {
      Eigen::VectorXd q = base;
      q[seg] = x;
      return Eigen::VectorXd(softarm::forwardDynamics(model, dense, q, dq, tau, f));
    };
    const double h = 1e-5;
    auto slope = [&](double x) { return Eigen::VectorXd((at(x + h) - at(x - h)) / (2 * h)); };
    const Eigen::VectorXd v0 = at(0.0), s0 = slope(0.0);
    for (double x : {1e-9, -1e-9}) {
      EXPECT_LE((at(x) - v0 - x * s0).norm(), 1e-12 * (1 + v0.norm())) << "segment " << seg;
      EXPECT_LE((slope(x) - s0).norm(), 1e-6 * (1 + s0.norm())) << "segment " << seg;
    }
    const Eigen::VectorXd s_ref = (ref(h) - ref(-h)) / (2 * h);
    EXPECT_LE((s0 - s_ref).norm(), 1e-5 * (1 + s_ref.norm())) << "segment " << seg;
    for (double x : {1e-4, -1e-4}) EXPECT_LE((slope(x) - s0).norm(), 2e-3 * (1 + s0.norm()));
  }
}

TEST(ArticulatedBody, DoesNotAllocate) {
  std::mt19937 rng(1505);
  softarm::Model model(randomParameters(40, rng));
  softarm::Data data(model);
  const Eigen::VectorXd q = randomVector(40, rng, 1.0), dq = randomVector(40, rng, 1.0),
                        tau = randomVector(40, rng, 0.5);
  const Eigen::Vector2d f(0.1, 0.2);
  softarm::articulatedBodyForwardDynamics(model, data, q, dq, tau, f);  // warm
  softarm::testing::AllocationCounter counter;
  for (int k = 0; k < 10; ++k) softarm::articulatedBodyForwardDynamics(model, data, q, dq, tau, f);
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace
