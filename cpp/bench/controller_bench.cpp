// One control tick (estimator + dynamics terms + law + filter + mapping) for
// both laws, n = 1..128 (issue: control core, item 9). A mocap frame arrives
// every 4th tick, as at 250 Hz mocap under a 1 kHz loop.
#include <benchmark/benchmark.h>

#include <cmath>

#include "softarm/controller.hpp"
#include "softarm/kinematics.hpp"

#ifndef SOFTARM_SOURCE_DIR
#define SOFTARM_SOURCE_DIR "."
#endif

namespace {

// The shipped config, resized to n segments of the nominal arm.
softarm::ControllerConfig configFor(int n) {
  softarm::ControllerConfig c =
      softarm::loadControllerConfig(SOFTARM_SOURCE_DIR "/config/controller.yaml");
  auto resize = [n](Eigen::VectorXd& v) {
    const double value = v[0];
    v = Eigen::VectorXd::Constant(n, value);
  };
  // Keep the total length at 0.5 m so the surface targets stay reachable.
  c.robot.model.lengths = Eigen::VectorXd::Constant(n, 0.5 / n);
  resize(c.robot.model.masses);
  resize(c.robot.model.stiffness);
  resize(c.robot.model.damping);
  resize(c.robot.model.inertias);
  resize(c.robot.actuator_gain);
  resize(c.curvature.integral_gain);
  resize(c.curvature.integral_limit);
  resize(c.filter.omega_n);
  resize(c.filter.zeta);
  c.actuation.alpha = c.robot.actuator_gain;
  if (c.impedance.posture.size() > 0) resize(c.impedance.posture);
  c.estimator.body_ids.assign(1, -1);
  for (int i = 1; i <= n; ++i) c.estimator.body_ids.push_back(i);
  return c;
}

struct Bench {
  explicit Bench(int n) : controller(configFor(n)), model(controller.model()), data(model) {
    q = Eigen::VectorXd::Constant(n, 0.3 / n);
    frame.bodies.resize(static_cast<size_t>(n));
    poses = softarm::forwardKinematics(model, data, q);
    for (int i = 1; i <= n; ++i) {
      auto& b = frame.bodies[static_cast<size_t>(i - 1)];
      b.id = i;
      b.position = {poses(i, 0), poses(i, 1), 0.0};
      b.orientation = {std::cos(poses(i, 2) / 2), 0, 0, std::sin(poses(i, 2) / 2)};
    }
    for (int k = 0; k < 8; ++k) step();  // initialise the estimator
  }
  void step() {
    now += 1000;
    contact.utime = now;
    const bool due = (now / 1000) % 4 == 0;
    if (due) frame.utime = now;
    benchmark::DoNotOptimize(controller.tick(now, due ? &frame : nullptr, &contact).pressures.data());
  }
  softarm::Controller controller;
  softarm::Model model;
  softarm::Data data;
  Eigen::VectorXd q;
  Eigen::MatrixX3d poses;
  softarm::MocapFrame frame;
  softarm::ContactReading contact;
  int64_t now = 0;
};

void BM_Tick_Curvature(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  Bench b(n);
  softarm::Task task;
  task.mode = softarm::TaskMode::kCurvature;
  task.reference = std::make_shared<softarm::CurvatureReference>(softarm::CurvatureReference::cosine(n));
  if (b.controller.submitTask(task, b.now)) st.SkipWithError("task rejected");
  for (auto _ : st) b.step();
  if (b.controller.state() != softarm::ControllerState::kTracking) st.SkipWithError("not tracking");
  st.SetComplexityN(n);
}

void BM_Tick_Impedance(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  Bench b(n);
  softarm::Task task;
  task.mode = softarm::TaskMode::kImpedance;
  if (b.controller.submitTask(task, b.now)) st.SkipWithError("task rejected");
  for (auto _ : st) b.step();
  if (b.controller.state() == softarm::ControllerState::kFault) st.SkipWithError("fault");
  st.SetComplexityN(n);
}

void sizes(benchmark::internal::Benchmark* b) {
  for (int n : {1, 2, 5, 8, 16, 32, 64, 128}) b->Arg(n);
}

}  // namespace

BENCHMARK(BM_Tick_Curvature)->Apply(sizes)->Complexity(benchmark::oN);
BENCHMARK(BM_Tick_Impedance)->Apply(sizes)->Complexity(benchmark::oN);
