// The Jacobian and Newton matrices of a second-order ODE in first-order form,
// y = [q, dq] with dq/dt = dq, as a SUNDIALS SUNMatrix that stores only what
// is not structural:
//
//   | alpha I   beta I |      the Jacobian is alpha = 0, beta = 1, C = d(ddq)/dq,
//   |   C         D    |      D = d(ddq)/d(dq); CVODE's Newton matrix
//                             I - gamma J is then alpha = 1, beta = -gamma.
//
// CVODE's linear-solver interface uses a matrix through clone, destroy, zero,
// copy and scale-add-identity (A = c A + I) only; each of them here touches 2n^2
// numbers and two scalars instead of the dense 4n^2, and CVODE's own
// difference-quotient Jacobian is not available for it (softarm supplies its own
// Jacobian). matvec is provided for tests and tools. SecondOrderLinearSolver
// (second_order_linear_solver.hpp) solves with it.
#pragma once

#include <Eigen/Core>
#include <sundials/sundials_context.h>
#include <sundials/sundials_matrix.h>

namespace softarm::plant {

struct SecondOrderBlocks {
  explicit SecondOrderBlocks(int n_)
      : n(n_), lower_left(Eigen::MatrixXd::Zero(n_, n_)), lower_right(Eigen::MatrixXd::Zero(n_, n_)) {}
  int n;
  double alpha = 0.0, beta = 0.0;
  Eigen::MatrixXd lower_left;   // C (n x n)
  Eigen::MatrixXd lower_right;  // D (n x n)
};

// A zero 2n x 2n matrix of this kind; free it with SUNMatDestroy. Throws
// std::invalid_argument for n < 1 and std::bad_alloc when out of memory.
SUNMatrix newSecondOrderMatrix(int n, SUNContext ctx);

// Whether A was made by newSecondOrderMatrix (or cloned from one).
bool isSecondOrderMatrix(SUNMatrix A);

// The blocks of a matrix of this kind (isSecondOrderMatrix(A) must hold).
SecondOrderBlocks& secondOrderBlocks(SUNMatrix A);

}  // namespace softarm::plant
