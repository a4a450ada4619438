// Kinematics against the product of the notes' T matrices and finite
// differences; the augmented map against its definition.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "softarm/kinematics.hpp"
#include "test_util.hpp"

namespace {

using softarm::testing::randomParameters;
using softarm::testing::randomVector;

// T_{i-1}^i as written in the notes, with the closed forms (q != 0 only).
Eigen::Matrix3d notesT(double q, double L) {
  Eigen::Matrix3d T;
  T << std::cos(q), -std::sin(q), L * std::sin(q) / q, std::sin(q), std::cos(q),
      L * (1 - std::cos(q)) / q, 0, 0, 1;
  return T;
}

Eigen::Matrix3d baseT(const Eigen::Vector3d& b) {
  Eigen::Matrix3d T;
  T << std::cos(b[2]), -std::sin(b[2]), b[0], std::sin(b[2]), std::cos(b[2]), b[1], 0, 0, 1;
  return T;
}

TEST(Kinematics, FramesEqualProductOfNotesTMatrices) {
  std::mt19937 rng(11);
  for (int n : {1, 2, 5, 9}) {
    softarm::Model model(randomParameters(n, rng));
    softarm::Data data(model);
    for (double scale : {0.3, 1.5, 3.0}) {
      const Eigen::VectorXd q = randomVector(n, rng, scale);
      const Eigen::MatrixX3d frames = softarm::forwardKinematics(model, data, q);
      Eigen::Matrix3d T = baseT(model.base());
      for (int i = 0; i <= n; ++i) {
        if (i > 0) T = T * notesT(q[i - 1], model.lengths()[i - 1]);
        EXPECT_NEAR(frames(i, 0), T(0, 2), 1e-14) << "frame " << i;
        EXPECT_NEAR(frames(i, 1), T(1, 2), 1e-14) << "frame " << i;
        // Orientation: compare rotation matrices (angles are not wrapped).
        EXPECT_NEAR(std::cos(frames(i, 2)), T(0, 0), 1e-13);
        EXPECT_NEAR(std::sin(frames(i, 2)), T(1, 0), 1e-13);
      }
    }
  }
}

// The frame orientation is carried from segment to segment by each segment's
// rotation (not recomputed from theta_i); over a long, strongly bent arm it
// must stay what cos/sin of the summed angle give, evaluated in long double.
TEST(Kinematics, OrientationCarriedAlongLongArmsStaysExact) {
  std::mt19937 rng(29);
  const int n = 128;
  softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  for (double scale : {0.2, 2.5}) {  // series branch, and mostly closed forms
    const Eigen::VectorXd q = randomVector(n, rng, scale);
    softarm::computeSegmentGeometry(model, data, q);
    long double theta = model.base()[2];
    long double x = model.base()[0], y = model.base()[1];
    for (int i = 0; i < n; ++i) {
      const long double qi = q[i], L = model.lengths()[i];
      const long double c = std::cos(theta), s = std::sin(theta);
      const long double a = std::sin(qi) / qi, b = (1 - std::cos(qi)) / qi;
      x += L * (c * a - s * b);
      y += L * (s * a + c * b);
      theta += qi;
      EXPECT_NEAR(data.p(0, i + 1), static_cast<double>(x), 1e-13) << "frame " << i + 1;
      EXPECT_NEAR(data.p(1, i + 1), static_cast<double>(y), 1e-13) << "frame " << i + 1;
      // The chord's direction of segment i is theta_i + q_i / 2.
      const double chord = std::atan2(data.w(1, i), data.w(0, i));
      EXPECT_NEAR(std::remainder(chord - static_cast<double>(theta - qi / 2), 2 * M_PI), 0.0, 1e-13);
    }
  }
}

TEST(Kinematics, StraightArmLiesAlongBaseX) {
  std::mt19937 rng(3);
  softarm::ModelParameters p = randomParameters(4, rng);
  p.base = {0.2, -0.1, 0.5};
  softarm::Model model(p);
  softarm::Data data(model);
  const Eigen::MatrixX3d frames = softarm::forwardKinematics(model, data, Eigen::VectorXd::Zero(4));
  double s = 0.0;
  for (int i = 0; i <= 4; ++i) {
    if (i > 0) s += model.lengths()[i - 1];
    EXPECT_NEAR(frames(i, 0), 0.2 + s * std::cos(0.5), 1e-15);
    EXPECT_NEAR(frames(i, 1), -0.1 + s * std::sin(0.5), 1e-15);
    EXPECT_DOUBLE_EQ(frames(i, 2), 0.5);
  }
}

TEST(Kinematics, MassPointIsEndOfRppJointTwo) {
  // Walk the RPPR chain explicitly: rotate q/2, translate d = L sin(q/2)/q.
  std::mt19937 rng(5);
  softarm::Model model(randomParameters(5, rng));
  softarm::Data data(model);
  const Eigen::VectorXd q = randomVector(5, rng, 2.0);
  const Eigen::Matrix2Xd mass = softarm::massPointPositions(model, data, q);
  const Eigen::MatrixX3d frames = softarm::forwardKinematics(model, data, q);
  for (int i = 0; i < 5; ++i) {
    const double phi = frames(i, 2) + q[i] / 2, d = model.lengths()[i] * std::sin(q[i] / 2) / q[i];
    EXPECT_NEAR(mass(0, i), frames(i, 0) + d * std::cos(phi), 1e-15);
    EXPECT_NEAR(mass(1, i), frames(i, 1) + d * std::sin(phi), 1e-15);
    // ... and joint 3 + joint 4 end exactly at frame i.
    EXPECT_NEAR(frames(i + 1, 0), frames(i, 0) + 2 * d * std::cos(phi), 1e-15);
    EXPECT_NEAR(frames(i + 1, 1), frames(i, 1) + 2 * d * std::sin(phi), 1e-15);
  }
}

TEST(Kinematics, TipJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(17);
  for (int n : {1, 3, 7}) {
    softarm::Model model(randomParameters(n, rng));
    softarm::Data data(model);
    for (double scale : {1e-3, 1.0, 3.0}) {
      const Eigen::VectorXd q = randomVector(n, rng, scale);
      const Eigen::MatrixXd J = softarm::tipJacobian(model, data, q);
      const double h = 1e-6;
      for (int j = 0; j < n; ++j) {
        Eigen::VectorXd qp = q, qm = q;
        qp[j] += h;
        qm[j] -= h;
        const Eigen::Vector2d fd = (softarm::tipPosition(model, data, qp) -
                                    softarm::tipPosition(model, data, qm)) / (2 * h);
        EXPECT_NEAR((J.col(j) - fd).norm(), 0.0, 1e-9);
      }
    }
  }
}

TEST(Kinematics, TipJacobianDotMatchesFiniteDifferences) {
  std::mt19937 rng(19);
  softarm::Model model(randomParameters(6, rng));
  softarm::Data data(model);
  for (double scale : {0.0, 1e-4, 1.0, 2.5}) {
    const Eigen::VectorXd q = randomVector(6, rng, scale), dq = randomVector(6, rng, 1.0);
    const double h = 1e-6;
    const Eigen::MatrixXd Jp = softarm::tipJacobian(model, data, q + h * dq);
    const Eigen::MatrixXd Jm = softarm::tipJacobian(model, data, q - h * dq);
    const Eigen::Vector2d fd = (Jp - Jm) / (2 * h) * dq;
    const Eigen::Vector2d jd = softarm::tipJacobianDotTimesVelocity(model, data, q, dq);
    EXPECT_NEAR((jd - fd).norm(), 0.0, 1e-8) << "scale " << scale;
  }
}

TEST(Kinematics, AugmentedMapAndItsDerivatives) {
  std::mt19937 rng(23);
  softarm::Model model(randomParameters(4, rng));
  for (double scale : {0.0, 1e-7, 1.0, 3.0}) {
    const Eigen::VectorXd q = randomVector(4, rng, scale), dq = randomVector(4, rng, 1.0);
    const Eigen::VectorXd xi = softarm::augmentedMap(model, q);
    for (int i = 0; i < 4; ++i) {
      const double L = model.lengths()[i];
      const double d = q[i] == 0.0 ? L / 2 : L * std::sin(q[i] / 2) / q[i];
      EXPECT_DOUBLE_EQ(xi[4 * i], q[i] / 2);
      EXPECT_NEAR(xi[4 * i + 1], d, 1e-16);
      EXPECT_NEAR(xi[4 * i + 2], d, 1e-16);
      EXPECT_DOUBLE_EQ(xi[4 * i + 3], q[i] / 2);
    }
    const Eigen::MatrixXd Jm = softarm::augmentedJacobian(model, q);
    const Eigen::MatrixXd dJm = softarm::augmentedJacobianDot(model, q, dq);
    const double h = 1e-6;
    for (int j = 0; j < 4; ++j) {
      Eigen::VectorXd qp = q, qm = q;
      qp[j] += h;
      qm[j] -= h;
      const Eigen::VectorXd fd =
          (softarm::augmentedMap(model, qp) - softarm::augmentedMap(model, qm)) / (2 * h);
      EXPECT_NEAR((Jm.col(j) - fd).norm(), 0.0, 1e-9);
    }
    const Eigen::MatrixXd fdJ = (softarm::augmentedJacobian(model, q + h * dq) -
                                 softarm::augmentedJacobian(model, q - h * dq)) / (2 * h);
    EXPECT_NEAR((dJm - fdJ).norm(), 0.0, 1e-9);
  }
}

}  // namespace
