// The Controller watching the valve bridge (controller.valves, SPEC 11): its
// states judged like every input, a stale bridge and a chamber away from its
// setpoint for longer than tolerance_time are FAULTs with their reason (the
// integrators frozen, the safe action commanded), shorter deviations and NaN
// actuals (not read) are not; with the monitor off nothing of it happens.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "alloc_counter.hpp"
#include "softarm/controller.hpp"
#include "softarm/kinematics.hpp"
#include "test_util.hpp"

namespace {

using softarm::Controller;
using softarm::ControllerConfig;
using softarm::ControllerState;
using softarm::Counter;
using softarm::TaskMode;

const std::string kConfig = SOFTARM_SOURCE_DIR "/config/controller.yaml";
constexpr int64_t kPeriod = 1000;  // 1 kHz [us]
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

ControllerConfig monitored() {
  ControllerConfig c = softarm::loadControllerConfig(kConfig);
  c.valves.monitor = true;  // timeout 0.1 s, tolerance 20 kPa, tolerance_time 0.3 s (defaults)
  return c;
}

uint64_t counter(const Controller& c, Counter k) { return c.status().counters[static_cast<size_t>(k)]; }

// A controller at 1 kHz with a bridge publishing every `bridge_every` ticks,
// stamped at the tick (the daemon receives it within the period), and a
// straight arm seen by mocap every 4 ticks (fresh mocap is part of a fault's
// clearing).
struct Bench {
  explicit Bench(const ControllerConfig& config) : controller(config) {
    const int n = controller.model().n();
    setpoints = Eigen::VectorXd::Constant(2 * n, 80.0);
    actual = setpoints;
    softarm::Data data(controller.model());
    const Eigen::MatrixX3d poses = softarm::forwardKinematics(controller.model(), data, Eigen::VectorXd::Zero(n));
    for (int i = 1; i <= n; ++i) {
      softarm::MocapBody body;
      body.id = i;
      body.position = Eigen::Vector3d(poses(i, 0), poses(i, 1), 0.0);
      body.orientation = Eigen::Vector4d(std::cos(poses(i, 2) / 2), 0.0, 0.0, std::sin(poses(i, 2) / 2));
      frame.bodies.push_back(body);
    }
  }

  // One tick; a valve state first when due (and `publishing`).
  void tick() {
    if (publishing && tick_index % bridge_every == 0) {
      controller.ingestValveState(setpoints, actual, now(), now());
    }
    const softarm::MocapFrame* mocap = nullptr;
    if (tick_index % 4 == 0) {
      frame.utime = now();
      mocap = &frame;
    }
    controller.tick(now(), mocap, nullptr);
    ++tick_index;
  }
  void run(int ticks) {
    for (int k = 0; k < ticks; ++k) tick();
  }
  int64_t now() const { return tick_index * kPeriod; }
  const char* pressureTask() {
    softarm::Task t;
    t.mode = TaskMode::kPressure;
    t.pressures = Eigen::VectorXd::Constant(setpoints.size(), 80.0);
    return controller.submitTask(t, now());
  }

  Controller controller;
  Eigen::VectorXd setpoints, actual;
  int64_t tick_index = 0;
  int bridge_every = 10;  // 100 Hz
  bool publishing = true;
  softarm::MocapFrame frame;
};

int64_t faultTime(const Controller& c) {
  for (size_t i = 0; i < c.transitionsKept(); ++i) {
    if (c.transition(i).to == ControllerState::kFault) return c.transition(i).utime;
  }
  return -1;
}

std::string errorKeyOf(const std::string& valves_section) {
  std::stringstream text;
  text << std::ifstream(kConfig).rdbuf();
  std::string s = text.str();
  const std::string robot = SOFTARM_SOURCE_DIR "/config/robot.yaml";
  s.replace(s.find("robot_file: robot.yaml"), 22, "robot_file: " + robot);
  // The shipped file ends with its controller.valves section: replace it.
  const auto at = s.find("\n  valves:");
  EXPECT_NE(at, std::string::npos);
  s = s.substr(0, at + 1) + valves_section;
  const std::string path = ::testing::TempDir() + "/valves.yaml";
  std::ofstream(path) << s;
  return softarm::testing::configErrorKey([&] { softarm::loadControllerConfig(path); });
}

TEST(ControllerValvesConfig, DefaultsAndErrorsNameTheirKey) {
  const ControllerConfig c = softarm::loadControllerConfig(kConfig);
  EXPECT_FALSE(c.valves.monitor);
  EXPECT_DOUBLE_EQ(c.valves.timeout, 0.1);
  EXPECT_DOUBLE_EQ(c.valves.tolerance, 20.0);
  EXPECT_DOUBLE_EQ(c.valves.tolerance_time, 0.3);
  const std::string head = "  valves:\n";
  EXPECT_EQ(errorKeyOf(head + "    monitor: true\n    timeout: 0.2\n"), "(accepted)");
  EXPECT_EQ(errorKeyOf(head + "    colour: red\n"), "controller.valves.colour");
  EXPECT_EQ(errorKeyOf(head + "    monitor: maybe\n"), "controller.valves.monitor");
  EXPECT_EQ(errorKeyOf(head + "    timeout: -1\n"), "controller.valves.timeout");
  // Twice max_clock_skew (0.01 s) or less: one early stamp could starve the channel.
  EXPECT_EQ(errorKeyOf(head + "    timeout: 0.02\n"), "controller.valves.timeout");
  EXPECT_EQ(errorKeyOf(head + "    tolerance: 0\n"), "controller.valves.tolerance");
  EXPECT_EQ(errorKeyOf(head + "    tolerance_time: x\n"), "controller.valves.tolerance_time");
}

TEST(ControllerValves, MonitorOffIgnoresValveStates) {
  Bench b(softarm::loadControllerConfig(kConfig));
  b.actual[3] = 0.0;  // a burst chamber, all along
  EXPECT_EQ(b.pressureTask(), nullptr);  // no bridge needed
  b.run(1000);
  EXPECT_EQ(b.controller.state(), ControllerState::kPressure);
  EXPECT_FALSE(b.controller.ingestValveState(b.setpoints, b.actual, b.now(), b.now()));
  EXPECT_EQ(counter(b.controller, Counter::kValvesAccepted), 0u);
  EXPECT_EQ(b.controller.status().inputs[static_cast<size_t>(softarm::Input::kValves)].accepted, 0u);
}

TEST(ControllerValves, DrivingTasksWaitForTheBridge) {
  Bench b(monitored());
  b.publishing = false;
  b.run(5);
  const char* refused = b.pressureTask();
  ASSERT_NE(refused, nullptr);
  EXPECT_NE(std::string(refused).find("no valve state"), std::string::npos) << refused;
  softarm::Task curvature;
  curvature.mode = TaskMode::kCurvature;
  curvature.reference = std::make_shared<softarm::CurvatureReference>(
      softarm::CurvatureReference::constant(Eigen::VectorXd::Constant(5, 0.1)));
  EXPECT_NE(b.controller.submitTask(curvature, b.now()), nullptr);
  softarm::Task hold;
  hold.mode = TaskMode::kHold;
  EXPECT_EQ(b.controller.submitTask(hold, b.now()), nullptr);  // holds, drives nothing new
  EXPECT_EQ(b.controller.state(), ControllerState::kHolding);
  // States whose actuals were all not read do not vouch for the valves either.
  b.actual.setConstant(kNaN);
  b.publishing = true;
  b.run(20);
  EXPECT_NE(b.pressureTask(), nullptr);
  b.actual = b.setpoints;
  b.run(20);
  EXPECT_EQ(b.pressureTask(), nullptr);
  EXPECT_EQ(b.controller.state(), ControllerState::kPressure);
}

TEST(ControllerValves, SilentBridgeFaultsAtTheTimeoutFromItsLastReceipt) {
  Bench b(monitored());
  b.run(20);
  ASSERT_EQ(b.pressureTask(), nullptr);
  b.run(500);
  ASSERT_EQ(b.controller.state(), ControllerState::kPressure);
  // The last state is ingested at the next tick divisible by bridge_every.
  while (b.tick_index % b.bridge_every != 0) b.tick();
  const int64_t last = b.now();
  b.tick();  // takes the last state
  b.publishing = false;
  b.run(150);
  ASSERT_EQ(b.controller.state(), ControllerState::kFault);
  const std::string reason = b.controller.status().fault_reason;
  EXPECT_EQ(reason.rfind("valve bridge stale", 0), 0u) << reason;
  EXPECT_NE(reason.find("0.100 s"), std::string::npos) << reason;
  // No state for timeout is stale: the first tick at last receipt + 100 ms.
  EXPECT_EQ(faultTime(b.controller) - last, 100 * kPeriod);
  EXPECT_EQ(counter(b.controller, Counter::kValvesStaleFaults), 1u);
  EXPECT_EQ(b.controller.command().mode, softarm::CommandMode::kVent);
  // The bridge back: the fault clears (automatic recovery) to IDLE.
  b.publishing = true;
  b.run(20);
  EXPECT_EQ(b.controller.state(), ControllerState::kIdle);
}

TEST(ControllerValves, BridgeReadingNothingBackIsStale) {
  Bench b(monitored());
  b.run(20);
  ASSERT_EQ(b.pressureTask(), nullptr);
  while (b.tick_index % b.bridge_every != 0) b.tick();
  b.tick();                    // the last state with a read-back
  b.actual.setConstant(kNaN);  // the bridge lost its terminal: states, but no read-back
  b.run(99);
  EXPECT_EQ(b.controller.state(), ControllerState::kPressure);
  b.run(20);
  ASSERT_EQ(b.controller.state(), ControllerState::kFault);
  EXPECT_EQ(std::string(b.controller.status().fault_reason).rfind("valve bridge stale", 0), 0u);
}

TEST(ControllerValves, DeviationLongerThanToleranceTimeFaultsNamingTheChamber) {
  Bench b(monitored());
  b.run(20);
  ASSERT_EQ(b.pressureTask(), nullptr);
  while (b.tick_index % b.bridge_every != 0) b.tick();
  const int64_t start = b.now();
  b.actual[3] = 12.0;  // chamber 3 = segment 2, b side
  b.run(300);          // deviating states at 0 .. 0.29 s: not yet
  EXPECT_EQ(b.controller.state(), ControllerState::kPressure);
  b.run(10);  // 0.30 s: not longer than tolerance_time yet
  EXPECT_EQ(b.controller.state(), ControllerState::kPressure);
  b.run(10);  // 0.31 s
  ASSERT_EQ(b.controller.state(), ControllerState::kFault);
  EXPECT_STREQ(b.controller.status().fault_reason,
               "chamber 3 (segment 2 b): actual 12.0 kPa vs setpoint 80.0 kPa for 0.31 s: leak, burst "
               "or lost supply");
  EXPECT_EQ(faultTime(b.controller) - start, 310 * kPeriod);
  EXPECT_EQ(counter(b.controller, Counter::kValvesDeviationFaults), 1u);
  EXPECT_EQ(counter(b.controller, Counter::kFaults), 1u);
  EXPECT_EQ(b.controller.command().mode, softarm::CommandMode::kVent);
  // While it deviates, a reset is refused and names the cause.
  const char* refused = b.controller.resetFault(b.now());
  ASSERT_NE(refused, nullptr);
  EXPECT_NE(std::string(refused).find("away from its setpoint"), std::string::npos);
  b.run(100);
  EXPECT_EQ(b.controller.state(), ControllerState::kFault);
  b.actual[3] = 75.0;  // within tolerance again: automatic recovery
  b.run(20);
  EXPECT_EQ(b.controller.state(), ControllerState::kIdle);
}

TEST(ControllerValves, ShorterDeviationsAndNaNActualsAreNoFault) {
  Bench b(monitored());
  b.run(20);
  ASSERT_EQ(b.pressureTask(), nullptr);
  while (b.tick_index % b.bridge_every != 0) b.tick();
  for (int rep = 0; rep < 3; ++rep) {  // 0.30 s away, then back: the timer starts again
    b.actual[0] = 50.0;
    b.run(301);
    b.actual[0] = 79.0;
    b.run(10);
  }
  EXPECT_EQ(b.controller.state(), ControllerState::kPressure);
  // Exactly at the tolerance is within.
  b.actual[1] = 60.0;
  b.run(1000);
  EXPECT_EQ(b.controller.state(), ControllerState::kPressure);
  b.actual[1] = 80.0;
  // A chamber never read back (NaN) for seconds: skipped, not a deviation.
  b.actual[5] = kNaN;
  b.run(2000);
  EXPECT_EQ(b.controller.state(), ControllerState::kPressure);
  EXPECT_EQ(b.controller.status().valve_deviation_time[5], 0.0);
  // NaN reads inside a deviation neither end it nor count as one: 0.2 s away,
  // 0.2 s not read, 0.1 s away again -> 0.5 s by the stamps.
  b.actual[5] = 80.0;
  b.run(10);
  b.actual[7] = 0.0;
  b.run(200);
  b.actual[7] = kNaN;
  b.run(200);
  EXPECT_EQ(b.controller.state(), ControllerState::kPressure);  // last deviating read at 0.19 s
  b.actual[7] = 0.0;
  b.run(20);
  ASSERT_EQ(b.controller.state(), ControllerState::kFault);
  EXPECT_NE(std::string(b.controller.status().fault_reason).find("chamber 7 (segment 4 b)"),
            std::string::npos);
}

TEST(ControllerValves, CurvatureFaultFreezesTheIntegrators) {
  Bench b(monitored());
  const auto run = [&](int ticks) { b.run(ticks); };
  run(40);
  softarm::Task curvature;
  curvature.mode = TaskMode::kCurvature;
  curvature.reference = std::make_shared<softarm::CurvatureReference>(
      softarm::CurvatureReference::constant(Eigen::VectorXd::Constant(5, 0.1)));
  ASSERT_EQ(b.controller.submitTask(curvature, b.now()), nullptr);
  b.actual[2] = 5.0;  // the arm never bends (no plant): the integral grows meanwhile
  run(200);
  EXPECT_EQ(b.controller.state(), ControllerState::kTracking);
  run(200);
  ASSERT_EQ(b.controller.state(), ControllerState::kFault);
  EXPECT_NE(std::string(b.controller.status().fault_reason).find("chamber 2 (segment 2 a): actual 5.0 kPa"),
            std::string::npos);
  const Eigen::VectorXd frozen = b.controller.status().integral_q;
  EXPECT_GT(frozen.cwiseAbs().maxCoeff(), 0.0);
  run(300);
  EXPECT_EQ(b.controller.status().integral_q, frozen);
  EXPECT_EQ(b.controller.command().mode, softarm::CommandMode::kVent);
}

TEST(ControllerValves, StatesAreJudgedLikeEveryInput) {
  Bench b(monitored());
  b.run(100);
  const int64_t now = b.now();
  const auto rejected_by = [&](Counter k, const Eigen::VectorXd& sp, const Eigen::VectorXd& act, int64_t stamp) {
    const uint64_t before = counter(b.controller, k);
    const bool accepted = b.controller.ingestValveState(sp, act, stamp, now);
    return !accepted && counter(b.controller, k) == before + 1;
  };
  EXPECT_TRUE(rejected_by(Counter::kValvesFuture, b.setpoints, b.actual, now + 20000));
  EXPECT_TRUE(rejected_by(Counter::kValvesTooOld, b.setpoints, b.actual, now - 150000));
  EXPECT_TRUE(rejected_by(Counter::kValvesTimeBackwards, b.setpoints, b.actual, now - 20000));
  EXPECT_TRUE(rejected_by(Counter::kValvesTimeBackwards, b.setpoints, b.actual, now - 10000));  // = the last
  EXPECT_TRUE(rejected_by(Counter::kValvesWrongSize, b.setpoints.head(8), b.actual.head(8), now));
  Eigen::VectorXd bad = b.setpoints;
  bad[4] = kNaN;
  EXPECT_TRUE(rejected_by(Counter::kValvesNonFinite, bad, b.actual, now));
  bad = b.actual;
  bad[4] = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(rejected_by(Counter::kValvesNonFinite, b.setpoints, bad, now));
  EXPECT_TRUE(b.controller.ingestValveState(b.setpoints, b.actual, now, now));
  const softarm::InputReport& r = b.controller.status().inputs[static_cast<size_t>(softarm::Input::kValves)];
  EXPECT_EQ(r.rejected, 7u);
  EXPECT_EQ(r.accepted, counter(b.controller, Counter::kValvesAccepted));
  EXPECT_STREQ(r.last_rejection, "valves: non-finite setpoint or actual pressure");
  EXPECT_STREQ(softarm::toString(softarm::Input::kValves), "valves");
}

TEST(ControllerValves, WatchingAllocatesNothing) {
  Bench b(monitored());
  b.run(20);
  ASSERT_EQ(b.pressureTask(), nullptr);
  b.run(20);
  softarm::testing::AllocationCounter counter;
  b.actual[3] = 0.0;
  b.run(1000);  // states, a deviation, the fault, the safe action
  EXPECT_EQ(b.controller.state(), ControllerState::kFault);
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace
