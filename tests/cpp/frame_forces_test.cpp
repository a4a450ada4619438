// Frame Jacobians and point forces: against central differences of the frame
// positions from forwardKinematics, and against the tip Jacobian for frame n.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "softarm/dynamics.hpp"
#include "softarm/frame_forces.hpp"
#include "softarm/kinematics.hpp"
#include "test_util.hpp"

namespace {

using softarm::testing::frameJacobianByDifferences;
using softarm::testing::randomParameters;
using softarm::testing::randomVector;


class FrameForcesTest : public ::testing::TestWithParam<int> {};

TEST_P(FrameForcesTest, FrameJacobianMatchesDifferences) {
  const int n = GetParam();
  std::mt19937 rng(100 + n);
  const softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::VectorXd q = randomVector(n, rng, 1.5);
    for (int k = 0; k <= n; ++k) {
      const Eigen::MatrixXd Jfd = frameJacobianByDifferences(model, data, q, k);
      const Eigen::MatrixXd J = softarm::frameJacobian(model, data, q, k);
      EXPECT_LT((J - Jfd).cwiseAbs().maxCoeff(), 1e-8) << "frame " << k;
    }
  }
}

TEST_P(FrameForcesTest, TransposeProductMatchesDifferences) {
  const int n = GetParam();
  std::mt19937 rng(200 + n);
  const softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  const Eigen::VectorXd q = randomVector(n, rng, 1.5);
  const Eigen::Vector2d f = randomVector(2, rng, 3.0);
  for (int k = 0; k <= n; ++k) {
    const Eigen::VectorXd expected = frameJacobianByDifferences(model, data, q, k).transpose() * f;
    const Eigen::VectorXd got = softarm::frameJacobianTransposeTimes(model, data, q, k, f);
    EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-8) << "frame " << k;
  }
  // Frame n is the end effector of dynamics.hpp.
  const Eigen::VectorXd tip = softarm::jacobianTransposeTimes(model, data, q, f);
  const Eigen::VectorXd frame_n = softarm::frameJacobianTransposeTimes(model, data, q, n, f);
  EXPECT_LT((tip - frame_n).cwiseAbs().maxCoeff(), 1e-14);
}

TEST_P(FrameForcesTest, SumOfFrameForcesMatchesDifferences) {
  const int n = GetParam();
  std::mt19937 rng(300 + n);
  const softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  const Eigen::VectorXd q = randomVector(n, rng, 1.5);
  Eigen::Matrix2Xd forces(2, n + 1);
  for (int k = 0; k <= n; ++k) forces.col(k) = randomVector(2, rng, 2.0);
  Eigen::VectorXd expected = Eigen::VectorXd::Zero(n);
  for (int k = 0; k <= n; ++k) {
    expected += frameJacobianByDifferences(model, data, q, k).transpose() * forces.col(k);
  }
  softarm::computeSegmentGeometry(model, data, q);
  const Eigen::VectorXd got = softarm::frameForcesTransposeTimesAtGeometry(model, data, forces);
  EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-8);
}

TEST_P(FrameForcesTest, FrameVelocitiesMatchDifferences) {
  const int n = GetParam();
  std::mt19937 rng(400 + n);
  const softarm::Model model(randomParameters(n, rng));
  softarm::Data data(model);
  const Eigen::VectorXd q = randomVector(n, rng, 1.5);
  const Eigen::VectorXd dq = randomVector(n, rng, 2.0);
  const double h = 1e-6;
  const Eigen::MatrixX3d fp = softarm::forwardKinematics(model, data, q + h * dq);
  const Eigen::MatrixX3d fm = softarm::forwardKinematics(model, data, q - h * dq);
  softarm::computeSegmentGeometry(model, data, q);
  Eigen::Matrix2Xd v(2, n + 1);
  softarm::frameVelocitiesAtGeometry(model, data, dq, v);
  for (int k = 0; k <= n; ++k) {
    const Eigen::Vector2d expected = (fp.row(k).head<2>() - fm.row(k).head<2>()).transpose() / (2 * h);
    EXPECT_LT((v.col(k) - expected).cwiseAbs().maxCoeff(), 1e-8) << "frame " << k;
  }
}

INSTANTIATE_TEST_SUITE_P(Segments, FrameForcesTest, ::testing::Values(1, 2, 3, 5, 8));

TEST(FrameForces, RejectsBadFrame) {
  std::mt19937 rng(1);
  const softarm::Model model(randomParameters(3, rng));
  softarm::Data data(model);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(3);
  EXPECT_THROW(softarm::frameJacobianTransposeTimes(model, data, q, 4, Eigen::Vector2d::Ones()),
               std::out_of_range);
  EXPECT_THROW(softarm::frameJacobianTransposeTimes(model, data, q, -1, Eigen::Vector2d::Ones()),
               std::out_of_range);
}

}  // namespace
