// Shared helpers of the C++ tests: random arms and states with fixed seeds.
#pragma once

#include <Eigen/Core>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "softarm/config_error.hpp"
#include "softarm/kinematics.hpp"
#include "softarm/model.hpp"

namespace softarm::testing {

// A temporary file path of this test alone: ctest runs tests as parallel
// processes, and a fixed name in TempDir() is read by one while another writes it.
inline std::string uniqueTempPath(const std::string& name) {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string test = info ? std::string(info->test_suite_name()) + "." + info->name() : "none";
  return ::testing::TempDir() + "/softarm_" + std::to_string(::getpid()) + "_" + test + "_" + name;
}

inline ModelParameters randomParameters(int n, std::mt19937& rng, bool with_gravity = true,
                                        bool with_inertia = true) {
  std::uniform_real_distribution<double> len(0.05, 0.2), mass(0.02, 0.1), k(0.1, 1.0),
      d(0.01, 0.1), inertia(1e-5, 1e-4), g(-9.81, 9.81), b(-1.0, 1.0);
  ModelParameters p;
  p.lengths.resize(n);
  p.masses.resize(n);
  p.stiffness.resize(n);
  p.damping.resize(n);
  p.inertias.resize(n);
  for (int i = 0; i < n; ++i) {
    p.lengths[i] = len(rng);
    p.masses[i] = mass(rng);
    p.stiffness[i] = k(rng);
    p.damping[i] = d(rng);
    p.inertias[i] = with_inertia ? inertia(rng) : 0.0;
  }
  if (with_gravity) p.gravity = {g(rng), g(rng)};
  p.base = {b(rng), b(rng), 3.0 * b(rng)};
  return p;
}

inline Eigen::VectorXd randomVector(int n, std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = u(rng);
  return v;
}

// The key named by the ConfigError that parse() throws, or "(accepted)".
template <class Parse>
std::string configErrorKey(Parse&& parse) {
  try {
    parse();
  } catch (const ConfigError& e) {
    return e.key();
  }
  return "(accepted)";
}

// (2, n) Jacobian of frame k's position by central differences of
// forwardKinematics (h^2 error ~1e-12): the reference for analytic Jacobians.
inline Eigen::MatrixXd frameJacobianByDifferences(const Model& model, Data& data,
                                                  const Eigen::VectorXd& q, int frame) {
  const double h = 1e-6;
  Eigen::MatrixXd J(2, model.n());
  for (int j = 0; j < model.n(); ++j) {
    Eigen::VectorXd qp = q, qm = q;
    qp[j] += h;
    qm[j] -= h;
    const Eigen::MatrixX3d fp = forwardKinematics(model, data, qp);
    const Eigen::MatrixX3d fm = forwardKinematics(model, data, qm);
    J.col(j) = (fp.row(frame).head<2>() - fm.row(frame).head<2>()).transpose() / (2 * h);
  }
  return J;
}

}  // namespace softarm::testing
