// The mocap state estimator (SPEC 3): frames are synthesised from a known
// curvature trajectory through the model's forward kinematics, lifted to 3D
// poses on the configured plane (with an arbitrary roll and pitch of each body
// about its own axes and a random quaternion sign, none of which may change
// the projected angle), and the estimate is compared with the trajectory.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>
#include <string>

#include "../../cpp/src/mocap_estimator_config.hpp"
#include "alloc_counter.hpp"
#include "softarm/kinematics.hpp"
#include "softarm/mocap_estimator.hpp"
#include "softarm/model.hpp"
#include "test_util.hpp"

namespace {

using softarm::EstimatorConfig;
using softarm::MocapBody;
using softarm::MocapEstimator;
using softarm::MocapFrame;
using softarm::MocapRejection;
using softarm::RobotPlane;

constexpr double kPi = 3.14159265358979323846;
constexpr int64_t kMocapPeriod = 4000;  // 250 Hz [µs]

softarm::ModelParameters arm(int n, const Eigen::Vector3d& base) {
  softarm::ModelParameters p;
  p.lengths = Eigen::VectorXd::LinSpaced(n, 0.08, 0.12);
  p.masses = Eigen::VectorXd::Constant(n, 0.05);
  p.stiffness = Eigen::VectorXd::Constant(n, 0.4);
  p.damping = Eigen::VectorXd::Constant(n, 0.03);
  p.base = base;
  return p;
}

// Columns: the plane's first axis, second axis, normal (a right-handed triad).
Eigen::Matrix3d planeAxes(RobotPlane plane) {
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d A;
  switch (plane) {
    case RobotPlane::kXY: A << I.col(0), I.col(1), I.col(2); break;
    case RobotPlane::kYZ: A << I.col(1), I.col(2), I.col(0); break;
    case RobotPlane::kZX: A << I.col(2), I.col(0), I.col(1); break;
  }
  return A;
}

// Synthesises mocap frames of an arm: frame i of the model is mocap body
// ids[i] (ids[0] = -1: the base is not in the message).
struct Rig {
  Rig(int n_, RobotPlane plane_, bool base_tracked, const Eigen::Vector3d& base = {0.2, -0.1, 0.7},
      uint32_t seed = 1)
      : n(n_), plane(plane_), model(arm(n_, base)), data(model), rng(seed) {
    ids.push_back(base_tracked ? 40 : -1);
    for (int i = 1; i <= n; ++i) ids.push_back(10 + 3 * i);  // not 0..n: ids are looked up
    frame.bodies.reserve(static_cast<size_t>(n) + 4);
  }

  EstimatorConfig config() const {
    EstimatorConfig c;
    c.body_ids = ids;
    c.base_pose = model.base();
    c.plane = plane;
    return c;
  }

  // The frame of curvature q at utime. Bodies are listed in reverse order so
  // that nothing relies on the message order.
  const MocapFrame& at(const Eigen::VectorXd& q, int64_t utime) {
    const Eigen::MatrixX3d poses = softarm::forwardKinematics(model, data, q);
    const Eigen::Matrix3d A = planeAxes(plane);
    std::uniform_real_distribution<double> tilt(-0.6, 0.6), height(-0.05, 0.05);
    std::bernoulli_distribution flip(0.5);
    frame.utime = utime;
    frame.bodies.clear();
    for (int i = n; i >= 0; --i) {
      if (ids[static_cast<size_t>(i)] < 0) continue;
      const double th = poses(i, 2);
      // Body axes: x along the tangent in the plane, z the plane normal; then
      // a pitch about the body's y (x leaves the plane but keeps its in-plane
      // direction) and a roll about the pitched x (x unchanged): neither may
      // change the projected angle.
      Eigen::Matrix3d Rplane;
      Rplane << std::cos(th), -std::sin(th), 0.0, std::sin(th), std::cos(th), 0.0, 0.0, 0.0, 1.0;
      const Eigen::Matrix3d R = A * Rplane *
                                Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()).matrix() *
                                Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()).matrix();
      Eigen::Quaterniond quat(R);
      if (flip(rng)) quat.coeffs() = -quat.coeffs();
      MocapBody b;
      b.id = ids[static_cast<size_t>(i)];
      b.position = A * Eigen::Vector3d(poses(i, 0), poses(i, 1), height(rng));
      b.orientation = Eigen::Vector4d(quat.w(), quat.x(), quat.y(), quat.z());
      frame.bodies.push_back(b);
    }
    return frame;
  }

  MocapBody& body(int model_frame) {
    for (auto& b : frame.bodies) {
      if (b.id == ids[static_cast<size_t>(model_frame)]) return b;
    }
    throw std::logic_error("no such body");
  }

  int n;
  RobotPlane plane;
  softarm::Model model;
  softarm::Data data;
  std::vector<int32_t> ids;
  MocapFrame frame;
  std::mt19937 rng;
};

// The paper's reference with a phase per segment, and its derivative.
Eigen::VectorXd paperQ(int n, double t) {
  Eigen::VectorXd q(n);
  for (int i = 0; i < n; ++i) q[i] = kPi / 20 - kPi / 24 * std::cos(2 * kPi * t / 3 + 0.9 * i);
  return q;
}
Eigen::VectorXd paperDq(int n, double t) {
  Eigen::VectorXd dq(n);
  for (int i = 0; i < n; ++i) {
    dq[i] = kPi / 24 * (2 * kPi / 3) * std::sin(2 * kPi * t / 3 + 0.9 * i);
  }
  return dq;
}

double seconds(int64_t utime) { return static_cast<double>(utime) * 1e-6; }

// Steady-state posterior covariance of the constant-acceleration filter,
// iterated in the textbook (non-Joseph) form straight from the model's
// definition, as an independent reference for the error statistics.
Eigen::Matrix3d steadyStateCovariance(double dt, double sigma_m, double sigma_j,
                                      Eigen::Matrix3d* prior = nullptr) {
  Eigen::Matrix3d F;
  F << 1, dt, dt * dt / 2, 0, 1, dt, 0, 0, 1;
  Eigen::Matrix3d Q;
  Q << std::pow(dt, 5) / 20, std::pow(dt, 4) / 8, std::pow(dt, 3) / 6, std::pow(dt, 4) / 8,
      std::pow(dt, 3) / 3, dt * dt / 2, std::pow(dt, 3) / 6, dt * dt / 2, dt;
  Q *= sigma_j * sigma_j;
  Eigen::Matrix3d P = Eigen::Vector3d(1, 1, 1).asDiagonal();
  Eigen::Matrix3d Pp = P;
  for (int k = 0; k < 20000; ++k) {
    Pp = F * P * F.transpose() + Q;
    const Eigen::Vector3d K = Pp.col(0) / (Pp(0, 0) + sigma_m * sigma_m);
    P = Pp - K * Pp.row(0);
  }
  if (prior) *prior = Pp;
  return P;
}

// The covariance of the error the steady-state filter actually makes when the
// truth is a smooth trajectory (no random jerk) and only the measurement is
// noisy: e ← (I − K H) F e − K v, so Σ = A F Σ Fᵀ Aᵀ + σ_m² K Kᵀ. (The filter's
// own P also budgets for the white jerk it assumes, so it is larger.)
Eigen::Matrix3d noiseOnlyErrorCovariance(double dt, double sigma_m, double sigma_j) {
  Eigen::Matrix3d prior;
  steadyStateCovariance(dt, sigma_m, sigma_j, &prior);
  const Eigen::Vector3d K = prior.col(0) / (prior(0, 0) + sigma_m * sigma_m);
  Eigen::Matrix3d F;
  F << 1, dt, dt * dt / 2, 0, 1, dt, 0, 0, 1;
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  A.col(0) -= K;
  const Eigen::Matrix3d M = A * F;
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (int k = 0; k < 20000; ++k) S = M * S * M.transpose() + sigma_m * sigma_m * K * K.transpose();
  return S;
}

const RobotPlane kPlanes[] = {RobotPlane::kXY, RobotPlane::kYZ, RobotPlane::kZX};

// ---------------------------------------------------------------------------

TEST(AllocationCounter, SeesOperatorNewEigenAndMalloc) {
  softarm::testing::AllocationCounter outer;
  {
    softarm::testing::AllocationCounter c;
    int* p = new int(3);
    asm volatile("" : : "g"(p) : "memory");  // keep the compiler from eliding the pair
    delete p;
    EXPECT_EQ(c.allocations(), 1u);
    EXPECT_EQ(c.deallocations(), 1u);
  }
  {
    softarm::testing::AllocationCounter c;
    Eigen::VectorXd v = Eigen::VectorXd::Random(64);  // Eigen allocates through std::malloc
    asm volatile("" : : "g"(v.data()) : "memory");
    EXPECT_GE(c.allocations(), 1u);
    EXPECT_GE(c.bytes(), 64 * sizeof(double));
  }
  {
    softarm::testing::AllocationCounter c;
    std::vector<double> v;
    v.reserve(10);
    asm volatile("" : : "g"(v.data()) : "memory");
    EXPECT_EQ(c.allocations(), 1u);
  }
  EXPECT_GE(outer.allocations(), 3u);
}

TEST(MocapEstimator, RecoversExactCurvatureOnEveryPlane) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-3.1, 3.1);
  for (RobotPlane plane : kPlanes) {
    for (bool base_tracked : {false, true}) {
      SCOPED_TRACE(std::string(softarm::toString(plane)) + (base_tracked ? " tracked" : " config"));
      Rig rig(5, plane, base_tracked);
      for (int trial = 0; trial < 20; ++trial) {
        MocapEstimator est(5, rig.config());
        Eigen::VectorXd q(5);
        for (int i = 0; i < 5; ++i) q[i] = angle(rng);
        ASSERT_TRUE(est.ingest(rig.at(q, 1000)));
        // The first frame initialises q to the measurement.
        EXPECT_LT((est.measuredQ() - q).cwiseAbs().maxCoeff(), 1e-12);
        EXPECT_LT((est.q() - q).cwiseAbs().maxCoeff(), 1e-12);
        EXPECT_EQ(est.dq(), Eigen::VectorXd::Zero(5));
      }
    }
  }
}

TEST(MocapEstimator, TracksNoiseFreeTrajectoryOnEveryPlane) {
  for (RobotPlane plane : kPlanes) {
    SCOPED_TRACE(softarm::toString(plane));
    Rig rig(5, plane, plane == RobotPlane::kYZ);
    MocapEstimator est(5, rig.config());  // default noise figures
    for (int64_t t = 0; t <= 3'000'000; t += kMocapPeriod) {
      const Eigen::VectorXd q = paperQ(5, seconds(t));
      ASSERT_TRUE(est.ingest(rig.at(q, t)));
      EXPECT_LT((est.measuredQ() - q).cwiseAbs().maxCoeff(), 1e-12);
      if (t >= 500'000) {
        // A constant-acceleration filter follows quadratics exactly; what
        // remains is the lag to the trajectory's jerk (A ω³ = 1.2 rad/s³),
        // ~2e-6 rad and ~4e-4 rad/s at the default σ_m, σ_j.
        EXPECT_LT((est.q() - q).cwiseAbs().maxCoeff(), 1e-5);
        EXPECT_LT((est.dq() - paperDq(5, seconds(t))).cwiseAbs().maxCoeff(), 2e-3);
      }
    }
    EXPECT_EQ(est.accepted(), 751u);
    EXPECT_EQ(est.rejectedTotal(), 0u);
  }
}

// Errors under Gaussian angle noise match what the steady-state Kalman gain
// makes of that noise (computed independently above): the filter is neither
// worse nor better than its equations, and q is far more accurate than one
// measurement.
TEST(MocapEstimator, ConvergesUnderNoiseToTheKalmanCovariance) {
  const double sigma = 0.01, sigma_j = 10.0, dt = seconds(kMocapPeriod);
  Rig rig(5, RobotPlane::kXY, false);
  EstimatorConfig c = rig.config();
  c.measurement_noise = sigma;
  c.process_noise = sigma_j;
  MocapEstimator est(5, c);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, sigma);
  double sq = 0, sdq = 0, sraw = 0;
  int count = 0;
  for (int64_t t = 0; t <= 20'000'000; t += kMocapPeriod) {
    const Eigen::VectorXd q = paperQ(5, seconds(t));
    Eigen::VectorXd noisy = q;
    for (int i = 0; i < 5; ++i) noisy[i] += noise(rng);
    ASSERT_TRUE(est.ingest(rig.at(noisy, t)));
    if (t < 1'000'000) continue;
    sq += (est.q() - q).squaredNorm();
    sdq += (est.dq() - paperDq(5, seconds(t))).squaredNorm();
    sraw += (est.measuredQ() - q).squaredNorm();
    count += 5;
  }
  const double rms_q = std::sqrt(sq / count), rms_dq = std::sqrt(sdq / count);
  const Eigen::Matrix3d P = steadyStateCovariance(dt, sigma, sigma_j);
  const Eigen::Matrix3d S = noiseOnlyErrorCovariance(dt, sigma, sigma_j);
  EXPECT_NEAR(std::sqrt(sraw / count), sigma, 0.05 * sigma);  // the noise is what we injected
  EXPECT_LT(rms_q, 0.5 * sigma);
  EXPECT_GT(rms_q, 0.85 * std::sqrt(S(0, 0)));
  EXPECT_LT(rms_q, 1.15 * std::sqrt(S(0, 0)));
  EXPECT_GT(rms_dq, 0.85 * std::sqrt(S(1, 1)));
  EXPECT_LT(rms_dq, 1.15 * std::sqrt(S(1, 1)));
  // The filter's own covariance has converged to the same steady state.
  for (int i = 0; i < 5; ++i) {
    EXPECT_LT((est.filterCovariance(i) - P).cwiseAbs().maxCoeff(), 1e-6 * P.cwiseAbs().maxCoeff());
  }
}

TEST(MocapEstimator, RidesThroughADropout) {
  const double sigma = 0.01, sigma_j = 10.0, dt = seconds(kMocapPeriod);
  Rig rig(5, RobotPlane::kXY, false);
  EstimatorConfig c = rig.config();
  c.measurement_noise = sigma;
  c.process_noise = sigma_j;
  MocapEstimator est(5, c);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, sigma);
  // The error the filter makes of the noise on this smooth trajectory.
  const Eigen::Matrix3d S = noiseOnlyErrorCovariance(dt, sigma, sigma_j);
  const int64_t gap_start = 2'000'000, gap_end = 2'100'000;  // 100 ms without frames
  double worst_ratio_in_gap = 0, worst_after = 0;
  // The controller ticks at 1 kHz; mocap arrives every 4th tick, except in the gap.
  for (int64_t t = 0; t <= 3'000'000; t += 1000) {
    const bool frame_due = t % kMocapPeriod == 0 && (t <= gap_start || t >= gap_end);
    if (frame_due) {
      Eigen::VectorXd noisy = paperQ(5, seconds(t));
      for (int i = 0; i < 5; ++i) noisy[i] += noise(rng);
      ASSERT_TRUE(est.ingest(rig.at(noisy, t)));
    }
    est.estimate(t);
    const Eigen::VectorXd err = est.q() - paperQ(5, seconds(t));
    ASSERT_TRUE(err.allFinite());
    if (t > gap_start && t < gap_end) {
      EXPECT_EQ(est.lastFrameUtime(), gap_start);
      // Bound: 5 σ of the error at the gap's start carried over the gap
      // (F Σ Fᵀ) plus what the constant-acceleration model misses of the
      // trajectory's jerk, A ω³ τ³/6.
      const double tau = seconds(t - gap_start);
      Eigen::Matrix3d F;
      F << 1, tau, tau * tau / 2, 0, 1, tau, 0, 0, 1;
      const double var = (F * S * F.transpose())(0, 0);
      const double jerk = kPi / 24 * std::pow(2 * kPi / 3, 3);
      const double bound = 5 * std::sqrt(var) + jerk * std::pow(tau, 3) / 6;
      worst_ratio_in_gap = std::max(worst_ratio_in_gap, err.cwiseAbs().maxCoeff() / bound);
    }
    if (t >= gap_end + 100'000) worst_after = std::max(worst_after, err.cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_ratio_in_gap, 1.0);
  EXPECT_GT(worst_ratio_in_gap, 0.0);
  // 100 ms after the gap the error is back within 5 σ of the steady state.
  EXPECT_LT(worst_after, 5 * std::sqrt(S(0, 0)));
}

TEST(MocapEstimator, EstimateBetweenFramesIsTheConstantAccelerationPrediction) {
  Rig rig(3, RobotPlane::kZX, true);
  MocapEstimator est(3, rig.config());
  MocapEstimator twin(3, rig.config());  // same frames, never asked for estimates in between
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.002);
  for (int64_t t = 0; t <= 1'000'000; t += kMocapPeriod) {
    Eigen::VectorXd q = paperQ(3, seconds(t));
    for (int i = 0; i < 3; ++i) q[i] += noise(rng);
    const MocapFrame& f = rig.at(q, t);
    ASSERT_TRUE(est.ingest(f));
    ASSERT_TRUE(twin.ingest(f));
    const Eigen::VectorXd q0 = est.q(), dq0 = est.dq();
    Eigen::VectorXd qs[4], dqs[4];
    qs[0] = q0;
    dqs[0] = dq0;
    // 1 kHz ticks between 250 Hz frames, asked out of order.
    for (int k : {3, 1, 2}) {
      est.estimate(t + 1000 * k);
      qs[k] = est.q();
      dqs[k] = est.dq();
    }
    // The prediction is a quadratic in time whose derivative is dq: exact
    // trapezoidal integration, constant second difference, linear dq.
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT((qs[k + 1] - qs[k] - 0.0005 * (dqs[k] + dqs[k + 1])).cwiseAbs().maxCoeff(), 1e-12);
    }
    EXPECT_LT((dqs[2] - 2 * dqs[1] + dqs[0]).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((dqs[3] - 2 * dqs[2] + dqs[1]).cwiseAbs().maxCoeff(), 1e-9);
    // At or before the last frame: the frame's state itself.
    est.estimate(t);
    EXPECT_EQ(est.q(), q0);
    est.estimate(t - 2500);
    EXPECT_EQ(est.q(), q0);
    EXPECT_EQ(est.dq(), dq0);
  }
  // Estimates never touched the filter: bit-identical to the twin.
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(est.filterState(i), twin.filterState(i));
    EXPECT_EQ(est.filterCovariance(i), twin.filterCovariance(i));
  }
  // And the state itself extrapolates as q + q̇ τ + q̈ τ²/2.
  est.estimate(est.lastFrameUtime() + 3000);
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d& x = est.filterState(i);
    EXPECT_NEAR(est.q()[i], x[0] + x[1] * 0.003 + x[2] * 0.003 * 0.003 / 2, 1e-14);
    EXPECT_NEAR(est.dq()[i], x[1] + x[2] * 0.003, 1e-12);
  }
}

TEST(MocapEstimator, UnwrapsCurvatureBeyondPi) {
  for (RobotPlane plane : kPlanes) {
    SCOPED_TRACE(softarm::toString(plane));
    Rig rig(3, plane, false);
    MocapEstimator est(3, rig.config());
    // Segment 1 winds up from 2.5 rad to 2.5 + 4π, segment 2 down through −π,
    // segment 3 oscillates across the wrap boundary at π.
    for (int64_t t = 0; t <= 2'000'000; t += kMocapPeriod) {
      const double s = seconds(t);
      Eigen::VectorXd q(3);
      q << 2.5 + 2 * kPi * s, -2.8 - 3.0 * s, kPi - 0.05 + 0.1 * std::sin(kPi * s);
      ASSERT_TRUE(est.ingest(rig.at(q, t)));
      EXPECT_LT((est.measuredQ() - q).cwiseAbs().maxCoeff(), 1e-9) << "t = " << s;
      // Continuity: no 2π jumps, only the filter's small lag to segment 3's jerk.
      if (s > 0.5) {
        EXPECT_LT((est.q() - q).cwiseAbs().maxCoeff(), 1e-4) << "t = " << s;
      }
    }
    EXPECT_NEAR(est.q()[0], 2.5 + 4 * kPi, 1e-6);
    EXPECT_NEAR(est.dq()[0], 2 * kPi, 1e-4);
    EXPECT_NEAR(est.dq()[1], -3.0, 1e-4);
  }
}

TEST(MocapEstimator, BasePoseFromConfigOrTracked) {
  const Eigen::VectorXd q = (Eigen::VectorXd(4) << 0.3, -0.5, 1.1, 0.05).finished();
  // Untracked: the base angle comes from config; a wrong config angle shows
  // up, one for one, in q_1 only.
  {
    Rig rig(4, RobotPlane::kXY, false, {0.3, 0.1, -2.0});
    EstimatorConfig c = rig.config();
    MocapEstimator right(4, c);
    ASSERT_TRUE(right.ingest(rig.at(q, 10)));
    EXPECT_LT((right.q() - q).cwiseAbs().maxCoeff(), 1e-12);
    c.base_pose[2] = -2.25;
    MocapEstimator wrong(4, c);
    ASSERT_TRUE(wrong.ingest(rig.at(q, 10)));
    EXPECT_NEAR(wrong.q()[0], q[0] + 0.25, 1e-12);
    EXPECT_LT((wrong.q().tail(3) - q.tail(3)).cwiseAbs().maxCoeff(), 1e-12);
    // An untracked base needs no body in the frame.
    EXPECT_EQ(rig.frame.bodies.size(), 4u);
  }
  // Tracked: the base body's pose is used and the config pose ignored.
  {
    Rig rig(4, RobotPlane::kYZ, true, {0.3, 0.1, 2.8});
    EstimatorConfig c = rig.config();
    c.base_pose = Eigen::Vector3d(5.0, 5.0, -1.0);
    MocapEstimator est(4, c);
    ASSERT_TRUE(est.ingest(rig.at(q, 10)));
    EXPECT_LT((est.q() - q).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ(rig.frame.bodies.size(), 5u);
  }
}

// ---- rejection ------------------------------------------------------------

struct Snapshot {
  explicit Snapshot(MocapEstimator& e) {
    utime = e.lastFrameUtime();
    e.estimate(utime + 2000);
    q = e.q();
    dq = e.dq();
    meas = e.measuredQ();
    for (int i = 0; i < e.n(); ++i) {
      x.push_back(e.filterState(i));
      P.push_back(e.filterCovariance(i));
    }
  }
  bool operator==(const Snapshot& o) const {
    return utime == o.utime && q == o.q && dq == o.dq && meas == o.meas && x == o.x && P == o.P;
  }
  int64_t utime;
  Eigen::VectorXd q, dq, meas;
  std::vector<Eigen::Vector3d> x;
  std::vector<Eigen::Matrix3d> P;
};

class Rejection : public ::testing::Test {
 protected:
  Rejection() : rig(4, RobotPlane::kXY, true), est(4, rig.config()) {
    for (int64_t t = 0; t <= 200'000; t += kMocapPeriod) {
      EXPECT_TRUE(est.ingest(rig.at(paperQ(4, seconds(t)), t)));
    }
    calls = est.accepted();
  }

  // Fills rig.frame with the next frame after the last accepted one.
  Rig& next() {
    rig.at(paperQ(4, seconds(est.lastFrameUtime() + kMocapPeriod)),
           est.lastFrameUtime() + kMocapPeriod);
    return rig;
  }

  // Ingests a frame that must be rejected for `reason`, and checks that it
  // counted exactly that and changed nothing.
  void expectRejected(const MocapFrame& f, MocapRejection reason) {
    const Snapshot before(est);
    const uint64_t accepted = est.accepted();
    const uint64_t count = est.rejected(reason);
    const uint64_t total = est.rejectedTotal();
    EXPECT_FALSE(est.ingest(f)) << softarm::toString(reason);
    ++calls;
    EXPECT_EQ(est.rejected(reason), count + 1) << softarm::toString(reason);
    EXPECT_EQ(est.rejectedTotal(), total + 1);
    EXPECT_EQ(est.accepted(), accepted);
    EXPECT_TRUE(Snapshot(est) == before) << softarm::toString(reason);
  }

  Rig rig;
  MocapEstimator est;
  uint64_t calls = 0;
};

TEST_F(Rejection, EachReasonCountedExactlyAndStateUntouched) {
  const double nan = std::nan("");
  next().body(2).tracked = false;
  expectRejected(rig.frame, MocapRejection::kUntrackedBody);
  next().body(0).tracked = false;  // the tracked base counts as a body like any other
  expectRejected(rig.frame, MocapRejection::kUntrackedBody);
  next().body(3).position[1] = nan;
  expectRejected(rig.frame, MocapRejection::kNonFinite);
  next().body(1).orientation[2] = nan;
  expectRejected(rig.frame, MocapRejection::kNonFinite);
  next().body(4).orientation[0] = std::numeric_limits<double>::infinity();
  expectRejected(rig.frame, MocapRejection::kNonFinite);
  next().body(4).orientation *= 1.01;
  expectRejected(rig.frame, MocapRejection::kNonUnitQuaternion);
  next().body(2).orientation.setZero();
  expectRejected(rig.frame, MocapRejection::kNonUnitQuaternion);
  next().frame.utime = est.lastFrameUtime() - 1;
  expectRejected(rig.frame, MocapRejection::kTimeBackwards);
  next().frame.utime = est.lastFrameUtime();  // a duplicate
  expectRejected(rig.frame, MocapRejection::kTimeBackwards);
  next().frame.bodies.erase(rig.frame.bodies.begin() + 1);
  expectRejected(rig.frame, MocapRejection::kMissingBody);
  next().frame.bodies.clear();
  expectRejected(rig.frame, MocapRejection::kMissingBody);
  // Several problems: counted once, under the first reason in enum order,
  // whatever the order of the bodies.
  next().frame.utime = est.lastFrameUtime();
  rig.body(4).orientation *= 2.0;
  rig.body(1).tracked = false;
  expectRejected(rig.frame, MocapRejection::kUntrackedBody);
  next().body(0).position[0] = nan;  // the base is listed last, after body 3
  rig.body(3).orientation *= 0.5;
  rig.frame.bodies.erase(rig.frame.bodies.begin() + 2);  // and body 2 is missing
  expectRejected(rig.frame, MocapRejection::kNonFinite);

  EXPECT_EQ(est.rejected(MocapRejection::kUntrackedBody), 3u);
  EXPECT_EQ(est.rejected(MocapRejection::kNonFinite), 4u);
  EXPECT_EQ(est.rejected(MocapRejection::kNonUnitQuaternion), 2u);
  EXPECT_EQ(est.rejected(MocapRejection::kTimeBackwards), 2u);
  EXPECT_EQ(est.rejected(MocapRejection::kMissingBody), 2u);
  EXPECT_EQ(est.rejected(MocapRejection::kUnknownBody), 0u);
  EXPECT_EQ(est.accepted() + est.rejectedTotal(), calls);

  // Quaternions within the tolerance are accepted and normalised: the angle is exact.
  const Eigen::VectorXd q = paperQ(4, seconds(est.lastFrameUtime() + kMocapPeriod));
  next().body(2).orientation *= 1.0 + 0.9e-3;
  rig.body(3).orientation *= 1.0 - 0.9e-3;
  EXPECT_TRUE(est.ingest(rig.frame));
  EXPECT_LT((est.measuredQ() - q).cwiseAbs().maxCoeff(), 1e-12);
}

TEST_F(Rejection, UnknownBodiesAreCountedButTheFrameIsAccepted) {
  next();
  MocapBody stray;
  stray.id = 99;
  stray.tracked = false;  // whatever its state: an unknown body is ignored
  stray.position[0] = std::nan("");
  rig.frame.bodies.insert(rig.frame.bodies.begin() + 2, stray);
  stray.id = -1;
  rig.frame.bodies.push_back(stray);
  const Eigen::VectorXd q = paperQ(4, seconds(rig.frame.utime));
  const uint64_t accepted = est.accepted();
  EXPECT_TRUE(est.ingest(rig.frame));
  EXPECT_EQ(est.accepted(), accepted + 1);
  EXPECT_EQ(est.rejected(MocapRejection::kUnknownBody), 2u);
  EXPECT_EQ(est.rejectedTotal(), 0u);
  EXPECT_LT((est.measuredQ() - q).cwiseAbs().maxCoeff(), 1e-12);
  // A configured id repeated later in the frame: the first occurrence counts.
  next();
  MocapBody copy = rig.body(2);
  copy.tracked = false;
  rig.frame.bodies.push_back(copy);
  EXPECT_TRUE(est.ingest(rig.frame));
}

TEST_F(Rejection, ResetForgetsTheStateButKeepsTheCounters) {
  next().body(1).tracked = false;
  EXPECT_FALSE(est.ingest(rig.frame));
  const uint64_t accepted = est.accepted();
  est.reset();
  EXPECT_FALSE(est.initialized());
  est.estimate(123);
  EXPECT_EQ(est.q(), Eigen::VectorXd::Zero(4));
  EXPECT_EQ(est.accepted(), accepted);
  EXPECT_EQ(est.rejected(MocapRejection::kUntrackedBody), 1u);
  // The next frame initialises, even with an earlier utime (a restarted clock).
  const Eigen::VectorXd q = (Eigen::VectorXd(4) << 1.0, -1.0, 2.0, 0.0).finished();
  EXPECT_TRUE(est.ingest(rig.at(q, 5)));
  EXPECT_TRUE(est.initialized());
  EXPECT_EQ(est.lastFrameUtime(), 5);
  EXPECT_LT((est.q() - q).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(est.dq(), Eigen::VectorXd::Zero(4));
}

TEST(MocapEstimator, NoHeapAllocationInIngestOrEstimate) {
  Rig rig(5, RobotPlane::kYZ, true);
  MocapEstimator est(5, rig.config());
  MocapFrame frames[3];
  for (auto& f : frames) f.bodies.reserve(16);
  auto fill = [&](MocapFrame& f, int64_t t) {
    const MocapFrame& src = rig.at(paperQ(5, seconds(t)), t);
    f.utime = src.utime;
    f.bodies.assign(src.bodies.begin(), src.bodies.end());  // within the reserve: no allocation
  };
  // good, rejected (untracked + unknown body), good
  fill(frames[0], 4000);
  fill(frames[1], 8000);
  frames[1].bodies[1].tracked = false;
  frames[1].bodies.push_back(MocapBody{});
  frames[1].bodies.back().id = 777;
  fill(frames[2], 8000);
  ASSERT_TRUE(est.ingest(frames[0]));  // warm-up: the initialisation path
  softarm::testing::AllocationCounter counter;
  bool ok = true;
  for (int k = 0; k < 50; ++k) {
    const int64_t t = 8000 + 4000 * k;
    frames[1].utime = t;
    frames[2].utime = t;
    ok &= !est.ingest(frames[1]);
    for (int tick = 0; tick < 4; ++tick) est.estimate(t - 4000 + 1000 * tick);
    ok &= est.ingest(frames[2]);
    est.estimate(t + 1000);
  }
  est.reset();
  ok &= est.ingest(frames[2]);  // the initialisation path again
  est.estimate(frames[2].utime + 500);
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(counter.deallocations(), 0u);
  EXPECT_TRUE(ok);
  EXPECT_EQ(est.rejected(MocapRejection::kUntrackedBody), 50u);
}

// ---- configuration --------------------------------------------------------

std::string rejectedParameter(int n, const EstimatorConfig& c) {
  try {
    MocapEstimator e(n, c);
  } catch (const softarm::InvalidParameter& e) {
    return e.parameter();
  }
  return "(accepted)";
}

TEST(MocapEstimatorConfig, ConstructorRejectsBadConfigNamingTheField) {
  EstimatorConfig ok;
  ok.body_ids = {-1, 1, 2, 3};
  EXPECT_EQ(rejectedParameter(3, ok), "(accepted)");
  EXPECT_EQ(rejectedParameter(4, ok), "body_ids");
  EXPECT_EQ(rejectedParameter(2, ok), "body_ids");
  auto c = ok;
  c.body_ids = {-1, 1, 2, 1};
  EXPECT_EQ(rejectedParameter(3, c), "body_ids[3]");
  c.body_ids = {2, 1, 2, 3};
  EXPECT_EQ(rejectedParameter(3, c), "body_ids[2]");
  c.body_ids = {-1, 1, -1, 3};
  EXPECT_EQ(rejectedParameter(3, c), "body_ids[2]");
  c.body_ids = {-2, 1, 2, 3};
  EXPECT_EQ(rejectedParameter(3, c), "body_ids[0]");
  c = ok;
  c.measurement_noise = -1e-3;
  EXPECT_EQ(rejectedParameter(3, c), "measurement_noise");
  c = ok;
  c.measurement_noise = 0.0;
  EXPECT_EQ(rejectedParameter(3, c), "measurement_noise");
  c = ok;
  c.process_noise = -5.0;
  EXPECT_EQ(rejectedParameter(3, c), "process_noise");
  c = ok;
  c.process_noise = std::numeric_limits<double>::infinity();
  EXPECT_EQ(rejectedParameter(3, c), "process_noise");
  c = ok;
  c.quaternion_tolerance = 0.0;
  EXPECT_EQ(rejectedParameter(3, c), "quaternion_tolerance");
  c.quaternion_tolerance = 1.0;
  EXPECT_EQ(rejectedParameter(3, c), "quaternion_tolerance");
  c = ok;
  c.base_pose[1] = std::nan("");
  EXPECT_EQ(rejectedParameter(3, c), "base_pose[1]");
  c = ok;
  c.initial_velocity_sigma = 0.0;
  EXPECT_EQ(rejectedParameter(3, c), "initial_velocity_sigma");
  EXPECT_EQ(rejectedParameter(0, EstimatorConfig{{-1}}), "n");
}

EstimatorConfig parseYaml(const std::string& text, int n) {
  const softarm::detail::YamlSection section(YAML::Load(text), "controller.estimator", "test.yaml");
  return softarm::parseEstimatorConfig(section, n);
}

std::string yamlErrorKey(const std::string& text, int n) {
  return softarm::testing::configErrorKey([&] { parseYaml(text, n); });
}

TEST(MocapEstimatorConfig, ParsesTheYamlSection) {
  const EstimatorConfig d = parseYaml("body_ids: [-1, 4, 5]\n", 2);
  EXPECT_EQ(d.body_ids, (std::vector<int32_t>{-1, 4, 5}));
  EXPECT_EQ(d.base_pose, Eigen::Vector3d::Zero());
  EXPECT_EQ(d.plane, RobotPlane::kXY);
  EXPECT_EQ(d.quaternion_tolerance, 1e-3);
  EXPECT_EQ(d.measurement_noise, 2e-3);
  EXPECT_EQ(d.process_noise, 50.0);
  const EstimatorConfig c = parseYaml(
      "body_ids: [7, 4, 5]\nbase_pose: [0.1, -0.2, 1.5]\nplane: zx\n"
      "quaternion_tolerance: 0.01\nmeasurement_noise: 0.005\nprocess_noise: 20\n",
      2);
  EXPECT_EQ(c.body_ids, (std::vector<int32_t>{7, 4, 5}));
  EXPECT_EQ(c.base_pose, Eigen::Vector3d(0.1, -0.2, 1.5));
  EXPECT_EQ(c.plane, RobotPlane::kZX);
  EXPECT_EQ(c.quaternion_tolerance, 0.01);
  EXPECT_EQ(c.measurement_noise, 0.005);
  EXPECT_EQ(c.process_noise, 20.0);
  EXPECT_EQ(parseYaml("body_ids: [-1, 4]\nplane: yz\n", 1).plane, RobotPlane::kYZ);
}

TEST(MocapEstimatorConfig, YamlErrorsNameTheKey) {
  const std::string k = "controller.estimator.";
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 5]\n", 2), "(accepted)");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 5, 6]\n", 2), k + "body_ids");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4]\n", 2), k + "body_ids");
  EXPECT_EQ(yamlErrorKey("body_ids: 4\n", 2), k + "body_ids");
  EXPECT_EQ(yamlErrorKey("plane: xy\n", 2), k + "body_ids");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 4]\n", 2), k + "body_ids[2]");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, x]\n", 2), k + "body_ids[2]");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4.5, 3]\n", 2), k + "body_ids[1]");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, -3, 3]\n", 2), k + "body_ids[1]");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 5]\nmeasurement_noise: -0.1\n", 2),
            k + "measurement_noise");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 5]\nprocess_noise: -1\n", 2), k + "process_noise");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 5]\nprocess_noise: fast\n", 2), k + "process_noise");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 5]\nquaternion_tolerance: 0\n", 2),
            k + "quaternion_tolerance");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 5]\nplane: xz\n", 2), k + "plane");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 5]\nbase_pose: [0, 0]\n", 2), k + "base_pose");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 5]\nbase_pose: [0, .nan, 0]\n", 2),
            k + "base_pose[1]");
  EXPECT_EQ(yamlErrorKey("body_ids: [-1, 4, 5]\nnoise: 1\n", 2), k + "noise");
  // The message names the key once, with the problem.
  try {
    parseYaml("body_ids: [-1, 4, 5]\nmeasurement_noise: -0.1\n", 2);
    FAIL() << "accepted";
  } catch (const softarm::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "test.yaml: controller.estimator.measurement_noise: "
              "must be finite and > 0, got -0.1");
  }
}

TEST(MocapEstimatorConfig, LoadsTheSectionFromAFile) {
  const std::string path = softarm::testing::uniqueTempPath("estimator_config.yaml");
  std::ofstream(path) << "robot:\n  segments: 2\ncontroller:\n  rate: 1000\n  estimator:\n"
                         "    body_ids: [-1, 3, 4]\n    plane: yz\n";
  const EstimatorConfig c = softarm::loadEstimatorConfig(path, 2);
  EXPECT_EQ(c.body_ids, (std::vector<int32_t>{-1, 3, 4}));
  EXPECT_EQ(c.plane, RobotPlane::kYZ);
  try {
    softarm::loadEstimatorConfig(path, 3);
    FAIL() << "accepted";
  } catch (const softarm::ConfigError& e) {
    EXPECT_EQ(e.key(), "controller.estimator.body_ids");
  }
}

}  // namespace
