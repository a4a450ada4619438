// SUNDIALS CVODE (BDF, Newton with a direct LU linear solver, root finding)
// over a PlantDynamics. The Newton systems are solved on their n x n Schur
// complement by default (second_order_linear_solver.hpp), or by SUNDIALS'
// dense solver on the whole 2n x 2n matrix (IntegratorSettings::linear_solver). Private to the plant library: the public headers stay free of
// SUNDIALS.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "softarm/plant/plant_config.hpp"
#include "softarm/plant/plant_dynamics.hpp"

typedef struct _generic_N_Vector* N_Vector;
typedef struct _generic_SUNMatrix* SUNMatrix;

namespace softarm::plant {

struct IntegratorStats {
  long steps = 0;
  long rhs_evaluations = 0;        // by the integrator, plus by the difference-quotient Jacobian
  long jacobian_evaluations = 0;
  long root_evaluations = 0;
  long error_test_failures = 0;
  long newton_iterations = 0;
  long linear_setups = 0;          // factorisations of I - gamma J
  long restarts = 0;               // re-initialisations (contact events, command changes)
  long jacobian_reuses = 0;        // Newton matrices of a restart built on the last Jacobian
};

class CvodeIntegrator {
 public:
  // kStepFailed: only when advance() is asked to report it (see there).
  enum class Result { kReached, kRoot, kStepFailed };

  // Integration starts at (t0, y0); the dynamics' modes must be set already.
  CvodeIntegrator(PlantDynamics& dynamics, const IntegratorSettings& settings, double t0,
                  const Eigen::VectorXd& y0);
  ~CvodeIntegrator();
  CvodeIntegrator(const CvodeIntegrator&) = delete;
  CvodeIntegrator& operator=(const CvodeIntegrator&) = delete;

  // Integrates toward t_stop (never past it) and stops early at a root; then
  // rootsFound() tells which functions crossed. Throws std::runtime_error with
  // CVODE's message on an integration failure -- except, with
  // report_step_failure, when the error test or the Newton iteration failed
  // repeatedly: then it returns kStepFailed with t(), y() where CVODE got to
  // (its last completed step), from which a restart() may continue.
  Result advance(double t_stop, bool report_step_failure = false);

  // Restarts the method at the current (t, y) after the modes or the input
  // changed: a new BDF history, the new root directions. keep_jacobian: the
  // change leaves df/dy as it was (a new held input enters f additively), so
  // the restarted method's first Newton matrix may use the last Jacobian
  // instead of a new one (a Newton failure with it still gets a fresh one).
  void restart(bool keep_jacobian = false);

  double t() const { return t_; }
  const double* y() const;
  const int* rootsFound() const { return roots_found_.data(); }
  // Counts of the whole run (the Jacobian's right-hand sides included).
  IntegratorStats totals() const;

  PlantDynamics& dynamics() { return dynamics_; }
  // CVLsJacFn: the dense Jacobian of the dynamics at (t, y), fy = f(t, y).
  int jacobian(double t, N_Vector y, N_Vector fy, SUNMatrix J, N_Vector y_shifted,
               N_Vector f_shifted);

 private:
  void check(int flag, const char* call) const;

  PlantDynamics& dynamics_;
  void* context_ = nullptr;  // SUNContext
  void* y_ = nullptr;        // N_Vector
  void* matrix_ = nullptr;   // SUNMatrix
  void* solver_ = nullptr;   // SUNLinearSolver
  void* cvode_ = nullptr;
  void* weights_ = nullptr;  // N_Vector for CVodeGetErrWeights
  void* saved_jacobian_ = nullptr;  // SUNMatrix: the last Jacobian evaluated
  bool saved_valid_ = false;
  bool reuse_saved_ = false;        // the next Jacobian call copies saved_jacobian_
  double t_ = 0.0;
  std::vector<int> roots_found_;
  std::vector<int> root_directions_;
  long restarts_ = 0;
  long jacobian_evaluations_ = 0;  // all of the run (not reset by restarts)
  long jacobian_reuses_ = 0;       // Jacobian calls answered by the saved one
  IntegratorStats stats() const;  // CVODE's own counters, summed over restarts
  IntegratorStats accumulated_;  // CVODE's counters of the runs before the last restart
  mutable std::string last_error_;
};

}  // namespace softarm::plant
