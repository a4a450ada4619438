// Curvature state estimation from motion capture (SPEC section 3).
//
// Mocap reports 3D rigid-body poses; config maps body ids to the arm's frames
// 0..n (frame 0 = base, optionally untracked with its pose from config). Each
// frame's pose is projected onto the robot plane, the relative in-plane angles
// give the measured curvatures q_i = wrap(θ_i − θ_{i−1}), unwrapped over time
// against the filter's prediction, and one linear Kalman filter per segment
// (constant-acceleration model driven by white jerk) turns them into q and q̇
// at any instant — so the controller can tick faster than mocap and ride
// through dropouts.
//
// Frame validation. A frame is rejected as a whole, and counted once, if any
// configured body is untracked, has a non-finite position or orientation, has
// a quaternion whose norm is further than `quaternion_tolerance` from 1, is
// missing from the frame, or if the frame's utime is not after the last
// accepted frame's (an equal utime is a duplicate and also counts as
// kTimeBackwards). When several problems occur, the frame is counted under the
// first of them in the enum's order (kUntrackedBody before kNonFinite before
// ...), independently of the order of the bodies in the message. A rejected
// frame leaves the estimator's state untouched.
//
// Bodies whose id is not configured are ignored and counted as kUnknownBody
// (one count per such body, in accepted frames only, so every ingest() call
// increments exactly one of accepted() / the frame-rejection counters). When a
// configured id appears more than once in a frame, its first occurrence is used
// and the later ones are ignored.
//
// Real-time use: ingest() and estimate() never allocate after construction,
// given a MocapFrame whose `bodies` vector the caller reuses.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace softarm {

struct MocapBody {
  int32_t id = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // [m], world frame
  Eigen::Vector4d orientation{1.0, 0.0, 0.0, 0.0};     // unit quaternion w, x, y, z
  bool tracked = true;
};

// The caller keeps one frame (bodies.reserve()d) and refills it each message,
// so nothing allocates per tick.
struct MocapFrame {
  int64_t utime = 0;  // [µs]
  std::vector<MocapBody> bodies;
};

enum class MocapRejection : int {
  kUntrackedBody,
  kNonFinite,
  kNonUnitQuaternion,
  kTimeBackwards,
  kMissingBody,
  kUnknownBody,  // not a frame rejection: an ignored body of an accepted frame
  kCount
};

// "untracked_body", "non_finite", "non_unit_quaternion", "time_backwards",
// "missing_body", "unknown_body" (static strings; "invalid" out of range).
const char* toString(MocapRejection reason);

// The world plane the arm moves in, as (first axis, second axis); its normal
// completes the right-handed triad: XY → z, YZ → x, ZX → y. In-plane angles
// are measured from the first axis toward the second (yaw about the normal).
enum class RobotPlane { kXY, kYZ, kZX };

const char* toString(RobotPlane plane);  // "xy", "yz", "zx"

struct EstimatorConfig {
  // n+1 entries: the mocap body id of frames 0..n. body_ids[0] = -1: the base
  // is not tracked and its pose comes from base_pose. Ids are >= 0 otherwise
  // and all distinct.
  std::vector<int32_t> body_ids;
  Eigen::Vector3d base_pose = Eigen::Vector3d::Zero();  // x, y, θ of frame 0 when not tracked
  RobotPlane plane = RobotPlane::kXY;  // angle = direction of the body's local x axis in it
  double quaternion_tolerance = 1e-3;  // | |quat| − 1 | above this → kNonUnitQuaternion
  double measurement_noise = 2e-3;     // σ_m of a measured q_i [rad]
  double process_noise = 50.0;         // white-jerk spectral density σ_j [rad/s³/√Hz]
  // Prior σ of q̇ and q̈ at initialisation (q starts at the measurement with
  // variance σ_m², q̇ = q̈ = 0): large, so the first frames set the rates.
  double initial_velocity_sigma = 10.0;        // [rad/s]
  double initial_acceleration_sigma = 1000.0;  // [rad/s²]
};

class MocapEstimator {
 public:
  // n >= 1 segments. Throws InvalidParameter (a std::invalid_argument) whose
  // parameter() names the bad field, e.g. "body_ids[2]", "measurement_noise".
  MocapEstimator(int n, const EstimatorConfig& config);

  // The validation of the constructor, alone (the config loader reuses it).
  static void validate(int n, const EstimatorConfig& config);

  // Validates the frame; on success projects it, forms the unwrapped q_meas,
  // predicts every segment's filter to frame.utime and corrects it (Joseph
  // form), and sets q(), dq() to the corrected state at frame.utime. The first
  // accepted frame (after construction or reset()) initialises the filters
  // instead: q = q_meas in (−π, π], q̇ = q̈ = 0. Returns false and counts the
  // reason on rejection, leaving the state untouched.
  bool ingest(const MocapFrame& frame);

  // q(), dq() ← the filter state predicted to now_utime (constant
  // acceleration from the last accepted frame). Does not change the filter
  // state; now_utime at or before the last frame gives the last frame's state.
  // Before the first accepted frame q() and dq() are zero.
  void estimate(int64_t now_utime);

  const Eigen::VectorXd& q() const { return q_; }
  const Eigen::VectorXd& dq() const { return dq_; }
  bool initialized() const { return initialized_; }
  int64_t lastFrameUtime() const { return last_utime_; }  // 0 before the first frame
  const Eigen::VectorXd& measuredQ() const { return q_meas_; }  // last accepted, unwrapped

  // Per segment i (0-based): the filter's state [q, q̇, q̈] and covariance at
  // lastFrameUtime().
  const Eigen::Vector3d& filterState(int i) const { return x_[static_cast<size_t>(i)]; }
  const Eigen::Matrix3d& filterCovariance(int i) const { return P_[static_cast<size_t>(i)]; }

  uint64_t accepted() const { return accepted_; }
  uint64_t rejected(MocapRejection reason) const;
  // Rejected frames (every reason but kUnknownBody): accepted() + rejectedTotal()
  // = number of ingest() calls.
  uint64_t rejectedTotal() const;

  // Forgets the state (the next accepted frame initialises, whatever its
  // utime); the counters are kept.
  void reset();

  int n() const { return n_; }
  const EstimatorConfig& config() const { return config_; }

 private:
  int frameIndexOf(int32_t id) const;  // frame 0..n of a configured id, -1 if none
  MocapRejection checkBody(const MocapBody& body) const;  // kCount if fine
  double planarAngle(const Eigen::Vector4d& quaternion) const;

  int n_;
  EstimatorConfig config_;
  std::vector<std::pair<int32_t, int>> id_to_frame_;  // tracked frames, sorted by id
  std::vector<int> body_of_frame_;                     // (n+1) index into frame.bodies, -1 none
  Eigen::VectorXd theta_;                              // (n+1) absolute in-plane angles
  std::vector<Eigen::Vector3d> x_;                     // (n) filter states
  std::vector<Eigen::Matrix3d> P_;                     // (n) filter covariances
  Eigen::VectorXd q_, dq_, q_meas_;
  bool initialized_ = false;
  int64_t last_utime_ = 0;
  uint64_t accepted_ = 0;
  std::array<uint64_t, static_cast<size_t>(MocapRejection::kCount)> rejected_{};
};

// The `controller.estimator` section of a YAML config file for an arm of n
// segments (mocap_estimator_config.hpp documents the keys). Throws ConfigError
// naming the key, e.g. "controller.estimator.body_ids".
EstimatorConfig loadEstimatorConfig(const std::string& path, int n);

}  // namespace softarm
