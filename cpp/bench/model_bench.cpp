// Model terms and O(n) products, n = 1..100 (issue: foundation benchmark);
// forward dynamics (dense and articulated body) and inverse dynamics over
// n = 1..128 with the small sizes dense, for the fits and the crossover (issue 15).
#include <benchmark/benchmark.h>

#include "bench_arm.hpp"
#include "softarm/articulated_body.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/kinematics.hpp"

namespace {

// The benchmark arm and a state drawn for it (bench_arm.hpp, shared with the
// Pinocchio reference), with the model and its workspace.
struct State : softarm::bench::BenchState {
  explicit State(int n) : BenchState(n), model(softarm::bench::nominalArm(n)), data(model) {}
  softarm::Model model;
  softarm::Data data;
};

void BM_AllTerms_BCGJ(benchmark::State& st) {
  State s(static_cast<int>(st.range(0)));
  for (auto _ : st) {
    softarm::computeAllTerms(s.model, s.data, s.q, s.dq);
    benchmark::DoNotOptimize(s.data.B.data());
    benchmark::DoNotOptimize(s.data.C.data());
  }
  st.SetComplexityN(st.range(0));
}

void BM_Inertia(benchmark::State& st) {
  State s(static_cast<int>(st.range(0)));
  for (auto _ : st) benchmark::DoNotOptimize(softarm::inertiaMatrix(s.model, s.data, s.q).data());
  st.SetComplexityN(st.range(0));
}

void BM_Coriolis(benchmark::State& st) {
  State s(static_cast<int>(st.range(0)));
  for (auto _ : st)
    benchmark::DoNotOptimize(softarm::coriolisMatrix(s.model, s.data, s.q, s.dq).data());
  st.SetComplexityN(st.range(0));
}

void BM_Gravity(benchmark::State& st) {
  State s(static_cast<int>(st.range(0)));
  for (auto _ : st) benchmark::DoNotOptimize(softarm::gravityVector(s.model, s.data, s.q).data());
  st.SetComplexityN(st.range(0));
}

void BM_TipJacobian(benchmark::State& st) {
  State s(static_cast<int>(st.range(0)));
  for (auto _ : st) benchmark::DoNotOptimize(softarm::tipJacobian(s.model, s.data, s.q).data());
  st.SetComplexityN(st.range(0));
}

void BM_BiasProduct_On(benchmark::State& st) {
  State s(static_cast<int>(st.range(0)));
  for (auto _ : st)
    benchmark::DoNotOptimize(softarm::biasProduct(s.model, s.data, s.q, s.dq, s.v, s.a).data());
  st.SetComplexityN(st.range(0));
}

void BM_JacobianTransposeTimes_On(benchmark::State& st) {
  State s(static_cast<int>(st.range(0)));
  const Eigen::Vector2d f(0.3, -0.2);
  for (auto _ : st)
    benchmark::DoNotOptimize(softarm::jacobianTransposeTimes(s.model, s.data, s.q, f).data());
  st.SetComplexityN(st.range(0));
}

void BM_ForwardDynamics(benchmark::State& st) {
  State s(static_cast<int>(st.range(0)));
  for (auto _ : st)
    benchmark::DoNotOptimize(softarm::forwardDynamics(s.model, s.data, s.q, s.dq, s.a).data());
  st.SetComplexityN(st.range(0));
}

// The articulated-body recursion: O(n), B never formed.
void BM_ForwardDynamics_ABA(benchmark::State& st) {
  State s(static_cast<int>(st.range(0)));
  for (auto _ : st)
    benchmark::DoNotOptimize(
        softarm::articulatedBodyForwardDynamics(s.model, s.data, s.q, s.dq, s.a).data());
  st.SetComplexityN(st.range(0));
}

void BM_InverseDynamics_On(benchmark::State& st) {
  State s(static_cast<int>(st.range(0)));
  const Eigen::Vector2d f(0.3, -0.2);
  for (auto _ : st)
    benchmark::DoNotOptimize(softarm::inverseDynamics(s.model, s.data, s.q, s.dq, s.a, f).data());
  st.SetComplexityN(st.range(0));
}

void sizes(benchmark::internal::Benchmark* b) {
  for (int n : {1, 2, 5, 10, 20, 50, 100}) b->Arg(n);
}

// Dense where the two forward-dynamics algorithms cross, up to 128 for the fits.
void dynamicsSizes(benchmark::internal::Benchmark* b) {
  for (int n : {1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 24, 32, 48, 64, 96, 128}) b->Arg(n);
}

}  // namespace

BENCHMARK(BM_AllTerms_BCGJ)->Apply(sizes)->Complexity();
BENCHMARK(BM_Inertia)->Apply(sizes)->Complexity();
BENCHMARK(BM_Coriolis)->Apply(sizes)->Complexity();
BENCHMARK(BM_Gravity)->Apply(sizes)->Complexity();
BENCHMARK(BM_TipJacobian)->Apply(sizes)->Complexity();
BENCHMARK(BM_BiasProduct_On)->Apply(sizes)->Complexity(benchmark::oN);
BENCHMARK(BM_JacobianTransposeTimes_On)->Apply(sizes)->Complexity(benchmark::oN);
BENCHMARK(BM_ForwardDynamics)->Apply(dynamicsSizes)->Complexity();
BENCHMARK(BM_ForwardDynamics_ABA)->Apply(dynamicsSizes)->Complexity(benchmark::oN);
BENCHMARK(BM_InverseDynamics_On)->Apply(dynamicsSizes)->Complexity(benchmark::oN);

BENCHMARK_MAIN();
