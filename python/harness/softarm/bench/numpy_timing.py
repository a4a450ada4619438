"""Times the numpy reference on the same cases as cpp/bench/model_bench.cpp.

Each Google Benchmark family has its numpy counterpart here, evaluated on the
same arm (`nominal_arm`, the parameters of model_bench.cpp's `nominal(n)`) and
state distribution. report.py runs this module as a separate process,
``python -m softarm.bench.numpy_timing``, so that it can start the interpreter
pinned to the benchmark's core with a single BLAS thread (both must be fixed
before numpy is imported): the reference then runs under the same conditions
as the C++ benchmark. Request on stdin, results on stdout, both JSON.
"""

from __future__ import annotations

import json
import math
import statistics
import sys
import timeit
from dataclasses import dataclass
from typing import Callable

import numpy as np

from softarm.bench.numpy_reference import NumpyArm

# Per-case time budget [s]: for large n one call of the O(n^4) Coriolis
# reference takes a good fraction of a second, so the repeat count shrinks to
# keep the whole report within a few minutes (never below MIN_REPEATS).
MIN_REPEATS = 3


@dataclass(frozen=True)
class TimingPlan:
    repeats: int  # timeit repeats whose median is reported
    min_repeat_seconds: float  # each repeat loops the call at least this long
    case_budget_seconds: float  # total per case, caps the repeats for slow calls


FULL = TimingPlan(repeats=7, min_repeat_seconds=0.05, case_budget_seconds=1.5)
QUICK = TimingPlan(repeats=3, min_repeat_seconds=0.01, case_budget_seconds=0.3)


def nominal_arm(n: int) -> NumpyArm:
    """The arm of model_bench.cpp's nominal(n) (gravity on, to time its path too)."""
    return NumpyArm(
        lengths=np.full(n, 0.1),
        masses=np.full(n, 0.05),
        stiffness=np.full(n, 0.4),
        damping=np.full(n, 0.03),
        gravity=(0.0, -9.81),
    )


@dataclass(frozen=True)
class BenchState:
    q: np.ndarray
    dq: np.ndarray
    v: np.ndarray
    a: np.ndarray
    f: np.ndarray


def bench_state(n: int) -> BenchState:
    """Entries uniform in [-0.5, 0.5] like model_bench.cpp (cost does not depend on the values)."""
    rng = np.random.default_rng(7)
    q, dq, v, a = rng.uniform(-0.5, 0.5, size=(4, n))
    return BenchState(q=q, dq=dq, v=v, a=a, f=np.array([0.3, -0.2]))


# Google Benchmark family -> the numpy call that computes the same result.
CASES: dict[str, Callable[[NumpyArm, BenchState], Callable[[], object]]] = {
    "BM_AllTerms_BCGJ": lambda arm, s: lambda: arm.all_terms(s.q, s.dq),
    "BM_Inertia": lambda arm, s: lambda: arm.inertia(s.q),
    "BM_Coriolis": lambda arm, s: lambda: arm.coriolis(s.q, s.dq),
    "BM_Gravity": lambda arm, s: lambda: arm.gravity(s.q),
    "BM_TipJacobian": lambda arm, s: lambda: arm.jacobian(s.q),
    "BM_BiasProduct_On": lambda arm, s: lambda: arm.bias_product(s.q, s.dq, s.v, s.a),
    "BM_JacobianTransposeTimes_On": lambda arm, s: lambda: arm.jacobian_transpose_times(s.q, s.f),
    "BM_ForwardDynamics": lambda arm, s: lambda: arm.forward_dynamics(s.q, s.dq, s.a),
    # The numpy side has one forward dynamics: the same call against both C++ algorithms.
    "BM_ForwardDynamics_ABA": lambda arm, s: lambda: arm.forward_dynamics(s.q, s.dq, s.a),
    "BM_InverseDynamics_On": lambda arm, s: lambda: arm.inverse_dynamics(s.q, s.dq, s.a, s.f),
}


def time_case(family: str, n: int, plan: TimingPlan) -> dict:
    """Median seconds per call of the numpy counterpart of `family` at size n."""
    call = CASES[family](nominal_arm(n), bench_state(n))
    timer = timeit.Timer(call)
    single = min(timer.repeat(repeat=2, number=1))  # warm-up and estimate
    number = max(1, math.ceil(plan.min_repeat_seconds / max(single, 1e-9)))
    affordable = int(plan.case_budget_seconds // max(single * number, 1e-9))
    repeats = max(MIN_REPEATS, min(plan.repeats, affordable))
    per_call = [t / number for t in timer.repeat(repeat=repeats, number=number)]
    return {
        "family": family,
        "n": n,
        "median_ns": statistics.median(per_call) * 1e9,
        "repeats": repeats,
        "number": number,
    }


def run(request: dict) -> dict:
    plan = QUICK if request.get("quick") else FULL
    results = []
    for family, n in request["cases"]:
        results.append(time_case(family, int(n), plan))
        if request.get("progress"):
            # stderr, so the JSON on stdout stays clean while the user sees progress.
            print(f"  numpy {family}/{n}: {results[-1]['median_ns'] / 1e3:,.1f} us",
                  file=sys.stderr, flush=True)
    return {"numpy_version": np.__version__, "plan": plan.__dict__, "results": results}


def main() -> int:
    request = json.load(sys.stdin)
    unknown = sorted({family for family, _ in request["cases"]} - CASES.keys())
    if unknown:
        print(f"no numpy counterpart for: {', '.join(unknown)}", file=sys.stderr)
        return 2
    json.dump(run(request), sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
