#include "second_order_matrix.hpp"

#include <sundials/sundials_nvector.h>

#include <new>
#include <stdexcept>

namespace softarm::plant {
namespace {

// SUNMatrix return codes (sundials_matrix.h).
constexpr int kSuccess = SUNMAT_SUCCESS;
constexpr int kIllInput = SUNMAT_ILL_INPUT;

SUNMatrix_ID getId(SUNMatrix) { return SUNMATRIX_CUSTOM; }

SecondOrderBlocks& blocks(SUNMatrix A) { return *static_cast<SecondOrderBlocks*>(A->content); }

bool sameKind(SUNMatrix A, SUNMatrix B) {
  return isSecondOrderMatrix(A) && isSecondOrderMatrix(B) && blocks(A).n == blocks(B).n;
}

SUNMatrix clone(SUNMatrix A) {
  try {
    return newSecondOrderMatrix(blocks(A).n, A->sunctx);
  } catch (...) {
    return nullptr;  // CVODE reports a failed clone as out of memory
  }
}

void destroy(SUNMatrix A) {
  if (A == nullptr) return;
  delete static_cast<SecondOrderBlocks*>(A->content);
  A->content = nullptr;
  SUNMatFreeEmpty(A);
}

int zero(SUNMatrix A) {
  SecondOrderBlocks& m = blocks(A);
  m.alpha = m.beta = 0.0;
  m.lower_left.setZero();
  m.lower_right.setZero();
  return kSuccess;
}

// B = A.
int copy(SUNMatrix A, SUNMatrix B) {
  if (!sameKind(A, B)) return kIllInput;
  SecondOrderBlocks &a = blocks(A), &b = blocks(B);
  b.alpha = a.alpha;
  b.beta = a.beta;
  b.lower_left = a.lower_left;  // same sizes: no reallocation
  b.lower_right = a.lower_right;
  return kSuccess;
}

// A = c A + I.
int scaleAddIdentity(sunrealtype c, SUNMatrix A) {
  SecondOrderBlocks& m = blocks(A);
  m.alpha = c * m.alpha + 1.0;
  m.beta = c * m.beta;
  m.lower_left *= c;
  m.lower_right *= c;
  m.lower_right.diagonal().array() += 1.0;
  return kSuccess;
}

// y = A x.
int matvec(SUNMatrix A, N_Vector x, N_Vector y) {
  const SecondOrderBlocks& m = blocks(A);
  const int n = m.n;
  if (N_VGetLength(x) != 2 * n || N_VGetLength(y) != 2 * n) return kIllInput;
  const Eigen::Map<const Eigen::VectorXd> x1(N_VGetArrayPointer(x), n), x2(N_VGetArrayPointer(x) + n, n);
  Eigen::Map<Eigen::VectorXd> y1(N_VGetArrayPointer(y), n), y2(N_VGetArrayPointer(y) + n, n);
  if (x1.data() == y1.data()) return kIllInput;  // SUNMatMatvec's contract: x and y differ
  y2.noalias() = m.lower_left * x1;
  y2.noalias() += m.lower_right * x2;
  y1 = m.alpha * x1 + m.beta * x2;
  return kSuccess;
}

int space(SUNMatrix A, long* real_words, long* int_words) {
  const long n = blocks(A).n;
  *real_words = 2 * n * n + 2;
  *int_words = 1;
  return kSuccess;
}

}  // namespace

SUNMatrix newSecondOrderMatrix(int n, SUNContext ctx) {
  if (n < 1) throw std::invalid_argument("second-order matrix: n must be >= 1");
  SUNMatrix A = SUNMatNewEmpty(ctx);
  if (A == nullptr) throw std::bad_alloc();
  try {
    A->content = new SecondOrderBlocks(n);
  } catch (...) {
    SUNMatFreeEmpty(A);
    throw;
  }
  A->ops->getid = getId;
  A->ops->clone = clone;
  A->ops->destroy = destroy;
  A->ops->zero = zero;
  A->ops->copy = copy;
  A->ops->scaleaddi = scaleAddIdentity;
  A->ops->matvec = matvec;
  A->ops->space = space;
  return A;
}

bool isSecondOrderMatrix(SUNMatrix A) {
  return A != nullptr && A->ops != nullptr && A->ops->clone == clone && A->content != nullptr;
}

SecondOrderBlocks& secondOrderBlocks(SUNMatrix A) { return blocks(A); }

}  // namespace softarm::plant
