// Plant simulator speed (SPEC 9): simulated seconds per wall second, n = 5,
// offline, valve commands updated at 1 kHz, the tip pressing on and leaving a
// wall (contact events with CVODE root finding), mocap at 250 Hz and the force
// sensor at 1 kHz emulated. Counter `sim_s_per_wall_s` is the figure (target >= 100).
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

#include "softarm/plant/offline_run.hpp"
#include "softarm/plant/plant.hpp"
#include "softarm/plant/plant_config.hpp"
#include "softarm/plant/pressure_schedule.hpp"

namespace {

// config/plant.yaml's arm and plant settings, with a straight wall at y = 0.1 m
// above the arm (outward side -y) so the bending arm hits it every cycle.
std::string benchConfig(const std::string& rtol, const std::string& points,
                        const std::string& atol, const std::string& linear_solver = "schur") {
  return R"(
robot:
  segments: 5
  lengths: 0.1
  masses: 0.055
  stiffness: 0.48
  damping: 0.039
  actuator_gain: 0.0036
surfaces:
  - name: wall
    type: line
    a: [1.0, 0.1]
    b: [0.0, 0.1]
plant:
  period: 0.001
  seed: 3
  integrator: {rtol: )" + rtol + R"(, atol: )" + atol + R"(, linear_solver: )" + linear_solver + R"(}
  valves: {time_constant: 0.02, p_min: 0.0, p_max: 150.0}
  friction: {viscous: 0.02, coulomb: 0.005}
  contact: {points: )" + points + R"(, stiffness: 2000.0, damping: 5.0, friction: 0.2}
  mocap: {rate: 250.0, latency: 0.004, dropout: 0.01, occlusion: 0.002}
  contact_sensor: {rate: 1000.0, noise: 0.01}
)";
}

// 1 kHz commands: a differential pressure 20 +- 15 kPa at 0.5 Hz on every
// segment, so the tip presses into the wall and leaves it once per cycle.
softarm::plant::PressureSchedule commands(double duration, int n) {
  const int rows = static_cast<int>(std::lround(duration * 1000.0));
  Eigen::MatrixXd table(rows, 1 + 2 * n);
  for (int r = 0; r < rows; ++r) {
    const double t = r * 1e-3;
    const double dp = 20.0 + 15.0 * std::sin(2.0 * M_PI * 0.5 * t);
    table(r, 0) = t;
    for (int i = 0; i < n; ++i) {
      table(r, 1 + 2 * i) = 50.0 + 0.5 * dp;
      table(r, 2 + 2 * i) = 50.0 - 0.5 * dp;
    }
  }
  return softarm::plant::pressureScheduleFromTable(table, n, "bench");
}

// Discards the outputs (they are produced; writing them is not the plant's cost).
class CountingSink : public softarm::plant::OfflineSink {
 public:
  void command(int64_t, int64_t, const Eigen::VectorXd&) override { ++messages; }
  void mocap(const softarm::plant::MocapSample&) override { ++messages; }
  void contact(const softarm::plant::ContactSample&) override { ++messages; }
  void event(const softarm::plant::ContactEvent&) override { ++events; }
  void state(int64_t, const softarm::plant::PlantTruth& t) override {
    ++messages;
    benchmark::DoNotOptimize(t.q.data());
  }
  long messages = 0, events = 0;
};

void runPlant(benchmark::State& st, const std::string& rtol, const std::string& points,
              const std::string& atol, const std::string& linear_solver = "schur") {
  const double duration = 4.0;  // two cycles of the command
  const softarm::plant::PlantConfig config = softarm::plant::parsePlantConfigText(
      benchConfig(rtol, points, atol, linear_solver), "bench");
  const softarm::plant::PressureSchedule schedule = commands(duration, config.n());
  long events = 0, steps = 0, rhs = 0, jac = 0, fails = 0, setups = 0;
  for (auto _ : st) {
    softarm::plant::Plant plant(config);
    CountingSink sink;
    softarm::plant::runOffline(plant, schedule, std::llround(duration * 1e9), sink);
    events += sink.events;
    steps += plant.stats().steps;
    rhs += plant.stats().rhs_evaluations;
    jac += plant.stats().jacobian_evaluations;
    fails += plant.stats().error_test_failures;
    setups += plant.stats().linear_setups;
  }
  const double iterations = static_cast<double>(st.iterations());
  // Rate counter: simulated seconds per second of the loop's time.
  st.counters["sim_s_per_wall_s"] = benchmark::Counter(duration * iterations, benchmark::Counter::kIsRate);
  st.counters["contact_events"] = static_cast<double>(events) / iterations;
  st.counters["cvode_steps_per_ms"] = static_cast<double>(steps) / iterations / (duration * 1000.0);
  st.counters["rhs_per_ms"] = static_cast<double>(rhs) / iterations / (duration * 1000.0);
  st.counters["jac_per_ms"] = static_cast<double>(jac) / iterations / (duration * 1000.0);
  st.counters["err_fails_per_ms"] = static_cast<double>(fails) / iterations / (duration * 1000.0);
  st.counters["lu_per_ms"] = static_cast<double>(setups) / iterations / (duration * 1000.0);
}

// config/plant.yaml's tolerances (rtol 1e-6, atol 1e-5): the headline figure.
void BM_PlantOffline(benchmark::State& st) { runPlant(st, "1.0e-6", "tip", "1.0e-5"); }
// The same with SUNDIALS' dense LU on the whole 2n x 2n Newton matrix: the
// same-run reference for the Schur-complement solver.
void BM_PlantOffline_DenseLu(benchmark::State& st) { runPlant(st, "1.0e-6", "tip", "1.0e-5", "dense"); }
// Contact at every segment tip (5 contact pairs with root functions).
void BM_PlantOffline_AllTips(benchmark::State& st) { runPlant(st, "1.0e-6", "all_tips", "1.0e-5"); }
// Cost against accuracy: rtol x atol. The valve command changes every 1 ms put
// a kink in dtau/dt each period; how finely CVODE resolves it sets the steps.
void BM_PlantOffline_Tolerances(benchmark::State& st) {
  const char* rtol[] = {"1.0e-8", "1.0e-6", "1.0e-5", "1.0e-4"};
  const char* atol[] = {"1.0e-8", "1.0e-6", "1.0e-5"};
  runPlant(st, rtol[st.range(0)], "tip", atol[st.range(1)]);
}

}  // namespace

BENCHMARK(BM_PlantOffline)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PlantOffline_DenseLu)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PlantOffline_AllTips)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PlantOffline_Tolerances)
    ->ArgNames({"rtol", "atol"})
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

namespace {
// One evaluation of the plant's right-hand side (friction on, tip pressing).
void BM_PlantDerivatives(benchmark::State& st) {
  const softarm::plant::PlantConfig config =
      softarm::plant::parsePlantConfigText(benchConfig("1.0e-6", "tip", "1.0e-6"), "bench");
  softarm::plant::PlantDynamics dynamics(config);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(2 * config.n()), ydot(2 * config.n());
  y.head(config.n()).setConstant(0.3);
  y.tail(config.n()).setConstant(0.1);
  dynamics.initializeModes(y.data());
  for (auto _ : st) {
    dynamics.derivatives(0.01, y.data(), ydot.data());
    benchmark::DoNotOptimize(ydot.data());
  }
}
void BM_PlantRootFunctions(benchmark::State& st) {
  const softarm::plant::PlantConfig config =
      softarm::plant::parsePlantConfigText(benchConfig("1.0e-6", "tip", "1.0e-6"), "bench");
  softarm::plant::PlantDynamics dynamics(config);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(2 * config.n()), g(dynamics.numRootFunctions());
  y.head(config.n()).setConstant(0.3);
  for (auto _ : st) {
    dynamics.rootFunctions(y.data(), g.data());
    benchmark::DoNotOptimize(g.data());
  }
}
}  // namespace
BENCHMARK(BM_PlantDerivatives);
BENCHMARK(BM_PlantRootFunctions);
