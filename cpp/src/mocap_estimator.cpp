#include "softarm/mocap_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "softarm/model.hpp"

namespace softarm {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;

// Into (−π, π]: the half-open side matters so that an exact half turn always
// reads +π rather than flipping sign with rounding of the input.
inline double wrapAngle(double a) { return a - kTwoPi * std::ceil((a - kPi) / kTwoPi); }

std::string show(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

void requirePositive(double value, const char* name) {
  if (!(std::isfinite(value) && value > 0.0)) {
    throw InvalidParameter(name, "must be finite and > 0, got " + show(value));
  }
}

// Transition and white-jerk process noise of the constant-acceleration model
// over dt [s]: the exact discretisation of q⃛ = w, E[w(t)w(s)] = σ_j² δ(t−s).
inline Eigen::Matrix3d transition(double dt) {
  Eigen::Matrix3d F;
  F << 1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0;
  return F;
}

inline Eigen::Matrix3d processNoise(double dt, double sigma_j) {
  const double dt2 = dt * dt, dt3 = dt2 * dt, dt4 = dt3 * dt, dt5 = dt4 * dt;
  Eigen::Matrix3d Q;
  Q << dt5 / 20.0, dt4 / 8.0, dt3 / 6.0,  //
      dt4 / 8.0, dt3 / 3.0, dt2 / 2.0,    //
      dt3 / 6.0, dt2 / 2.0, dt;
  return sigma_j * sigma_j * Q;
}

}  // namespace

const char* toString(MocapRejection reason) {
  switch (reason) {
    case MocapRejection::kUntrackedBody: return "untracked_body";
    case MocapRejection::kNonFinite: return "non_finite";
    case MocapRejection::kNonUnitQuaternion: return "non_unit_quaternion";
    case MocapRejection::kTimeBackwards: return "time_backwards";
    case MocapRejection::kMissingBody: return "missing_body";
    case MocapRejection::kUnknownBody: return "unknown_body";
    case MocapRejection::kCount: break;
  }
  return "invalid";
}

const char* toString(RobotPlane plane) {
  switch (plane) {
    case RobotPlane::kXY: return "xy";
    case RobotPlane::kYZ: return "yz";
    case RobotPlane::kZX: return "zx";
  }
  return "invalid";
}

void MocapEstimator::validate(int n, const EstimatorConfig& c) {
  if (n < 1) throw InvalidParameter("n", "needs at least one segment, got " + std::to_string(n));
  const size_t frames = static_cast<size_t>(n) + 1;
  if (c.body_ids.size() != frames) {
    throw InvalidParameter("body_ids", "has " + std::to_string(c.body_ids.size()) +
                                           " entries, expected " + std::to_string(frames) +
                                           " (frames 0..n)");
  }
  for (size_t i = 0; i < frames; ++i) {
    const int32_t id = c.body_ids[i];
    const std::string key = "body_ids[" + std::to_string(i) + "]";
    if (id < 0 && !(i == 0 && id == -1)) {
      throw InvalidParameter(key, i == 0 ? "must be a body id >= 0, or -1 for an untracked base"
                                         : "must be a body id >= 0, got " + std::to_string(id));
    }
    for (size_t j = 0; j < i; ++j) {
      if (c.body_ids[j] == id) {
        throw InvalidParameter(key, "repeats body id " + std::to_string(id) + " of body_ids[" +
                                        std::to_string(j) + "]");
      }
    }
  }
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(c.base_pose[k])) {
      throw InvalidParameter("base_pose[" + std::to_string(k) + "]", "is not finite");
    }
  }
  if (c.plane != RobotPlane::kXY && c.plane != RobotPlane::kYZ && c.plane != RobotPlane::kZX) {
    throw InvalidParameter("plane", "is not one of xy, yz, zx");
  }
  requirePositive(c.quaternion_tolerance, "quaternion_tolerance");
  if (!(c.quaternion_tolerance < 1.0)) {
    // A tolerance of 1 would accept a zero quaternion, which has no rotation.
    throw InvalidParameter("quaternion_tolerance",
                           "must be < 1, got " + show(c.quaternion_tolerance));
  }
  requirePositive(c.measurement_noise, "measurement_noise");
  requirePositive(c.process_noise, "process_noise");
  requirePositive(c.initial_velocity_sigma, "initial_velocity_sigma");
  requirePositive(c.initial_acceleration_sigma, "initial_acceleration_sigma");
}

MocapEstimator::MocapEstimator(int n, const EstimatorConfig& config)
    : n_(n), config_(config) {
  validate(n, config);
  for (int i = 0; i <= n_; ++i) {
    const int32_t id = config_.body_ids[static_cast<size_t>(i)];
    if (id >= 0) id_to_frame_.emplace_back(id, i);
  }
  std::sort(id_to_frame_.begin(), id_to_frame_.end());
  body_of_frame_.assign(static_cast<size_t>(n_) + 1, -1);
  theta_ = Eigen::VectorXd::Zero(n_ + 1);
  x_.assign(static_cast<size_t>(n_), Eigen::Vector3d::Zero());
  P_.assign(static_cast<size_t>(n_), Eigen::Matrix3d::Zero());
  q_ = Eigen::VectorXd::Zero(n_);
  dq_ = Eigen::VectorXd::Zero(n_);
  q_meas_ = Eigen::VectorXd::Zero(n_);
}

void MocapEstimator::reset() {
  initialized_ = false;
  last_utime_ = 0;
  for (int i = 0; i < n_; ++i) {
    x_[static_cast<size_t>(i)].setZero();
    P_[static_cast<size_t>(i)].setZero();
  }
  q_.setZero();
  dq_.setZero();
  q_meas_.setZero();
}

uint64_t MocapEstimator::rejected(MocapRejection reason) const {
  const int r = static_cast<int>(reason);
  if (r < 0 || r >= static_cast<int>(MocapRejection::kCount)) return 0;
  return rejected_[static_cast<size_t>(r)];
}

uint64_t MocapEstimator::rejectedTotal() const {
  uint64_t total = 0;
  for (int r = 0; r < static_cast<int>(MocapRejection::kCount); ++r) {
    if (r == static_cast<int>(MocapRejection::kUnknownBody)) continue;  // bodies, not frames
    total += rejected_[static_cast<size_t>(r)];
  }
  return total;
}

int MocapEstimator::frameIndexOf(int32_t id) const {
  const auto it = std::lower_bound(
      id_to_frame_.begin(), id_to_frame_.end(), id,
      [](const std::pair<int32_t, int>& entry, int32_t key) { return entry.first < key; });
  return (it != id_to_frame_.end() && it->first == id) ? it->second : -1;
}

MocapRejection MocapEstimator::checkBody(const MocapBody& body) const {
  if (!body.tracked) return MocapRejection::kUntrackedBody;
  if (!body.position.allFinite() || !body.orientation.allFinite()) {
    return MocapRejection::kNonFinite;
  }
  // Written so that a norm overflowing to infinity also fails.
  if (!(std::abs(body.orientation.norm() - 1.0) <= config_.quaternion_tolerance)) {
    return MocapRejection::kNonUnitQuaternion;
  }
  return MocapRejection::kCount;
}

double MocapEstimator::planarAngle(const Eigen::Vector4d& quaternion) const {
  const Eigen::Vector4d u = quaternion / quaternion.norm();
  const double w = u[0], x = u[1], y = u[2], z = u[3];
  // The body's local x axis in world coordinates: first column of R(u).
  const double ax = 1.0 - 2.0 * (y * y + z * z);
  const double ay = 2.0 * (x * y + w * z);
  const double az = 2.0 * (x * z - w * y);
  switch (config_.plane) {
    case RobotPlane::kXY: return std::atan2(ay, ax);
    case RobotPlane::kYZ: return std::atan2(az, ay);
    case RobotPlane::kZX: return std::atan2(ax, az);
  }
  return 0.0;  // unreachable: the plane is validated at construction
}

bool MocapEstimator::ingest(const MocapFrame& frame) {
  // Validation: find every configured body (first occurrence), and keep the
  // lowest-numbered reason so the count does not depend on body order.
  int reason = static_cast<int>(MocapRejection::kCount);
  auto note = [&reason](MocapRejection r) { reason = std::min(reason, static_cast<int>(r)); };
  std::fill(body_of_frame_.begin(), body_of_frame_.end(), -1);
  uint64_t unknown = 0;
  const int bodies = static_cast<int>(frame.bodies.size());
  for (int k = 0; k < bodies; ++k) {
    const MocapBody& body = frame.bodies[static_cast<size_t>(k)];
    const int f = frameIndexOf(body.id);
    if (f < 0) {
      ++unknown;
      continue;
    }
    int& slot = body_of_frame_[static_cast<size_t>(f)];
    if (slot >= 0) continue;  // a repeated id: the first occurrence counts
    slot = k;
    note(checkBody(body));
  }
  for (int f = 0; f <= n_; ++f) {
    const size_t fi = static_cast<size_t>(f);
    if (config_.body_ids[fi] >= 0 && body_of_frame_[fi] < 0) note(MocapRejection::kMissingBody);
  }
  if (initialized_ && frame.utime <= last_utime_) note(MocapRejection::kTimeBackwards);
  if (reason != static_cast<int>(MocapRejection::kCount)) {
    ++rejected_[static_cast<size_t>(reason)];
    return false;
  }
  ++accepted_;
  rejected_[static_cast<size_t>(MocapRejection::kUnknownBody)] += unknown;

  // Projection onto the robot plane.
  for (int f = 0; f <= n_; ++f) {
    const int k = body_of_frame_[static_cast<size_t>(f)];
    theta_[f] = k < 0 ? config_.base_pose[2]
                      : planarAngle(frame.bodies[static_cast<size_t>(k)].orientation);
  }

  const double R = config_.measurement_noise * config_.measurement_noise;
  if (!initialized_) {
    const Eigen::Vector3d prior(R, config_.initial_velocity_sigma * config_.initial_velocity_sigma,
                                config_.initial_acceleration_sigma *
                                    config_.initial_acceleration_sigma);
    for (int i = 0; i < n_; ++i) {
      const double z = wrapAngle(theta_[i + 1] - theta_[i]);
      q_meas_[i] = z;
      x_[static_cast<size_t>(i)] = Eigen::Vector3d(z, 0.0, 0.0);
      P_[static_cast<size_t>(i)] = prior.asDiagonal();
    }
    initialized_ = true;
  } else {
    const double dt = static_cast<double>(frame.utime - last_utime_) * 1e-6;
    const Eigen::Matrix3d F = transition(dt);
    const Eigen::Matrix3d Q = processNoise(dt, config_.process_noise);
    for (int i = 0; i < n_; ++i) {
      Eigen::Vector3d& x = x_[static_cast<size_t>(i)];
      Eigen::Matrix3d& P = P_[static_cast<size_t>(i)];
      x = F * x;
      P = F * P * F.transpose() + Q;
      // Unwrap against the prediction: the measurement is only known modulo
      // 2π, the filter picks the branch nearest to where q is expected.
      const double innovation = wrapAngle(wrapAngle(theta_[i + 1] - theta_[i]) - x[0]);
      q_meas_[i] = x[0] + innovation;
      // H = [1 0 0]: S = P00 + R, K = P e0 / S; Joseph form keeps P symmetric
      // positive definite even with rounding, P = (I − K H) P (I − K H)ᵀ + K R Kᵀ.
      const Eigen::Vector3d K = P.col(0) / (P(0, 0) + R);
      x += K * innovation;
      Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
      A.col(0) -= K;
      P = A * P * A.transpose() + R * K * K.transpose();
    }
  }
  last_utime_ = frame.utime;
  for (int i = 0; i < n_; ++i) {
    q_[i] = x_[static_cast<size_t>(i)][0];
    dq_[i] = x_[static_cast<size_t>(i)][1];
  }
  return true;
}

void MocapEstimator::estimate(int64_t now_utime) {
  if (!initialized_) {
    q_.setZero();
    dq_.setZero();
    return;
  }
  const double dt =
      now_utime > last_utime_ ? static_cast<double>(now_utime - last_utime_) * 1e-6 : 0.0;
  for (int i = 0; i < n_; ++i) {
    const Eigen::Vector3d& x = x_[static_cast<size_t>(i)];
    q_[i] = x[0] + dt * (x[1] + 0.5 * dt * x[2]);
    dq_[i] = x[1] + dt * x[2];
  }
}

}  // namespace softarm
