// Dynamics: B against its definition through the augmented robot, the
// Christoffel structure of C (from finite differences of B), skew-symmetry,
// G = dV/dq, the O(n) products against the matrix forms, inverse/forward
// dynamics, and smoothness through q = 0.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "softarm/dynamics.hpp"
#include "softarm/kinematics.hpp"
#include "test_util.hpp"

namespace {

using softarm::testing::randomParameters;
using softarm::testing::randomVector;

// B from its definition: sum of mu_i Jc_i^T Jc_i + I_i Jphi_i^T Jphi_i with
// the mass-point Jacobians taken by central differences of the positions.
Eigen::MatrixXd inertiaByDefinition(const softarm::Model& model, softarm::Data& data,
                                    const Eigen::VectorXd& q) {
  const int n = model.n();
  const double h = 1e-6;
  std::vector<Eigen::MatrixXd> Jc(n, Eigen::MatrixXd::Zero(2, n));
  for (int j = 0; j < n; ++j) {
    Eigen::VectorXd qp = q, qm = q;
    qp[j] += h;
    qm[j] -= h;
    const Eigen::Matrix2Xd cp = softarm::massPointPositions(model, data, qp);
    const Eigen::Matrix2Xd cm = softarm::massPointPositions(model, data, qm);
    for (int i = 0; i < n; ++i) Jc[i].col(j) = (cp.col(i) - cm.col(i)) / (2 * h);
  }
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    Eigen::RowVectorXd Jphi = Eigen::RowVectorXd::Zero(n);
    Jphi.head(i).setOnes();
    Jphi[i] = 0.5;
    B += model.masses()[i] * Jc[i].transpose() * Jc[i] +
         model.inertias()[i] * Jphi.transpose() * Jphi;
  }
  return B;
}

std::vector<Eigen::MatrixXd> inertiaPartials(const softarm::Model& model, softarm::Data& data,
                                             const Eigen::VectorXd& q, double h) {
  std::vector<Eigen::MatrixXd> dB;
  for (int k = 0; k < model.n(); ++k) {
    Eigen::VectorXd qp = q, qm = q;
    qp[k] += h;
    qm[k] -= h;
    const Eigen::MatrixXd Bp = softarm::inertiaMatrix(model, data, qp);
    const Eigen::MatrixXd Bm = softarm::inertiaMatrix(model, data, qm);
    dB.push_back((Bp - Bm) / (2 * h));
  }
  return dB;
}

class DynamicsTest : public ::testing::TestWithParam<int> {};

TEST_P(DynamicsTest, InertiaEqualsDefinitionAndIsSymmetricPositiveDefinite) {
  const int n = GetParam();
  std::mt19937 rng(100 + n);
  softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  for (double scale : {0.0, 1e-7, 1.0, 3.0}) {
    const Eigen::VectorXd q = randomVector(n, rng, scale);
    const Eigen::MatrixXd B = softarm::inertiaMatrix(model, data, q);
    const Eigen::MatrixXd ref = inertiaByDefinition(model, data, q);
    EXPECT_LE((B - ref).norm(), 1e-8 * ref.norm()) << "scale " << scale;
    EXPECT_LE((B - B.transpose()).norm(), 1e-15 * B.norm());
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(B).eigenvalues().minCoeff(), 0.0);
  }
}

TEST_P(DynamicsTest, CoriolisIsChristoffelOfInertiaAndSkewSymmetric) {
  const int n = GetParam();
  std::mt19937 rng(200 + n);
  softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  for (double scale : {0.0, 1e-4, 1.0, 3.0}) {
    const Eigen::VectorXd q = randomVector(n, rng, scale), dq = randomVector(n, rng, 2.0);
    const Eigen::MatrixXd C = softarm::coriolisMatrix(model, data, q, dq);
    const auto dB = inertiaPartials(model, data, q, 1e-6);
    Eigen::MatrixXd ref = Eigen::MatrixXd::Zero(n, n);
    Eigen::MatrixXd Bdot = Eigen::MatrixXd::Zero(n, n);
    for (int k = 0; k < n; ++k) Bdot += dB[k] * dq[k];
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k)
          ref(i, j) += 0.5 * (dB[k](i, j) + dB[j](i, k) - dB[i](j, k)) * dq[k];
    EXPECT_LE((C - ref).norm(), 1e-8 * (1.0 + ref.norm())) << "scale " << scale;
    const Eigen::MatrixXd N = Bdot - 2 * C;
    EXPECT_LE((N + N.transpose()).norm(), 1e-9) << "scale " << scale;
  }
}

TEST_P(DynamicsTest, GravityIsGradientOfPotential) {
  const int n = GetParam();
  std::mt19937 rng(300 + n);
  softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  auto gravityPotential = [&](const Eigen::VectorXd& q) {
    return softarm::energy(model, data, q, zero).potential -
           0.5 * q.dot(model.stiffness().cwiseProduct(q));
  };
  for (double scale : {0.0, 1.0, 3.0}) {
    const Eigen::VectorXd q = randomVector(n, rng, scale);
    const Eigen::VectorXd G = softarm::gravityVector(model, data, q);
    const double h = 1e-6;
    for (int j = 0; j < n; ++j) {
      Eigen::VectorXd qp = q, qm = q;
      qp[j] += h;
      qm[j] -= h;
      EXPECT_NEAR(G[j], (gravityPotential(qp) - gravityPotential(qm)) / (2 * h), 1e-8);
    }
  }
}

TEST_P(DynamicsTest, KineticEnergyIsHalfQuadraticFormOfInertia) {
  const int n = GetParam();
  std::mt19937 rng(400 + n);
  softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  const Eigen::VectorXd q = randomVector(n, rng, 2.0), dq = randomVector(n, rng, 2.0);
  const double ke = softarm::energy(model, data, q, dq).kinetic;
  const Eigen::MatrixXd B = softarm::inertiaMatrix(model, data, q);
  EXPECT_NEAR(ke, 0.5 * dq.dot(B * dq), 1e-14 * (1 + ke));
}

TEST_P(DynamicsTest, InverseAndForwardDynamicsAreInverses) {
  const int n = GetParam();
  std::mt19937 rng(500 + n);
  softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  const Eigen::VectorXd q = randomVector(n, rng, 2.0), dq = randomVector(n, rng, 1.0),
                        ddq = randomVector(n, rng, 5.0);
  const Eigen::Vector2d f(0.3, -0.7);
  const Eigen::VectorXd tau = softarm::inverseDynamics(model, data, q, dq, ddq, f);
  // The same through the matrices.
  const Eigen::MatrixXd B = softarm::inertiaMatrix(model, data, q);
  const Eigen::MatrixXd C = softarm::coriolisMatrix(model, data, q, dq);
  const Eigen::VectorXd G = softarm::gravityVector(model, data, q);
  const Eigen::MatrixXd J = softarm::tipJacobian(model, data, q);
  const Eigen::VectorXd ref = B * ddq + C * dq + G + model.dampingMatrix() * dq +
                              model.stiffnessMatrix() * q - J.transpose() * f;
  EXPECT_LE((tau - ref).norm(), 1e-12 * (1 + ref.norm()));
  const Eigen::VectorXd back = softarm::forwardDynamics(model, data, q, dq, tau, f);
  EXPECT_LE((back - ddq).norm(), 1e-9 * (1 + ddq.norm()));
}

INSTANTIATE_TEST_SUITE_P(SegmentCounts, DynamicsTest, ::testing::Values(1, 2, 3, 5, 8));

TEST(DynamicsProducts, EqualMatrixFormsUpTo64Segments) {
  std::mt19937 rng(77);
  for (int n : {1, 2, 3, 5, 10, 17, 32, 64}) {
    softarm::Model model(randomParameters(n, rng));
    softarm::Data data(model);
    for (int trial = 0; trial < 3; ++trial) {
      const Eigen::VectorXd q = randomVector(n, rng, 1.5), dq = randomVector(n, rng, 1.0),
                            v = randomVector(n, rng, 1.0), a = randomVector(n, rng, 3.0);
      const Eigen::Vector2d f = randomVector(2, rng, 1.0);
      const Eigen::MatrixXd B = softarm::inertiaMatrix(model, data, q);
      const Eigen::MatrixXd C = softarm::coriolisMatrix(model, data, q, dq);
      const Eigen::VectorXd G = softarm::gravityVector(model, data, q);
      const Eigen::MatrixXd J = softarm::tipJacobian(model, data, q);
      const Eigen::VectorXd ref = C * v + B * a + G;
      const Eigen::VectorXd prod = softarm::biasProduct(model, data, q, dq, v, a);
      EXPECT_LE((prod - ref).norm(), 1e-11 * (1 + ref.norm())) << "n " << n;
      const Eigen::VectorXd jtf_ref = J.transpose() * f;
      const Eigen::VectorXd jtf = softarm::jacobianTransposeTimes(model, data, q, f);
      EXPECT_LE((jtf - jtf_ref).norm(), 1e-12 * (1 + jtf_ref.norm())) << "n " << n;
    }
  }
}

TEST(DynamicsProducts, ChristoffelProductIsSymmetricInItsVelocities) {
  // C(q, dq) v = C(q, v) dq holds for the Christoffel C only.
  std::mt19937 rng(78);
  softarm::Model model(randomParameters(6, rng));
  softarm::Data data(model);
  const Eigen::VectorXd q = randomVector(6, rng, 2.0), dq = randomVector(6, rng, 1.0),
                        v = randomVector(6, rng, 1.0);
  const Eigen::VectorXd a = softarm::coriolisMatrix(model, data, q, dq) * v;
  const Eigen::VectorXd b = softarm::coriolisMatrix(model, data, q, v) * dq;
  EXPECT_LE((a - b).norm(), 1e-13);
}

TEST(DynamicsProducts, AllTermsAgreeWithIndividualCalls) {
  std::mt19937 rng(79);
  softarm::Model model(randomParameters(5, rng));
  softarm::Data data(model), other(model);
  const Eigen::VectorXd q = randomVector(5, rng, 1.0), dq = randomVector(5, rng, 1.0);
  softarm::computeAllTerms(model, data, q, dq);
  EXPECT_EQ(data.B, softarm::inertiaMatrix(model, other, q));
  EXPECT_EQ(data.C, softarm::coriolisMatrix(model, other, q, dq));
  EXPECT_EQ(data.G, softarm::gravityVector(model, other, q));
  EXPECT_EQ(data.J, softarm::tipJacobian(model, other, q));
}

// Smoothness through q_i = 0: values at 0 and at +-1e-9 agree to 1e-12
// relative; one-sided finite-difference slopes of B, G, J, C agree on both
// sides of 0 and at +-1e-4, +-1e-2 with the central slope (no kink).
TEST(Smoothness, TermsAndDerivativesContinuousThroughZero) {
  std::mt19937 rng(81);
  softarm::Model model(randomParameters(3, rng));
  softarm::Data data(model);
  const Eigen::VectorXd dq = randomVector(3, rng, 1.0);
  auto terms = [&](const Eigen::VectorXd& q) {
    softarm::computeAllTerms(model, data, q, dq);
    Eigen::VectorXd all(3 * 3 * 2 + 3 + 2 * 3);
    all << Eigen::Map<const Eigen::VectorXd>(data.B.data(), 9),
        Eigen::Map<const Eigen::VectorXd>(data.C.data(), 9), data.G,
        Eigen::Map<const Eigen::VectorXd>(data.J.data(), 6);
    return all;
  };
  const Eigen::VectorXd base = randomVector(3, rng, 0.5);
  for (int seg = 0; seg < 3; ++seg) {
    auto at = [&](double x) {
      Eigen::VectorXd q = base;
      q[seg] = x;
      return terms(q);
    };
    const Eigen::VectorXd v0 = at(0.0);
    // First derivative: central differences with step h around each point.
    const double h = 1e-5;
    auto slope = [&](double x) { return Eigen::VectorXd((at(x + h) - at(x - h)) / (2 * h)); };
    // Values at +-1e-9 are the value at 0 moved along the slope: what is left
    // is rounding (a wrong or clamped limit leaves far more).
    for (double x : {1e-9, -1e-9}) {
      EXPECT_LE((at(x) - v0 - x * slope(0.0)).norm(), 1e-12 * v0.norm());
    }
    auto curvature = [&](double x) {
      return Eigen::VectorXd((at(x + h) - 2 * at(x) + at(x - h)) / (h * h));
    };
    const Eigen::VectorXd s0 = slope(0.0), c0 = curvature(1e-3);
    for (double x : {1e-9, -1e-9}) EXPECT_LE((slope(x) - s0).norm(), 1e-7 * (1 + s0.norm()));
    for (double x : {1e-4, -1e-4}) EXPECT_LE((slope(x) - s0).norm(), 2e-3 * (1 + s0.norm()));
    for (double x : {1e-2, -1e-2}) EXPECT_LE((slope(x) - s0).norm(), 0.2 * (1 + s0.norm()));
    // Second derivative: the same value either side of 0 (a wrong limit or a
    // clamp shows up as a jump here).
    const Eigen::VectorXd cp = curvature(2e-3), cm = curvature(-2e-3);
    EXPECT_LE((cp - cm).norm(), 1e-2 * (1 + c0.norm()));
  }
}

}  // namespace
