#include "cvode_integrator.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "second_order_linear_solver.hpp"
#include "second_order_matrix.hpp"

namespace softarm::plant {
namespace {

int rhsCallback(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data) {
  static_cast<CvodeIntegrator*>(user_data)->dynamics().derivatives(t, N_VGetArrayPointer(y),
                                                                    N_VGetArrayPointer(ydot));
  return 0;
}

int rootCallback(sunrealtype /*t*/, N_Vector y, sunrealtype* g, void* user_data) {
  static_cast<CvodeIntegrator*>(user_data)->dynamics().rootFunctions(N_VGetArrayPointer(y), g);
  return 0;
}

int jacobianCallback(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void* user_data,
                     N_Vector tmp1, N_Vector tmp2, N_Vector /*tmp3*/) {
  return static_cast<CvodeIntegrator*>(user_data)->jacobian(t, y, fy, J, tmp1, tmp2);
}

// CVODE reports failures through this handler; keep the text for the exception
// instead of letting CVODE print to stderr.
void errorHandler(int /*code*/, const char* module, const char* function, char* message,
                  void* user_data) {
  *static_cast<std::string*>(user_data) =
      std::string(module) + "/" + function + ": " + message;
}

}  // namespace

CvodeIntegrator::CvodeIntegrator(PlantDynamics& dynamics, const IntegratorSettings& settings,
                                 double t0, const Eigen::VectorXd& y0)
    : dynamics_(dynamics), t_(t0) {
  const int size = dynamics.stateSize();
  const int roots = dynamics.numRootFunctions();
  roots_found_.assign(static_cast<size_t>(roots), 0);
  root_directions_.assign(static_cast<size_t>(roots), 0);
  SUNContext ctx = nullptr;
  check(SUNContext_Create(nullptr, &ctx), "SUNContext_Create");
  context_ = ctx;
  N_Vector y = N_VNew_Serial(size, ctx);
  if (y == nullptr) throw std::runtime_error("CVODE: cannot allocate the state vector");
  y_ = y;
  for (int i = 0; i < size; ++i) N_VGetArrayPointer(y)[i] = y0[i];
  cvode_ = CVodeCreate(CV_BDF, ctx);
  if (cvode_ == nullptr) throw std::runtime_error("CVODE: CVodeCreate failed");
  check(CVodeSetErrHandlerFn(cvode_, errorHandler, &last_error_), "CVodeSetErrHandlerFn");
  check(CVodeInit(cvode_, rhsCallback, t0, y), "CVodeInit");
  check(CVodeSetUserData(cvode_, this), "CVodeSetUserData");
  check(CVodeSStolerances(cvode_, settings.rtol, settings.atol), "CVodeSStolerances");
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  if (settings.linear_solver == LinearSolverKind::kSchur) {
    // y = [q, dq]: the Newton matrices keep only their non-structural blocks and
    // are solved on their n x n Schur complement (second_order_*.hpp).
    A = newSecondOrderMatrix(dynamics.n(), ctx);
    matrix_ = A;
    LS = newSecondOrderLinearSolver(dynamics.n(), ctx);
  } else {
    A = SUNDenseMatrix(size, size, ctx);
    matrix_ = A;
    if (A == nullptr) throw std::runtime_error("CVODE: cannot allocate the Newton matrix");
    LS = SUNLinSol_Dense(y, A, ctx);
    if (LS == nullptr) throw std::runtime_error("CVODE: cannot allocate the dense linear solver");
  }
  solver_ = LS;
  saved_jacobian_ = SUNMatClone(A);
  if (saved_jacobian_ == nullptr) throw std::runtime_error("CVODE: cannot allocate the saved Jacobian");
  check(CVodeSetLinearSolver(cvode_, LS, A), "CVodeSetLinearSolver");
  check(CVodeSetJacFn(cvode_, jacobianCallback), "CVodeSetJacFn");
  weights_ = N_VNew_Serial(size, ctx);
  check(CVodeSetMaxNumSteps(cvode_, settings.max_steps), "CVodeSetMaxNumSteps");
  if (settings.max_step > 0.0) check(CVodeSetMaxStep(cvode_, settings.max_step), "CVodeSetMaxStep");
  if (roots > 0) {
    check(CVodeRootInit(cvode_, roots, rootCallback), "CVodeRootInit");
    // Right after an event the new mode's function starts at zero; that is expected.
    check(CVodeSetNoInactiveRootWarn(cvode_), "CVodeSetNoInactiveRootWarn");
    dynamics_.rootDirections(root_directions_.data());
    check(CVodeSetRootDirection(cvode_, root_directions_.data()), "CVodeSetRootDirection");
  }
}

CvodeIntegrator::~CvodeIntegrator() {
  if (cvode_ != nullptr) CVodeFree(&cvode_);
  if (solver_ != nullptr) SUNLinSolFree(static_cast<SUNLinearSolver>(solver_));
  if (matrix_ != nullptr) SUNMatDestroy(static_cast<SUNMatrix>(matrix_));
  if (saved_jacobian_ != nullptr) SUNMatDestroy(static_cast<SUNMatrix>(saved_jacobian_));
  if (y_ != nullptr) N_VDestroy(static_cast<N_Vector>(y_));
  if (weights_ != nullptr) N_VDestroy(static_cast<N_Vector>(weights_));
  if (context_ != nullptr) {
    SUNContext ctx = static_cast<SUNContext>(context_);
    SUNContext_Free(&ctx);
  }
}

void CvodeIntegrator::check(int flag, const char* call) const {
  if (flag >= 0) return;
  std::string text = std::string("CVODE ") + call + " failed: " + CVodeGetReturnFlagName(flag);
  if (!last_error_.empty()) text += " (" + last_error_ + ")";
  throw std::runtime_error(text);
}

const double* CvodeIntegrator::y() const {
  return N_VGetArrayPointer(static_cast<N_Vector>(y_));
}

CvodeIntegrator::Result CvodeIntegrator::advance(double t_stop, bool report_step_failure) {
  // A target within rounding of the current time (e.g. right after an event
  // located there) is reached already; CVODE would reject it as too close.
  const double too_close = 8.0 * std::numeric_limits<double>::epsilon() * std::max(1.0, std::fabs(t_));
  if (t_stop - t_ <= too_close) return Result::kReached;
  check(CVodeSetStopTime(cvode_, t_stop), "CVodeSetStopTime");
  sunrealtype t_reached = t_;
  const int flag = CVode(cvode_, t_stop, static_cast<N_Vector>(y_), &t_reached, CV_NORMAL);
  if (report_step_failure && (flag == CV_ERR_FAILURE || flag == CV_CONV_FAILURE)) {
    t_ = t_reached;  // CVODE returns the solution at the last step it completed
    return Result::kStepFailed;
  }
  check(flag, "CVode");
  t_ = t_reached;
  if (flag == CV_ROOT_RETURN) {
    check(CVodeGetRootInfo(cvode_, roots_found_.data()), "CVodeGetRootInfo");
    return Result::kRoot;
  }
  t_ = t_stop;  // CV_TSTOP_RETURN / CV_SUCCESS: exactly at the stop time
  return Result::kReached;
}

int CvodeIntegrator::jacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J, N_Vector y_shifted,
                              N_Vector f_shifted) {
  // The q rows are exact (d(q')/d(dq) = I, d(q')/dq = 0; in the structured
  // matrix alpha = 0, beta = 1); the ddq rows are forward differences column by
  // column with the increments of CVODE's own difference-quotient Jacobian,
  // into the work vectors CVODE passes (its version allocates a vector header
  // per evaluation, and it cannot fill the structured matrix).
  if (reuse_saved_) {  // right after a restart that left df/dy unchanged
    reuse_saved_ = false;
    ++jacobian_reuses_;
    return SUNMatCopy(static_cast<SUNMatrix>(saved_jacobian_), J);
  }
  const int size = dynamics_.stateSize(), n = dynamics_.n();
  const bool structured = isSecondOrderMatrix(J);
  if (structured) {
    secondOrderBlocks(J).alpha = 0.0;
    secondOrderBlocks(J).beta = 1.0;
  }
  N_Vector w = static_cast<N_Vector>(weights_);
  CVodeGetErrWeights(cvode_, w);
  double h = 0.0;
  CVodeGetCurrentStep(cvode_, &h);
  const double* yv = N_VGetArrayPointer(y);
  const double* fv = N_VGetArrayPointer(fy);
  const double* wv = N_VGetArrayPointer(w);
  double* ys = N_VGetArrayPointer(y_shifted);
  const double* fs = N_VGetArrayPointer(f_shifted);
  const double uround = std::numeric_limits<double>::epsilon();
  const double srur = std::sqrt(uround);
  const double fnorm = N_VWrmsNorm(fy, w);
  const double min_inc = fnorm != 0.0 ? 1000.0 * std::fabs(h) * uround * size * fnorm : 1.0;
  for (int i = 0; i < size; ++i) ys[i] = yv[i];
  for (int j = 0; j < size; ++j) {
    const double inc = std::max(srur * std::fabs(yv[j]), min_inc / wv[j]);
    ys[j] = yv[j] + inc;
    dynamics_.derivatives(t, ys, N_VGetArrayPointer(f_shifted));
    ys[j] = yv[j];
    if (structured) {
      SecondOrderBlocks& blocks = secondOrderBlocks(J);
      auto column = j < n ? blocks.lower_left.col(j) : blocks.lower_right.col(j - n);
      for (int i = 0; i < n; ++i) column[i] = (fs[n + i] - fv[n + i]) / inc;
    } else {
      double* column = SUNDenseMatrix_Column(J, j);
      for (int i = 0; i < n; ++i) column[i] = j == n + i ? 1.0 : 0.0;
      for (int i = n; i < size; ++i) column[i] = (fs[i] - fv[i]) / inc;
    }
  }
  ++jacobian_evaluations_;
  saved_valid_ = SUNMatCopy(J, static_cast<SUNMatrix>(saved_jacobian_)) == 0;
  return 0;
}

void CvodeIntegrator::restart(bool keep_jacobian) {
  // CVodeReInit zeroes CVODE's counters: keep the totals.
  const IntegratorStats before = stats();
  accumulated_ = before;
  check(CVodeReInit(cvode_, t_, static_cast<N_Vector>(y_)), "CVodeReInit");
  if (!roots_found_.empty()) {
    dynamics_.rootDirections(root_directions_.data());
    check(CVodeSetRootDirection(cvode_, root_directions_.data()), "CVodeSetRootDirection");
  }
  reuse_saved_ = keep_jacobian && saved_valid_;
  if (!keep_jacobian) saved_valid_ = false;  // new modes: new df/dy
  ++restarts_;
}

IntegratorStats CvodeIntegrator::stats() const {
  IntegratorStats s = accumulated_;  // CVODE's counters of the runs before the last restart
  long steps = 0, rhs = 0, g = 0, fails = 0, iterations = 0, setups = 0;
  CVodeGetNumSteps(cvode_, &steps);
  CVodeGetNumRhsEvals(cvode_, &rhs);
  CVodeGetNumGEvals(cvode_, &g);
  CVodeGetNumErrTestFails(cvode_, &fails);
  CVodeGetNumNonlinSolvIters(cvode_, &iterations);
  CVodeGetNumLinSolvSetups(cvode_, &setups);
  s.steps += steps;
  s.rhs_evaluations += rhs;
  s.root_evaluations += g;
  s.error_test_failures += fails;
  s.newton_iterations += iterations;
  s.linear_setups += setups;
  return s;
}

IntegratorStats CvodeIntegrator::totals() const {
  IntegratorStats s = stats();
  s.rhs_evaluations += jacobian_evaluations_ * dynamics_.stateSize();
  s.jacobian_evaluations = jacobian_evaluations_;
  s.restarts = restarts_;
  s.jacobian_reuses = jacobian_reuses_;
  return s;
}

}  // namespace softarm::plant
