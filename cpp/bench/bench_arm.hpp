// The arm and state of every timed model call: L = 0.1 m, mu = 0.05 kg,
// gravity on; q, dq, v, a uniform in [-0.5, 0.5] from mt19937(7), drawn in
// that order. The model benchmarks (model_bench.cpp) and the Pinocchio
// reference (pinocchio/) both time on them, so the Pinocchio figures sit beside
// the model section's on the same inputs, and its agreement check covers
// exactly the states that are timed. (softarm.bench.numpy_timing draws the
// numpy reference's the same way.)
#pragma once

#include <Eigen/Core>
#include <random>

#include "softarm/model.hpp"

namespace softarm::bench {

inline ModelParameters nominalArm(int n) {
  ModelParameters p;
  p.lengths = Eigen::VectorXd::Constant(n, 0.1);
  p.masses = Eigen::VectorXd::Constant(n, 0.05);
  p.stiffness = Eigen::VectorXd::Constant(n, 0.4);
  p.damping = Eigen::VectorXd::Constant(n, 0.03);
  p.gravity = {0.0, -9.81};  // exercises the gravity path too
  return p;
}

struct BenchState {
  explicit BenchState(int n) : q(n), dq(n), v(n), a(n) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    for (int i = 0; i < n; ++i) q[i] = u(rng), dq[i] = u(rng), v[i] = u(rng), a[i] = u(rng);
  }
  Eigen::VectorXd q, dq, v, a;
};

}  // namespace softarm::bench
