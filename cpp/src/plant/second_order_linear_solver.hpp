// A SUNDIALS linear solver for CVODE's Newton systems of a second-order ODE in
// first-order form, on the SecondOrderMatrix (second_order_matrix.hpp):
//
//   | alpha I  beta I | | x1 |   | b1 |
//   |   C        D    | | x2 | = | b2 |
//
// reduces to the n x n Schur complement S = D - (beta / alpha) C:
//
//   S x2 = b2 - C b1 / alpha,     x1 = (b1 - beta x2) / alpha.
//
// For the arm (n = 5) that is one 5 x 5 LU (partial pivoting) per setup
// instead of a 10 x 10 one, and a solve of a few dozen flops. The same
// arithmetic as a dense LU of the whole matrix up to rounding; the tests check
// it against SUNDIALS' dense solver.
//
// A singular S (or alpha = 0) is reported as SUNLS_LUFACT_FAIL, recoverable,
// as SUNDIALS' dense solver reports a singular matrix (CVODE then retries with
// a smaller step); a matrix of another kind or size is SUNLS_ILL_INPUT.
#pragma once

#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>

namespace softarm::plant {

// A solver for y of size 2n, to pass to CVodeSetLinearSolver with
// newSecondOrderMatrix(n). Free it with SUNLinSolFree. Throws
// std::invalid_argument for n < 1 and std::bad_alloc when out of memory.
SUNLinearSolver newSecondOrderLinearSolver(int n, SUNContext ctx);

}  // namespace softarm::plant
