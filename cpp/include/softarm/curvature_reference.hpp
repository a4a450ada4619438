// Reference trajectories q̄(t), q̄̇(t), q̄̈(t) for the curvature controller (SPEC 3).
//
// A value type: a constant posture, the paper's cosine (notes Eq. 2,
// q̄_i(t) = offset_i − amplitude_i cos(2πt/period)), or a sampled trajectory
// (from a file or a task message) interpolated linearly. Everything is sized
// and validated at construction, so evaluate() runs in the control tick
// without allocating.
#pragma once

#include <Eigen/Core>

namespace softarm {

class CurvatureReference {
 public:
  enum class Kind { kConstant, kCosine, kSampled };
  static constexpr double kPi = 3.14159265358979323846;

  // q̄ = q, q̄̇ = q̄̈ = 0. q must be non-empty and finite.
  static CurvatureReference constant(const Eigen::VectorXd& q);

  // The paper's reference on every one of n segments (defaults: π/20, π/24, 3 s).
  static CurvatureReference cosine(int n, double offset = kPi / 20.0,
                                   double amplitude = kPi / 24.0, double period = 3.0);
  // Per-segment offsets and amplitudes (same size), one common period.
  static CurvatureReference cosine(const Eigen::VectorXd& offset, const Eigen::VectorXd& amplitude,
                                   double period);

  // Rows of `values` are samples, columns segments; `times` strictly increasing.
  // Between samples: linear interpolation, q̄̇ = slope of the interval, q̄̈ = 0.
  // Before the first / from the last sample on: that sample held, q̄̇ = 0.
  static CurvatureReference sampled(const Eigen::VectorXd& times, const Eigen::MatrixXd& values);

  // Writes q̄(t), q̄̇(t), q̄̈(t); each output must have n() entries
  // (std::invalid_argument otherwise). Never allocates.
  void evaluate(double t, Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> dq,
                Eigen::Ref<Eigen::VectorXd> ddq) const;

  int n() const { return n_; }
  Kind kind() const { return kind_; }
  // The interval [first, last] of times over which the reference changes
  // (constant: [0, 0]; cosine: [0, +inf)).
  double startTime() const;
  double endTime() const;
  // The largest |q̄_i(t)| over all t and segments (a task's limit check).
  double maxAbs() const;

 private:
  CurvatureReference() = default;

  Kind kind_ = Kind::kConstant;
  int n_ = 0;
  Eigen::VectorXd value_;      // constant: q̄; cosine: offset
  Eigen::VectorXd amplitude_;  // cosine only
  double period_ = 0.0;        // cosine only
  Eigen::VectorXd times_;      // sampled only
  Eigen::MatrixXd values_;     // sampled only (rows = samples)
};

}  // namespace softarm
