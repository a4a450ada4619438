// The plant's CVODE Newton matrix and linear solver for y = [q, dq]
// (cpp/src/plant/second_order_*.hpp) against SUNDIALS' own dense matrix and
// dense LU solver: the same operations CVODE performs (zero, copy,
// scale-add-identity, setup, solve) on the same numbers, through the generic
// SUNMat*/SUNLinSol* interface CVODE calls.
#include <gtest/gtest.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <Eigen/Dense>
#include <random>

#include "plant/second_order_linear_solver.hpp"
#include "plant/second_order_matrix.hpp"
#include "test_util.hpp"

namespace {

using softarm::plant::isSecondOrderMatrix;
using softarm::plant::newSecondOrderLinearSolver;
using softarm::plant::newSecondOrderMatrix;
using softarm::plant::secondOrderBlocks;
using softarm::plant::SecondOrderBlocks;

class SecondOrderSolver : public ::testing::Test {
 protected:
  SecondOrderSolver() { SUNContext_Create(nullptr, &ctx_); }
  ~SecondOrderSolver() override { SUNContext_Free(&ctx_); }
  SUNContext ctx_ = nullptr;
};

// The dense 2n x 2n matrix a SecondOrderMatrix stands for.
Eigen::MatrixXd denseOf(const SecondOrderBlocks& m) {
  const int n = m.n;
  Eigen::MatrixXd d(2 * n, 2 * n);
  d << m.alpha * Eigen::MatrixXd::Identity(n, n), m.beta * Eigen::MatrixXd::Identity(n, n),
      m.lower_left, m.lower_right;
  return d;
}

void fillDense(SUNMatrix A, const Eigen::MatrixXd& d) {
  for (int j = 0; j < d.cols(); ++j) {
    for (int i = 0; i < d.rows(); ++i) SM_ELEMENT_D(A, i, j) = d(i, j);
  }
}

Eigen::Map<Eigen::VectorXd> view(N_Vector v) {
  return {N_VGetArrayPointer(v), static_cast<Eigen::Index>(N_VGetLength(v))};
}

// A Jacobian of the shape CVODE sees from the arm: [[0, I], [A, Bv]].
void fillJacobian(SecondOrderBlocks& m, std::mt19937& rng) {
  m.alpha = 0.0;
  m.beta = 1.0;
  for (int j = 0; j < m.n; ++j) {
    m.lower_left.col(j) = softarm::testing::randomVector(m.n, rng, 1e4);
    m.lower_right.col(j) = softarm::testing::randomVector(m.n, rng, 1e5);
  }
}

TEST_F(SecondOrderSolver, NewtonSolveEqualsSundialsDenseLu) {
  std::mt19937 rng(5);
  for (int n : {1, 2, 5, 12}) {
    SUNMatrix J = newSecondOrderMatrix(n, ctx_);
    SUNMatrix M = SUNMatClone(J);  // CVODE keeps a saved Jacobian, cloned like this
    ASSERT_TRUE(isSecondOrderMatrix(M));
    SUNLinearSolver ls = newSecondOrderLinearSolver(n, ctx_);
    SUNMatrix Jd = SUNDenseMatrix(2 * n, 2 * n, ctx_);
    SUNMatrix Md = SUNDenseMatrix(2 * n, 2 * n, ctx_);
    N_Vector b = N_VNew_Serial(2 * n, ctx_), x = N_VNew_Serial(2 * n, ctx_),
             xd = N_VNew_Serial(2 * n, ctx_), r = N_VNew_Serial(2 * n, ctx_);
    SUNLinearSolver dense = SUNLinSol_Dense(b, Md, ctx_);
    ASSERT_EQ(SUNLinSolInitialize(ls), SUNLS_SUCCESS);
    ASSERT_EQ(SUNLinSolInitialize(dense), SUNLS_SUCCESS);
    for (double gamma : {1e-6, 1e-4, 3e-3}) {
      // What cvLsSetup does: zero, Jacobian, save, copy back, M = I - gamma J.
      ASSERT_EQ(SUNMatZero(J), SUNMAT_SUCCESS);
      fillJacobian(secondOrderBlocks(J), rng);
      fillDense(Jd, denseOf(secondOrderBlocks(J)));
      ASSERT_EQ(SUNMatCopy(J, M), SUNMAT_SUCCESS);
      ASSERT_EQ(SUNMatCopy(Jd, Md), SUNMAT_SUCCESS);
      ASSERT_EQ(SUNMatScaleAddI(-gamma, M), SUNMAT_SUCCESS);
      ASSERT_EQ(SUNMatScaleAddI(-gamma, Md), SUNMAT_SUCCESS);
      const Eigen::MatrixXd expected = Eigen::MatrixXd::Identity(2 * n, 2 * n) - gamma * denseOf(secondOrderBlocks(J));
      EXPECT_LE((denseOf(secondOrderBlocks(M)) - expected).cwiseAbs().maxCoeff(), 1e-12 * expected.cwiseAbs().maxCoeff());
      ASSERT_EQ(SUNLinSolSetup(ls, M), SUNLS_SUCCESS);
      ASSERT_EQ(SUNLinSolSetup(dense, Md), SUNLS_SUCCESS);
      for (int trial = 0; trial < 3; ++trial) {
        view(b) = softarm::testing::randomVector(2 * n, rng, 1.0);
        ASSERT_EQ(SUNLinSolSolve(ls, M, x, b, 0.0), SUNLS_SUCCESS);
        N_VScale(1.0, b, r);
        ASSERT_EQ(SUNLinSolSolve(dense, Md, xd, r, 0.0), SUNLS_SUCCESS);
        const double scale = view(xd).cwiseAbs().maxCoeff();
        EXPECT_LE((view(x) - view(xd)).cwiseAbs().maxCoeff(), 1e-10 * scale)
            << "n " << n << " gamma " << gamma;
        // And the residual through the matrix's own product.
        ASSERT_EQ(SUNMatMatvec(M, x, r), SUNMAT_SUCCESS);
        EXPECT_LE((view(r) - view(b)).cwiseAbs().maxCoeff(), 1e-9 * view(b).cwiseAbs().maxCoeff());
      }
      // x may be b itself.
      N_VScale(1.0, b, x);
      ASSERT_EQ(SUNLinSolSolve(ls, M, x, x, 0.0), SUNLS_SUCCESS);
      EXPECT_LE((view(x) - view(xd)).cwiseAbs().maxCoeff(), 1e-10 * view(xd).cwiseAbs().maxCoeff());
    }
    N_VDestroy(b);
    N_VDestroy(x);
    N_VDestroy(xd);
    N_VDestroy(r);
    SUNLinSolFree(dense);
    SUNLinSolFree(ls);
    SUNMatDestroy(Md);
    SUNMatDestroy(Jd);
    SUNMatDestroy(M);
    SUNMatDestroy(J);
  }
}

TEST_F(SecondOrderSolver, SingularSchurComplementIsRecoverable) {
  const int n = 3;
  SUNMatrix M = newSecondOrderMatrix(n, ctx_);
  SUNLinearSolver ls = newSecondOrderLinearSolver(n, ctx_);
  SecondOrderBlocks& m = secondOrderBlocks(M);
  m.alpha = 1.0;
  m.beta = -0.5;
  m.lower_left.setIdentity();
  m.lower_right.setIdentity();
  m.lower_right(1, 1) = -0.5;  // S = D + 0.5 C has a zero in row 1
  EXPECT_EQ(SUNLinSolSetup(ls, M), SUNLS_LUFACT_FAIL);
  EXPECT_GT(SUNLinSolLastFlag(ls), 0);
  m.alpha = 0.0;  // the top-left block singular
  m.lower_right.setIdentity();
  EXPECT_EQ(SUNLinSolSetup(ls, M), SUNLS_LUFACT_FAIL);
  m.alpha = 1.0;
  EXPECT_EQ(SUNLinSolSetup(ls, M), SUNLS_SUCCESS);
  SUNLinSolFree(ls);
  SUNMatDestroy(M);
}

TEST_F(SecondOrderSolver, OtherMatricesAreRejected) {
  SUNMatrix dense = SUNDenseMatrix(4, 4, ctx_);
  SUNMatrix other_size = newSecondOrderMatrix(3, ctx_);
  SUNMatrix own = newSecondOrderMatrix(2, ctx_);
  SUNLinearSolver ls = newSecondOrderLinearSolver(2, ctx_);
  EXPECT_FALSE(isSecondOrderMatrix(dense));
  EXPECT_EQ(SUNLinSolSetup(ls, dense), SUNLS_ILL_INPUT);
  EXPECT_EQ(SUNLinSolSetup(ls, other_size), SUNLS_ILL_INPUT);
  EXPECT_NE(SUNMatCopy(own, other_size), SUNMAT_SUCCESS);
  EXPECT_EQ(SUNLinSolGetType(ls), SUNLINEARSOLVER_DIRECT);
  EXPECT_THROW(newSecondOrderMatrix(0, ctx_), std::invalid_argument);
  EXPECT_THROW(newSecondOrderLinearSolver(0, ctx_), std::invalid_argument);
  SUNLinSolFree(ls);
  SUNMatDestroy(own);
  SUNMatDestroy(other_size);
  SUNMatDestroy(dense);
}

}  // namespace
