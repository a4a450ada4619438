// The composed Controller: configuration, tasks, safety (FAULT, safe action,
// recovery), zero allocation in tick(), and the curvature loop closed in
// process against a plant model whose parameters differ from the controller's.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "alloc_counter.hpp"
#include "test_util.hpp"
#include "softarm/controller.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/kinematics.hpp"

namespace {

using softarm::Controller;
using softarm::ControllerConfig;
using softarm::ControllerState;
using softarm::TaskMode;

const std::string kConfig = SOFTARM_SOURCE_DIR "/config/controller.yaml";
constexpr int64_t kPeriod = 1000;       // 1 kHz [us]
constexpr int kMocapEvery = 4;          // 250 Hz mocap

std::string readFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// The true arm: the nominal one with stiffness +20%, damping +30%, mass +10%
// (the mismatch the integral terms are there for), integrated in 0.1 ms steps under
// chamber pressures zero-order held over each period, seen by an ideal mocap rig
// (bodies 1..n at frames 1..n, base untracked) every kMocapEvery ticks.
struct MismatchedPlant {
  explicit MismatchedPlant(const ControllerConfig& c)
      : model(trueParameters(c.robot.model)), data(model), alpha(c.robot.actuator_gain) {
    const int n = model.n();
    q = Eigen::VectorXd::Zero(n);
    dq = Eigen::VectorXd::Zero(n);
    tau = Eigen::VectorXd::Zero(n);
    zero = Eigen::VectorXd::Zero(n);
    frame.bodies.resize(static_cast<size_t>(n));
  }

  static softarm::ModelParameters trueParameters(softarm::ModelParameters p) {
    p.stiffness *= 1.2;
    p.damping *= 1.3;
    p.masses *= 1.1;
    return p;
  }

  void apply(const Eigen::VectorXd& pressures) {
    for (int i = 0; i < model.n(); ++i) tau[i] = alpha[i] * (pressures[2 * i] - pressures[2 * i + 1]);
  }

  // Semi-implicit Euler, implicit in the damping and elastic terms: with the
  // masses at the chord midpoints B is nearly singular for the straight arm
  // (B^-1 D has eigenvalues near 8e5 /s), far too stiff for an explicit step.
  //   (B + h D + h^2 K) v+ = B v + h (tau - C(q, v) v - G - K q),  q+ = q + h v+
  void step(double h) {
    const Eigen::VectorXd& cg = softarm::biasProduct(model, data, q, dq, dq, zero);
    rhs = h * (tau - cg - model.stiffness().cwiseProduct(q));
    const Eigen::MatrixXd& B = softarm::inertiaMatrix(model, data, q);
    rhs += B * dq;
    lhs = B;
    lhs.diagonal() += h * model.damping() + h * h * model.stiffness();
    dq = lhs.llt().solve(rhs);
    q += h * dq;
  }

  const softarm::MocapFrame& mocap(int64_t utime) {
    const Eigen::MatrixX3d poses = softarm::forwardKinematics(model, data, q);
    frame.utime = utime;
    for (int i = 1; i <= model.n(); ++i) {
      softarm::MocapBody& b = frame.bodies[static_cast<size_t>(i - 1)];
      b.id = i;
      b.position = {poses(i, 0), poses(i, 1), 0.0};
      b.orientation = {std::cos(poses(i, 2) / 2), 0.0, 0.0, std::sin(poses(i, 2) / 2)};
      b.tracked = true;
    }
    return frame;
  }

  softarm::Model model;
  softarm::Data data;
  Eigen::VectorXd alpha, q, dq, tau, zero, rhs;
  Eigen::MatrixXd lhs;
  softarm::MocapFrame frame;
};

// Runs `ticks` periods from `t`; mocap stops at tick index `mocap_until` (or never).
struct Loop {
  explicit Loop(const ControllerConfig& c) : controller(c), plant(c) {}

  void run(int ticks, int64_t mocap_from = 0, int64_t mocap_until = INT64_MAX) {
    for (int k = 0; k < ticks; ++k, ++tick) {
      const int64_t now = tick * kPeriod;
      const bool frame_due = tick % kMocapEvery == 0 && now >= mocap_from && now < mocap_until;
      const softarm::MocapFrame* frame = frame_due ? &plant.mocap(now) : nullptr;
      const softarm::ValveCommand& cmd = controller.tick(now, frame, nullptr);
      plant.apply(cmd.pressures);
      for (int s = 0; s < 10; ++s) plant.step(1e-7 * kPeriod);  // 0.1 ms
    }
  }

  int64_t now() const { return tick * kPeriod; }

  Controller controller;
  MismatchedPlant plant;
  int64_t tick = 0;
};

softarm::Task constantCurvature(int n, double q, bool integral) {
  softarm::Task t;
  t.mode = TaskMode::kCurvature;
  t.reference = std::make_shared<softarm::CurvatureReference>(
      softarm::CurvatureReference::constant(Eigen::VectorXd::Constant(n, q)));
  t.use_integral = integral;
  return t;
}

TEST(ControllerConfig, ShippedConfigLoads) {
  const ControllerConfig c = softarm::loadControllerConfig(kConfig);
  EXPECT_EQ(c.robot.model.lengths.size(), 5);
  EXPECT_DOUBLE_EQ(c.rate, 1000.0);
  ASSERT_EQ(c.surfaces.size(), 2u);
  EXPECT_EQ(c.surfaces[0].name, "circle");  // contact.surface is the default
  EXPECT_EQ(c.estimator.body_ids.size(), 6u);
  EXPECT_DOUBLE_EQ(c.actuation.p_bias, 50.0);
  EXPECT_EQ(c.safety.action, softarm::SafeAction::kVent);
  Controller controller(c);
  EXPECT_EQ(controller.state(), ControllerState::kIdle);
}

std::string errorKeyOf(const std::string& text) {
  const std::string path = SOFTARM_SOURCE_DIR "/config/_controller_test_tmp.yaml";
  std::ofstream(path) << text;
  std::string key = "(accepted)";
  try {
    softarm::loadControllerConfig(path);
  } catch (const softarm::ConfigError& e) {
    key = e.key();
  }
  std::remove(path.c_str());
  return key;
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? text : text.replace(at, from.size(), to);
}

TEST(ControllerConfig, EveryErrorNamesItsKey) {
  const std::string ok = readFile(kConfig);
  EXPECT_EQ(errorKeyOf(ok), "(accepted)");
  EXPECT_EQ(errorKeyOf(replaced(ok, "  rate: 1000.0", "  rate: 1000.0\n  colour: red")),
            "controller.colour");
  EXPECT_EQ(errorKeyOf(replaced(ok, "  rate: 1000.0 ", "  # no rate ")), "controller.rate");
  EXPECT_EQ(errorKeyOf(replaced(ok, "body_ids: [-1, 1, 2, 3, 4, 5]", "body_ids: [-1, 1, 2]")),
            "controller.estimator.body_ids");
  EXPECT_EQ(errorKeyOf(replaced(ok, "omega_n: 62.83", "omega_n: 5000")),
            "controller.filter.omega_n[0]");
  EXPECT_EQ(errorKeyOf(replaced(ok, "action: vent", "action: explode")),
            "controller.safety.action");
  EXPECT_EQ(errorKeyOf(replaced(ok, "mocap_timeout: 0.05", "mocap_timeout: -1")),
            "controller.safety.mocap_timeout");
  EXPECT_EQ(errorKeyOf(replaced(ok, "p_max: 150.0", "p_max: -5")), "controller.actuation.p_max");
  EXPECT_EQ(errorKeyOf(replaced(ok, "surface: circle", "surface: nowhere")),
            "controller.contact.surface");
  EXPECT_EQ(errorKeyOf(replaced(ok, "robot_file: robot.yaml", "robot_file: missing.yaml")),
            "(file)");
}

TEST(ControllerClosedLoop, CurvatureIntegralRemovesMismatchOffset) {
  const ControllerConfig c = softarm::loadControllerConfig(kConfig);
  const int n = 5;
  const double target = 0.2;
  double error_without = 0.0, error_with = 0.0;
  for (bool integral : {false, true}) {
    Loop loop(c);
    loop.run(20);  // first frames: the estimator initialises
    ASSERT_EQ(loop.controller.submitTask(constantCurvature(n, target, integral), loop.now()),
              nullptr);
    loop.run(10000);
    EXPECT_EQ(loop.controller.state(), ControllerState::kTracking);
    const double err = (loop.plant.q.array() - target).abs().maxCoeff();
    (integral ? error_with : error_without) = err;
  }
  // Without the integral the stiffer plant settles short: τ = K q̄ against
  // 1.2 K q gives q = q̄ / 1.2, an offset of q̄ / 6.
  EXPECT_NEAR(error_without, target / 6.0, 0.2 * target / 6.0);
  EXPECT_LT(error_with, 0.05 * error_without);
}

TEST(ControllerSafety, StaleMocapFaultsVentsAndRecoversAutomatically) {
  ControllerConfig c = softarm::loadControllerConfig(kConfig);
  Loop loop(c);
  loop.run(20);
  ASSERT_EQ(loop.controller.submitTask(constantCurvature(5, 0.1, true), loop.now()), nullptr);
  const int64_t stop = loop.now() + 500 * kPeriod;
  loop.run(500 + 200, 0, stop);
  ASSERT_EQ(loop.controller.state(), ControllerState::kFault);
  EXPECT_STREQ(loop.controller.status().fault_reason, "stale mocap");
  // The fault came within mocap_timeout + one period of the last frame.
  const int64_t last_frame = loop.controller.estimator().lastFrameUtime();
  bool found = false;
  for (size_t i = 0; i < loop.controller.transitionsKept(); ++i) {
    const auto& t = loop.controller.transition(i);
    if (t.to == ControllerState::kFault) {
      found = true;
      // Received (ingested) at the tick of its stamp here: no frame for
      // mocap_timeout is stale, on the first tick at the timeout.
      EXPECT_EQ(t.utime - last_frame, static_cast<int64_t>(c.safety.mocap_timeout * 1e6));
    }
  }
  EXPECT_TRUE(found);
  EXPECT_EQ(loop.controller.command().mode, softarm::CommandMode::kVent);
  EXPECT_TRUE((loop.controller.command().pressures.array() == c.actuation.p_bias).all());
  // Tasks other than IDLE are refused while in FAULT.
  EXPECT_NE(loop.controller.submitTask(constantCurvature(5, 0.1, true), loop.now()), nullptr);
  // Fresh frames: automatic recovery to IDLE.
  loop.run(50, loop.now());
  EXPECT_EQ(loop.controller.state(), ControllerState::kIdle);
  EXPECT_EQ(loop.controller.command().mode, softarm::CommandMode::kIdle);
}

TEST(ControllerSafety, HoldActionAndExplicitResetPolicy) {
  ControllerConfig c = softarm::loadControllerConfig(kConfig);
  c.safety.action = softarm::SafeAction::kHold;
  c.safety.recovery = softarm::FaultRecovery::kOnReset;
  Loop loop(c);
  loop.run(20);
  ASSERT_EQ(loop.controller.submitTask(constantCurvature(5, 0.15, true), loop.now()), nullptr);
  const int64_t stop = loop.now() + 300 * kPeriod;
  loop.run(300, 0, stop);
  const Eigen::VectorXd last_control = loop.controller.command().pressures;
  loop.run(200, 0, stop);
  ASSERT_EQ(loop.controller.state(), ControllerState::kFault);
  EXPECT_EQ(loop.controller.command().mode, softarm::CommandMode::kHold);
  // HOLD: the last pressures commanded before the fault, unchanged since.
  const Eigen::VectorXd held = loop.controller.command().pressures;
  EXPECT_LT((held - last_control).cwiseAbs().maxCoeff(), 5.0);  // a few ms of motion apart
  loop.run(10, 0, stop);
  EXPECT_EQ(loop.controller.command().pressures, held);
  // A reset while mocap is still stale is refused.
  EXPECT_NE(loop.controller.resetFault(loop.now()), nullptr);
  // Fresh data alone does not recover with this policy ...
  loop.run(50, loop.now());
  EXPECT_EQ(loop.controller.state(), ControllerState::kFault);
  // ... the explicit reset does.
  EXPECT_EQ(loop.controller.resetFault(loop.now()), nullptr);
  loop.run(1, loop.now());
  EXPECT_EQ(loop.controller.state(), ControllerState::kIdle);
}

TEST(ControllerTasks, BadTasksAreRejectedAndTheModeStays) {
  const ControllerConfig c = softarm::loadControllerConfig(kConfig);
  Loop loop(c);
  loop.run(20);
  ASSERT_EQ(loop.controller.submitTask(constantCurvature(5, 0.1, true), loop.now()), nullptr);
  loop.run(10);
  softarm::Task p;
  p.mode = TaskMode::kPressure;
  p.pressures = Eigen::VectorXd::Constant(9, 50.0);
  EXPECT_NE(loop.controller.submitTask(p, loop.now()), nullptr);  // wrong size
  p.pressures = Eigen::VectorXd::Constant(10, 50.0);
  p.pressures[3] = std::nan("");
  EXPECT_NE(loop.controller.submitTask(p, loop.now()), nullptr);  // not finite
  p.pressures[3] = 151.0;
  EXPECT_NE(loop.controller.submitTask(p, loop.now()), nullptr);  // out of limits
  softarm::Task s;
  s.mode = TaskMode::kImpedance;
  s.surface = "nowhere";
  EXPECT_NE(loop.controller.submitTask(s, loop.now()), nullptr);
  s.surface = "";
  s.has_targets = true;
  s.x_approach = {2.0, 0.0};  // beyond the arm's 0.5 m reach
  s.x_target = {0.3, 0.16};
  EXPECT_NE(loop.controller.submitTask(s, loop.now()), nullptr);
  EXPECT_NE(loop.controller.submitTask(constantCurvature(5, 4.0, true), loop.now()), nullptr);
  softarm::Task wide;
  wide.mode = TaskMode::kCurvature;
  wide.reference = std::make_shared<softarm::CurvatureReference>(
      softarm::CurvatureReference::cosine(5, 1.0, 2.5, 3.0));  // reaches 3.5 rad
  EXPECT_NE(loop.controller.submitTask(wide, loop.now()), nullptr);
  EXPECT_EQ(loop.controller.state(), ControllerState::kTracking);
  const auto& counters = loop.controller.status().counters;
  EXPECT_EQ(counters[static_cast<size_t>(softarm::Counter::kTaskRejected)], 7u);
  EXPECT_EQ(counters[static_cast<size_t>(softarm::Counter::kTaskAccepted)], 1u);
  // A valid PRESSURE task passes its pressures through.
  p.pressures[3] = 80.0;
  EXPECT_EQ(loop.controller.submitTask(p, loop.now()), nullptr);
  loop.run(1);
  EXPECT_EQ(loop.controller.command().pressures, p.pressures);
  EXPECT_EQ(loop.controller.command().mode, softarm::CommandMode::kPressure);
}

TEST(ControllerTasks, MalformedInputsAreCountedByReason) {
  const ControllerConfig c = softarm::loadControllerConfig(kConfig);
  Loop loop(c);
  loop.run(20);
  softarm::MocapFrame bad = loop.plant.mocap(loop.now());
  bad.bodies[2].position.x() = std::nan("");
  loop.controller.tick(loop.now(), &bad, nullptr);
  bad = loop.plant.mocap(loop.now() - 20000);  // within mocap_timeout, older than the last frame
  loop.controller.tick(loop.now(), &bad, nullptr);
  softarm::ContactReading r;
  r.utime = loop.now();
  r.force = {std::nan(""), 0.0};
  loop.controller.tick(loop.now(), nullptr, &r);
  const auto& k = loop.controller.status().counters;
  EXPECT_EQ(k[static_cast<size_t>(softarm::Counter::kMocapNonFinite)], 1u);
  EXPECT_EQ(k[static_cast<size_t>(softarm::Counter::kMocapTimeBackwards)], 1u);
  EXPECT_EQ(k[static_cast<size_t>(softarm::Counter::kContactNonFinite)], 1u);
  EXPECT_EQ(k[static_cast<size_t>(softarm::Counter::kMocapAccepted)], 5u);
}

// SPEC 3 "Time": every stamp judged against the controller's clock; no stamp
// moves a watermark unless accepted; staleness from the receipt.
TEST(ControllerTime, StampsAreJudgedAgainstTheClockAndNeverLockAChannel) {
  const ControllerConfig c = softarm::loadControllerConfig(kConfig);
  ASSERT_DOUBLE_EQ(c.safety.max_clock_skew, 0.01);
  Loop loop(c);
  loop.run(20);
  ASSERT_EQ(loop.controller.submitTask(constantCurvature(5, 0.1, true), loop.now()), nullptr);
  loop.run(20);
  const auto& s = loop.controller.status();
  const auto count = [&](softarm::Counter k) { return s.counters[static_cast<size_t>(k)]; };
  const auto& mocap = s.inputs[static_cast<size_t>(softarm::Input::kMocap)];
  const uint64_t accepted = count(softarm::Counter::kMocapAccepted);

  // Far in the future: rejected, the watermark stays, the next good frame is taken.
  softarm::MocapFrame future = loop.plant.mocap(loop.now() + 1000000000000LL);
  EXPECT_FALSE(loop.controller.ingestMocap(future, loop.now()));
  EXPECT_EQ(count(softarm::Counter::kMocapFuture), 1u);
  EXPECT_STREQ(mocap.last_rejection,
               "mocap: frame stamped ahead of the controller's clock by more than max_clock_skew");
  EXPECT_EQ(mocap.last_rejection_utime, loop.now());
  softarm::MocapFrame good = loop.plant.mocap(loop.now());
  EXPECT_TRUE(loop.controller.ingestMocap(good, loop.now()));
  EXPECT_EQ(count(softarm::Counter::kMocapAccepted), accepted + 1);
  // Too old (beyond mocap_timeout), and not after the last accepted one.
  softarm::MocapFrame old = loop.plant.mocap(loop.now() - 60000);
  EXPECT_FALSE(loop.controller.ingestMocap(old, loop.now()));
  EXPECT_EQ(count(softarm::Counter::kMocapTooOld), 1u);
  softarm::MocapFrame same = loop.plant.mocap(loop.now());
  EXPECT_FALSE(loop.controller.ingestMocap(same, loop.now()));
  EXPECT_EQ(count(softarm::Counter::kMocapTimeBackwards), 1u);
  // Within the skew: accepted, its offset (receipt − stamp) negative.
  loop.tick += 1;
  softarm::MocapFrame early = loop.plant.mocap(loop.now() + 9000);
  EXPECT_TRUE(loop.controller.ingestMocap(early, loop.now()));
  EXPECT_NEAR(mocap.offset_last, -0.009, 1e-12);
  EXPECT_NEAR(mocap.offset_min, -0.009, 1e-12);

  // Stale from the receipt, not the stamp: the age is never negative and the
  // fault comes at the first tick past mocap_timeout after that receipt.
  const int64_t receipt = loop.now();
  int64_t faulted_at = -1;
  for (int k = 1; k < 100 && faulted_at < 0; ++k) {
    const int64_t now = receipt + k * kPeriod;
    loop.controller.tick(now, nullptr, nullptr);
    EXPECT_GE(s.mocap_age, 0.0);
    if (loop.controller.state() == ControllerState::kFault) faulted_at = now;
  }
  ASSERT_GT(faulted_at, 0);
  EXPECT_LE(faulted_at, receipt + static_cast<int64_t>(c.safety.mocap_timeout * 1e6) + kPeriod);
  EXPECT_STREQ(s.fault_reason, "stale mocap");
}

TEST(ControllerTime, ContactAndTaskStampsAreJudgedTheSameWay) {
  const ControllerConfig c = softarm::loadControllerConfig(kConfig);
  Loop loop(c);
  loop.run(20);
  const auto& s = loop.controller.status();
  const auto count = [&](softarm::Counter k) { return s.counters[static_cast<size_t>(k)]; };
  softarm::ContactReading r;
  r.force = {1.0, 0.0};
  r.utime = loop.now() + 1000000000;
  EXPECT_FALSE(loop.controller.ingestContact(r, loop.now()));
  r.utime = loop.now() - 200000;
  EXPECT_FALSE(loop.controller.ingestContact(r, loop.now()));
  r.utime = loop.now();
  EXPECT_TRUE(loop.controller.ingestContact(r, loop.now()));  // not locked out
  EXPECT_EQ(count(softarm::Counter::kContactFuture), 1u);
  EXPECT_EQ(count(softarm::Counter::kContactTooOld), 1u);
  EXPECT_EQ(count(softarm::Counter::kContactAccepted), 1u);

  softarm::Task hold;
  hold.mode = TaskMode::kHold;
  hold.utime = loop.now() + 1000000000;
  EXPECT_NE(loop.controller.submitTask(hold, loop.now()), nullptr);
  EXPECT_EQ(count(softarm::Counter::kTaskFuture), 1u);
  hold.utime = loop.now() - 2000000;
  EXPECT_NE(loop.controller.submitTask(hold, loop.now()), nullptr);
  EXPECT_EQ(count(softarm::Counter::kTaskTooOld), 1u);
  EXPECT_EQ(loop.controller.state(), ControllerState::kIdle);
  hold.utime = loop.now();
  EXPECT_EQ(loop.controller.submitTask(hold, loop.now()), nullptr);  // not locked out
  EXPECT_EQ(loop.controller.state(), ControllerState::kHolding);
  softarm::Task idle;
  idle.utime = loop.now() - 1;  // before the last accepted task
  EXPECT_NE(loop.controller.submitTask(idle, loop.now()), nullptr);
  EXPECT_EQ(count(softarm::Counter::kTaskTimeBackwards), 1u);
  const auto& task = s.inputs[static_cast<size_t>(softarm::Input::kTask)];
  EXPECT_STREQ(task.last_rejection, "task: stamped before the last accepted task");
  // The contact channel kept its own last rejection.
  EXPECT_STREQ(s.inputs[static_cast<size_t>(softarm::Input::kContact)].last_rejection,
               "contact: reading older than contact_timeout");
}

TEST(ControllerConfig, MaxClockSkewMustBeBelowHalfTheMocapTimeout) {
  std::string text = readFile(kConfig);
  const std::string key = "max_clock_skew: 0.01";
  ASSERT_NE(text.find(key), std::string::npos);
  text.replace(text.find(key), key.size(), "max_clock_skew: 0.03");
  const std::string robot = std::string(kConfig).substr(0, std::string(kConfig).rfind('/')) + "/robot.yaml";
  text.replace(text.find("robot_file: robot.yaml"), 22, "robot_file: " + robot);
  const std::string path = softarm::testing::uniqueTempPath("skew.yaml");
  std::ofstream(path) << text;
  EXPECT_EQ(softarm::testing::configErrorKey([&] { softarm::loadControllerConfig(path); }),
            "controller.safety.max_clock_skew");
}

TEST(ControllerTick, AllocatesNothingAfterStartUp) {
  const ControllerConfig c = softarm::loadControllerConfig(kConfig);
  Loop loop(c);
  loop.run(20);
  softarm::ContactReading contact;
  auto ticks = [&](int count) {
    softarm::testing::AllocationCounter counter;
    for (int k = 0; k < count; ++k, ++loop.tick) {
      const int64_t now = loop.now();
      contact.utime = now;
      const softarm::MocapFrame* frame = loop.tick % kMocapEvery == 0 ? &loop.plant.frame : nullptr;
      if (frame) loop.plant.frame.utime = now;  // the same pose again, newer stamp
      loop.controller.tick(now, frame, &contact);
    }
    return counter.allocations();
  };
  ASSERT_EQ(loop.controller.submitTask(constantCurvature(5, 0.1, true), loop.now()), nullptr);
  ticks(5);  // warm-up
  EXPECT_EQ(ticks(400), 0u) << "curvature";
  softarm::Task imp;
  imp.mode = TaskMode::kImpedance;
  ASSERT_EQ(loop.controller.submitTask(imp, loop.now()), nullptr);
  ticks(5);
  EXPECT_EQ(ticks(400), 0u) << "impedance";
  // FAULT: stop mocap (safe action every tick).
  softarm::testing::AllocationCounter counter;
  for (int k = 0; k < 200; ++k, ++loop.tick) loop.controller.tick(loop.now(), nullptr, nullptr);
  EXPECT_EQ(loop.controller.state(), ControllerState::kFault);
  EXPECT_EQ(counter.allocations(), 0u) << "fault";
}

}  // namespace

namespace {

// Without frames the estimate is predicted no further than mocap_timeout past
// the last one: a constant-acceleration extrapolation diverges (an IDLE arm's
// status read ~100 rad after 10 s without mocap).
TEST(ControllerEstimate, HeldAtTheMocapTimeoutWithoutFrames) {
  const ControllerConfig c = softarm::loadControllerConfig(kConfig);
  Loop loop(c);
  ASSERT_EQ(loop.controller.submitTask(constantCurvature(5, 0.2, false), loop.now()), nullptr);
  loop.run(300);  // bending: velocity and acceleration in the filters
  ASSERT_EQ(loop.controller.submitTask(softarm::Task{}, loop.now()), nullptr);  // IDLE: no mocap needed
  const int64_t last_frame = loop.now();
  loop.run(1, 0, last_frame);  // no more frames from here on
  const int64_t timeout = std::llround(c.safety.mocap_timeout * 1e6);
  loop.run(static_cast<int>(2 * timeout / kPeriod), 0, last_frame);
  const Eigen::VectorXd held = loop.controller.status().q;
  loop.run(10000, 0, last_frame);  // ten more seconds without mocap
  EXPECT_EQ(loop.controller.status().q, held);
  EXPECT_TRUE(held.allFinite());
  EXPECT_LT(held.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_EQ(loop.controller.state(), softarm::ControllerState::kIdle);
}

}  // namespace
