// The arm and state of every timed call: those of cpp/bench/model_bench.cpp
// (its nominal(n) and State: L = 0.1 m, mu = 0.05 kg, gravity on; q, dq, v, a
// uniform in [-0.5, 0.5] from mt19937(7), drawn in the same order), so the
// Pinocchio figures sit beside the model section's on the same inputs, and the
// agreement check covers exactly the states that are timed.
#pragma once

#include <Eigen/Core>
#include <random>

#include "softarm/model.hpp"

namespace softarm::pinref {

inline ModelParameters nominalArm(int n) {
  ModelParameters p;
  p.lengths = Eigen::VectorXd::Constant(n, 0.1);
  p.masses = Eigen::VectorXd::Constant(n, 0.05);
  p.stiffness = Eigen::VectorXd::Constant(n, 0.4);
  p.damping = Eigen::VectorXd::Constant(n, 0.03);
  p.gravity = {0.0, -9.81};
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

}  // namespace softarm::pinref
