#include "second_order_linear_solver.hpp"

#include <Eigen/Core>
#include <Eigen/LU>
#include <sundials/sundials_nvector.h>

#include <new>
#include <stdexcept>

#include "second_order_matrix.hpp"

namespace softarm::plant {
namespace {

struct Content {
  explicit Content(int n_)
      : n(n_), schur(n_, n_), lu(n_), rhs(n_) {}
  int n;
  Eigen::MatrixXd schur;           // S = D - (beta / alpha) C
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  Eigen::VectorXd rhs;             // b2 - C b1 / alpha
  double alpha = 1.0, beta = 0.0;  // of the matrix S was formed from
  sunindextype last_flag = 0;
};

Content& contentOf(SUNLinearSolver s) { return *static_cast<Content*>(s->content); }

// Records the flag for SUNLinSolLastFlag and returns it.
int report(Content& c, int flag) {
  c.last_flag = flag;
  return flag;
}

bool fits(const Content& c, SUNMatrix A) {
  return isSecondOrderMatrix(A) && secondOrderBlocks(A).n == c.n;
}

SUNLinearSolver_Type getType(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID getId(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int initialize(SUNLinearSolver s) { return report(contentOf(s), SUNLS_SUCCESS); }

int setup(SUNLinearSolver s, SUNMatrix A) {
  Content& c = contentOf(s);
  if (!fits(c, A)) return report(c, SUNLS_ILL_INPUT);
  const SecondOrderBlocks& m = secondOrderBlocks(A);
  if (m.alpha == 0.0) {
    c.last_flag = 1;  // as SUNDIALS' dense solver: the first singular column, 1-based
    return SUNLS_LUFACT_FAIL;
  }
  c.alpha = m.alpha;
  c.beta = m.beta;
  c.schur = m.lower_right - (m.beta / m.alpha) * m.lower_left;
  c.lu.compute(c.schur);  // same size as before: no allocation
  // Eigen's LU goes on past a zero pivot; SUNDIALS wants to hear of it.
  const auto& u = c.lu.matrixLU();
  for (int j = 0; j < c.n; ++j) {
    if (u(j, j) == 0.0) {
      c.last_flag = c.n + j + 1;  // column n + j of the whole matrix, 1-based
      return SUNLS_LUFACT_FAIL;
    }
  }
  return report(c, SUNLS_SUCCESS);
}

int solve(SUNLinearSolver s, SUNMatrix A, N_Vector x, N_Vector b, sunrealtype /*tol*/) {
  Content& c = contentOf(s);
  if (!fits(c, A) || x == nullptr || b == nullptr) return report(c, SUNLS_ILL_INPUT);
  const SecondOrderBlocks& m = secondOrderBlocks(A);
  const int n = c.n;
  const Eigen::Map<const Eigen::VectorXd> b1(N_VGetArrayPointer(b), n), b2(N_VGetArrayPointer(b) + n, n);
  Eigen::Map<Eigen::VectorXd> x1(N_VGetArrayPointer(x), n), x2(N_VGetArrayPointer(x) + n, n);
  c.rhs.noalias() = m.lower_left * b1;
  c.rhs = b2 - c.rhs / c.alpha;
  x2 = c.lu.solve(c.rhs);        // b2 is read before x2 is written, so x may be b
  x1 = (b1 - c.beta * x2) / c.alpha;
  return report(c, SUNLS_SUCCESS);
}

sunindextype lastFlag(SUNLinearSolver s) { return contentOf(s).last_flag; }

int space(SUNLinearSolver s, long* real_words, long* int_words) {
  const long n = contentOf(s).n;
  *real_words = 2 * n * n + n + 2;
  *int_words = 2 * n + 2;
  return SUNLS_SUCCESS;
}

int freeSolver(SUNLinearSolver s) {
  if (s == nullptr) return SUNLS_SUCCESS;
  delete static_cast<Content*>(s->content);
  s->content = nullptr;
  SUNLinSolFreeEmpty(s);
  return SUNLS_SUCCESS;
}

}  // namespace

SUNLinearSolver newSecondOrderLinearSolver(int n, SUNContext ctx) {
  if (n < 1) throw std::invalid_argument("second-order linear solver: n must be >= 1");
  SUNLinearSolver s = SUNLinSolNewEmpty(ctx);
  if (s == nullptr) throw std::bad_alloc();
  try {
    s->content = new Content(n);
  } catch (...) {
    SUNLinSolFreeEmpty(s);
    throw;
  }
  s->ops->gettype = getType;
  s->ops->getid = getId;
  s->ops->initialize = initialize;
  s->ops->setup = setup;
  s->ops->solve = solve;
  s->ops->lastflag = lastFlag;
  s->ops->space = space;
  s->ops->free = freeSolver;
  return s;
}

}  // namespace softarm::plant
