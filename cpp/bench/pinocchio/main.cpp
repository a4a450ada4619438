// softarm_pinocchio_bench: softarm's core against Pinocchio on the same RPPR
// chain (issue 15), the Pinocchio section of `softarm bench`.
//
// First the agreement check (agreement.hpp) for n = 1..--check-max-n; on a
// mismatch nothing is timed and the exit code is 1. Then, unless --check-only,
// each (term, n) is timed interleaved: in every repetition softarm and
// Pinocchio run back to back on the same arm and state, the side that goes
// first alternating between repetitions, so drifts of the machine's speed hit
// both alike. The caller pins the process (softarm bench uses taskset -c 0).
// Output: one JSON document on stdout. Usage errors: one line, exit 2.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "agreement.hpp"
#include "../bench_arm.hpp"
#include "pinocchio_arm.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/kinematics.hpp"

namespace {

using softarm::bench::BenchState;
using softarm::pinref::PinocchioArm;
using softarm::pinref::PinocchioArmData;

constexpr double kTolerance = 1e-9;

struct Options {
  std::vector<int> sizes{1, 2, 5, 10, 20, 50, 100};
  int repetitions = 7;
  double min_time_s = 0.05;
  int check_max_n = 20;
  bool check_only = false;
  double perturb_mass = 0.0;
};

[[noreturn]] void usage(const std::string& message) {
  std::fprintf(stderr, "softarm_pinocchio_bench: %s\n", message.c_str());
  std::exit(2);
}

double number(const std::string& key, const char* text) {
  char* end = nullptr;
  const double x = std::strtod(text, &end);
  if (end == text || *end != '\0') usage(key + ": not a number: " + text);
  return x;
}

Options parse(int argc, char** argv) {
  Options o;
  for (int k = 1; k < argc; ++k) {
    const std::string key = argv[k];
    if (key == "--check-only") {
      o.check_only = true;
      continue;
    }
    if (k + 1 >= argc) usage(key + ": missing value (or unknown option)");
    const char* value = argv[++k];
    if (key == "--sizes") {
      o.sizes.clear();
      std::stringstream list(value);
      for (std::string item; std::getline(list, item, ',');) {
        const double n = number(key, item.c_str());
        if (n < 1 || n != static_cast<int>(n)) usage(key + ": sizes are integers >= 1, got " + item);
        o.sizes.push_back(static_cast<int>(n));
      }
    } else if (key == "--repetitions") {
      o.repetitions = static_cast<int>(number(key, value));
      if (o.repetitions < 1) usage(key + ": must be >= 1");
    } else if (key == "--min-time") {
      o.min_time_s = number(key, value);
      if (!(o.min_time_s > 0.0)) usage(key + ": must be > 0");
    } else if (key == "--check-max-n") {
      o.check_max_n = static_cast<int>(number(key, value));
      if (o.check_max_n < 1) usage(key + ": must be >= 1");
    } else if (key == "--perturb-mass") {
      // Only for the test that shows a wrong chain fails the check.
      o.perturb_mass = number(key, value);
    } else {
      usage("unknown option " + key);
    }
  }
  return o;
}

// Keeps the compiler from dropping a result nobody reads.
template <class T>
inline void escape(const T* p) {
  asm volatile("" : : "g"(p) : "memory");
}

template <class Call>
double secondsFor(const Call& call, long iterations) {
  const auto start = std::chrono::steady_clock::now();
  for (long k = 0; k < iterations; ++k) call();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Iterations for one repetition to last about min_time (doubling from 1).
template <class Call>
long calibrate(const Call& call, double min_time_s) {
  long iterations = 1;
  while (secondsFor(call, iterations) < 0.5 * min_time_s && iterations < (1L << 40)) iterations *= 2;
  return std::max(1L, static_cast<long>(iterations * min_time_s / std::max(secondsFor(call, iterations), 1e-12)));
}

double median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const size_t m = x.size() / 2;
  return x.size() % 2 ? x[m] : 0.5 * (x[m - 1] + x[m]);
}

std::string json(double x) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

void printAgreement(const softarm::pinref::Agreement& a, int max_n, int every_n_to) {
  std::printf("\"agreement\": {\"tolerance\": %s, \"max_n\": %d, \"every_n_to\": %d, \"states\": %d, "
              "\"largest\": %s, \"agree\": %s, \"worst\": {",
              json(kTolerance).c_str(), max_n, every_n_to, a.states_checked, json(a.largest()).c_str(),
              a.largest() <= kTolerance ? "true" : "false");
  bool first = true;
  for (const auto& [quantity, value] : a.worst) {
    std::printf("%s\"%s\": %s", first ? "" : ", ", quantity.c_str(), json(value).c_str());
    first = false;
  }
  std::printf("}}");
}


struct Timing {
  const Options& options;
  bool first = true;

  // One family at every size: `ours` and `theirs` make the timed call for a
  // model, its workspace and the state (lambdas, so no indirect call is timed).
  template <class Ours, class Theirs>
  void family(const char* name, const char* softarm_calls, const char* pinocchio_calls, Ours ours,
              Theirs theirs) {
    for (int n : options.sizes) {
      const softarm::Model model(softarm::bench::nominalArm(n));
      softarm::Data data(model);
      const PinocchioArm arm(model);
      PinocchioArmData pdata(arm);
      const BenchState s(n);
      const auto call_ours = [&] { ours(model, data, s); };
      const auto call_theirs = [&] { theirs(arm, pdata, s); };
      const long n_ours = calibrate(call_ours, options.min_time_s);
      const long n_theirs = calibrate(call_theirs, options.min_time_s);
      std::vector<double> t_ours, t_theirs, ratios;
      for (int r = 0; r < options.repetitions; ++r) {
        double a, b;
        if (r % 2 == 0) {
          a = secondsFor(call_ours, n_ours) / n_ours;
          b = secondsFor(call_theirs, n_theirs) / n_theirs;
        } else {
          b = secondsFor(call_theirs, n_theirs) / n_theirs;
          a = secondsFor(call_ours, n_ours) / n_ours;
        }
        t_ours.push_back(a * 1e9), t_theirs.push_back(b * 1e9), ratios.push_back(b / a);
      }
      std::printf("%s{\"family\": \"%s\", \"n\": %d, \"softarm_ns\": %s, \"pinocchio_ns\": %s, "
                  "\"ratio\": %s, \"ratio_min\": %s, \"ratio_max\": %s, \"softarm\": \"%s\", "
                  "\"pinocchio\": \"%s\"}",
                  first ? "" : ", ", name, n, json(median(t_ours)).c_str(),
                  json(median(t_theirs)).c_str(), json(median(ratios)).c_str(),
                  json(*std::min_element(ratios.begin(), ratios.end())).c_str(),
                  json(*std::max_element(ratios.begin(), ratios.end())).c_str(), softarm_calls,
                  pinocchio_calls);
      std::fflush(stdout);
      std::fprintf(stderr, "  pinocchio %s/%d: softarm %.0f ns, Pinocchio %.0f ns, %.1fx\n", name, n,
                   median(t_ours), median(t_theirs), median(ratios));
      first = false;
    }
  }
};

void timeAll(const Options& options) {
  namespace sa = softarm;
  namespace pr = softarm::pinref;
  using Arm = PinocchioArm;
  using ArmData = PinocchioArmData;
  Timing t{options};
  t.family("BiasProduct", "biasProduct (O(n) recursion)",
           "m(q), J_m, Jdot_m; rnea twice (polarization, v != dq); J_m^T",
           [](const sa::Model& m, sa::Data& d, const BenchState& s) {
             escape(sa::biasProduct(m, d, s.q, s.dq, s.v, s.a).data());
           },
           [](const Arm& m, ArmData& d, const BenchState& s) {
             escape(pr::biasProduct(m, d, s.q, s.dq, s.v, s.a).data());
           });
  t.family("AllTerms_BCGJ", "computeAllTerms",
           "m(q), J_m, Jdot_m; crba, computeCoriolisMatrix, computeGeneralizedGravity, "
           "computeFrameJacobian; projections",
           [](const sa::Model& m, sa::Data& d, const BenchState& s) {
             sa::computeAllTerms(m, d, s.q, s.dq);
             escape(d.B.data()), escape(d.C.data());
           },
           [](const Arm& m, ArmData& d, const BenchState& s) {
             pr::computeAllTerms(m, d, s.q, s.dq);
             escape(d.B.data()), escape(d.C.data());
           });
  t.family("Inertia", "inertiaMatrix", "m(q), J_m; crba; J_m^T B_xi J_m",
           [](const sa::Model& m, sa::Data& d, const BenchState& s) {
             escape(sa::inertiaMatrix(m, d, s.q).data());
           },
           [](const Arm& m, ArmData& d, const BenchState& s) { pr::inertiaMatrix(m, d, s.q), escape(d.B.data()); });
  t.family("Coriolis", "coriolisMatrix",
           "m(q), J_m, Jdot_m; crba, computeCoriolisMatrix; J_m^T C_xi J_m + J_m^T B_xi Jdot_m",
           [](const sa::Model& m, sa::Data& d, const BenchState& s) {
             escape(sa::coriolisMatrix(m, d, s.q, s.dq).data());
           },
           [](const Arm& m, ArmData& d, const BenchState& s) {
             pr::coriolisMatrix(m, d, s.q, s.dq), escape(d.C.data());
           });
  t.family("Gravity", "gravityVector", "m(q), J_m; computeGeneralizedGravity; J_m^T G_xi",
           [](const sa::Model& m, sa::Data& d, const BenchState& s) {
             escape(sa::gravityVector(m, d, s.q).data());
           },
           [](const Arm& m, ArmData& d, const BenchState& s) { pr::gravityVector(m, d, s.q), escape(d.G.data()); });
  t.family("TipJacobian", "tipJacobian",
           "m(q), J_m; computeFrameJacobian (LOCAL_WORLD_ALIGNED); J_xi J_m",
           [](const sa::Model& m, sa::Data& d, const BenchState& s) {
             escape(sa::tipJacobian(m, d, s.q).data());
           },
           [](const Arm& m, ArmData& d, const BenchState& s) { pr::tipJacobian(m, d, s.q), escape(d.J.data()); });
}
}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  // Every n up to --check-max-n, and every timed size. (Not every n up to 100:
  // a pinocchio::Data of the 4n-joint chain grows like n^3, so that alone takes minutes.)
  std::vector<int> checked;
  for (int n = 1; n <= o.check_max_n; ++n) checked.push_back(n);
  for (int n : o.sizes) {
    if (n > o.check_max_n) checked.push_back(n);
  }
  std::sort(checked.begin(), checked.end());
  checked.erase(std::unique(checked.begin(), checked.end()), checked.end());
  const int max_n = checked.back();
  const softarm::pinref::Agreement agreement = softarm::pinref::checkAgreement(checked, 1.0 + o.perturb_mass);
  const bool agree = agreement.largest() <= kTolerance;
  std::printf("{\"pinocchio_version\": \"%s\", ", softarm::pinref::pinocchioVersion());
  printAgreement(agreement, max_n, o.check_max_n);
  if (!agree || o.check_only) {
    std::printf("}\n");
    if (!agree) {
      std::fprintf(stderr, "softarm_pinocchio_bench: softarm and Pinocchio disagree (largest scaled "
                           "difference %.3g > %g): nothing timed\n", agreement.largest(), kTolerance);
    }
    return agree ? 0 : 1;
  }

  std::printf(", \"repetitions\": %d, \"min_time_s\": %s, \"results\": [", o.repetitions,
              json(o.min_time_s).c_str());
  timeAll(o);
  std::printf("]}\n");
  return 0;
}
