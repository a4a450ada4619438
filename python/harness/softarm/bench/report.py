"""The model-terms section of docs/BENCHMARKS.md (`softarm bench`).

Runs the Google Benchmark binary (build/softarm_bench) and, in the same run and
pinned to the same core, the plain numpy reference on the same cases; checks
that the reference computes the same numbers as softarm.Model; then writes the
``model`` section of the report: machine, build, one table per term (median ns
per call, C++ and numpy, their ratio) and the targets of SPEC section 9 /
issue 2, judged from the measured data.
"""

from __future__ import annotations

import argparse
import datetime as dt
import glob
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from softarm.bench import forward_dynamics as fd
from softarm.bench import output as bench_output
from softarm.bench.markdown_sections import update_section_file
from softarm.commandline import UsageError, fail

SECTION = "model"
BENCH_BINARY = "softarm_bench"
PINNED_CORE = 0


@dataclass(frozen=True)
class Family:
    name: str  # Google Benchmark family in cpp/bench/model_bench.cpp
    title: str
    cpp: str  # what the C++ side computes
    numpy: str  # what the numpy reference computes


FAMILIES = (
    Family("BM_AllTerms_BCGJ", "B, C, G and J together",
           "`computeAllTerms`: one geometry pass, B and C a column at a time from the O(n) recursion",
           "`all_terms`: mass-point Jacobians and Hessians, B, Christoffel C, G, J"),
    Family("BM_Inertia", "Inertia matrix B(q)", "`inertiaMatrix`",
           "`inertia`: Σ μ_i J_ciᵀJ_ci + I_i J_φiᵀJ_φi"),
    Family("BM_Coriolis", "Coriolis matrix C(q, q̇)", "`coriolisMatrix`",
           "`coriolis`: ∂B/∂q from the Hessians, Christoffel symbols"),
    Family("BM_Gravity", "Gravity vector G(q)", "`gravityVector`", "`gravity`: −Σ μ_i J_ciᵀ g"),
    Family("BM_TipJacobian", "End-effector Jacobian J(q)", "`tipJacobian`", "`jacobian`"),
    Family("BM_BiasProduct_On", "C(q, q̇) v + B(q) a + G(q)",
           "`biasProduct`: O(n) recursion, B and C never formed",
           "`bias_product`: forms B, C, G, then products"),
    Family("BM_JacobianTransposeTimes_On", "J(q)ᵀ f", "`jacobianTransposeTimes`: O(n) recursion",
           "`jacobian(q).T @ f`"),
    Family("BM_ForwardDynamics", "Forward dynamics q̈", "`forwardDynamics`: O(n) products, B, Cholesky",
           "`forward_dynamics`: B, C, G formed, `np.linalg.solve`"),
    Family("BM_ForwardDynamics_ABA", "Forward dynamics q̈, articulated body",
           "`articulatedBodyForwardDynamics`: O(n) articulated-body recursion, B never formed",
           "`forward_dynamics`: B, C, G formed, `np.linalg.solve`"),
    Family("BM_InverseDynamics_On", "Inverse dynamics τ", "`inverseDynamics`: O(n) recursion",
           "`inverse_dynamics`: B, C, G, J formed, then products"),
)
FAMILY_BY_NAME = {f.name: f for f in FAMILIES}

# Targets (SPEC section 9, issue 2).
ALL_TERMS_N = 5
ALL_TERMS_LIMIT_NS = 1000.0
LINEAR_FAMILIES = ("BM_BiasProduct_On", "BM_JacobianTransposeTimes_On")
FIT_MIN_N = 10
# A linear cost fits an exponent near 1.0 (n log n over a decade about 1.1,
# n^2 gives 2); 1.2 leaves room for cache effects and timing noise.
LINEAR_EXPONENT_LIMIT = 1.2
# The reference must compute the same numbers for the comparison to mean anything.
AGREEMENT_TOLERANCE = 1e-10


@dataclass(frozen=True)
class RunSettings:
    repetitions: int
    min_time_s: float


FULL = RunSettings(repetitions=5, min_time_s=0.2)
QUICK = RunSettings(repetitions=3, min_time_s=0.05)


class BenchError(RuntimeError):
    """A problem the user can fix (missing build, failed benchmark run)."""


@dataclass
class Measurement:
    median_ns: float
    cv: float | None = None  # coefficient of variation over repetitions (C++)


@dataclass
class Results:
    cpp: dict[tuple[str, int], Measurement] = field(default_factory=dict)
    numpy: dict[tuple[str, int], Measurement] = field(default_factory=dict)
    context: dict = field(default_factory=dict)
    numpy_info: dict = field(default_factory=dict)
    ignored: list[str] = field(default_factory=list)  # families without a numpy counterpart
    agreement: dict[int, float] = field(default_factory=dict)  # n -> max scaled difference
    pinned: bool = False
    load_at_start: tuple[float, float, float] | None = None  # os.getloadavg() before the run
    load_at_end: tuple[float, float, float] | None = None  # and after it
    cpp_seconds: float = 0.0
    numpy_seconds: float = 0.0


# ---- locating and running the C++ benchmark ---------------------------------------
def find_binary(build_dir: Path) -> Path:
    binary = build_dir / BENCH_BINARY
    if not (binary.is_file() and os.access(binary, os.X_OK)):
        raise BenchError(
            f"{binary} not found (looked in {build_dir.resolve()}): run scripts/setup.sh first, "
            "or pass --build-dir to a build that has the softarm_bench target"
        )
    return binary


def pin_prefix() -> list[str]:
    """`taskset -c 0` when it is installed and allowed to pin here, else nothing."""
    taskset = shutil.which("taskset")
    if taskset is None:
        return []
    probe = subprocess.run([taskset, "-c", str(PINNED_CORE), "true"], capture_output=True)
    return [taskset, "-c", str(PINNED_CORE)] if probe.returncode == 0 else []


def default_filter() -> str:
    # Only this section's families: other benchmark files in the same binary
    # (control tick, plant) belong to other sections of the report.
    return "^(" + "|".join(f.name for f in FAMILIES) + ")/"


def run_cpp(binary: Path, prefix: list[str], benchmark_filter: str, settings: RunSettings,
            progress: TextIO) -> tuple[dict, list[dict]]:
    command = [
        *prefix, str(binary),
        "--benchmark_format=json",
        f"--benchmark_repetitions={settings.repetitions}",
        "--benchmark_report_aggregates_only=true",
        f"--benchmark_min_time={settings.min_time_s}",
        f"--benchmark_filter={benchmark_filter}",
    ]
    print(f"[bench] {' '.join(command)}", file=progress, flush=True)
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise BenchError(f"{binary} failed (exit {done.returncode}): {done.stderr.strip()[-2000:]}")
    try:
        report = json.loads(done.stdout)
    except json.JSONDecodeError as e:
        raise BenchError(f"{binary} did not print JSON: {e}") from e
    return report.get("context", {}), report.get("benchmarks", [])


_TO_NS = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}


def parse_aggregates(benchmarks: list[dict]) -> dict[tuple[str, int], Measurement]:
    """(family, n) -> median real time per iteration [ns] and its cv."""
    medians: dict[tuple[str, int], Measurement] = {}
    cvs: dict[tuple[str, int], float] = {}
    for b in benchmarks:
        match = re.fullmatch(r"(\w+)/(\d+)", b.get("run_name", ""))
        if b.get("run_type") != "aggregate" or match is None:
            continue  # BigO / RMS fits and plain iterations
        key = (match.group(1), int(match.group(2)))
        if b.get("aggregate_name") == "median":
            medians[key] = Measurement(b["real_time"] * _TO_NS[b.get("time_unit", "ns")])
        elif b.get("aggregate_name") == "cv":
            cvs[key] = float(b["real_time"])  # cv is a ratio, unit-free
    for key, m in medians.items():
        m.cv = cvs.get(key)
    return medians


# ---- the numpy side ---------------------------------------------------------------
def run_numpy(cases: list[tuple[str, int]], prefix: list[str], quick: bool) -> dict:
    """Times the reference in a fresh interpreter on the pinned core, one BLAS thread."""
    env = dict(os.environ)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = "1"
    request = json.dumps({"cases": cases, "quick": quick, "progress": True})
    done = subprocess.run([*prefix, sys.executable, "-m", "softarm.bench.numpy_timing"],
                          input=request, stdout=subprocess.PIPE, text=True, env=env)
    if done.returncode != 0:
        raise BenchError(f"numpy timing failed (exit {done.returncode})")
    return json.loads(done.stdout)


def check_agreement(sizes: list[int]) -> dict[int, float]:
    """Max difference between the reference and softarm.Model at the benchmark states.

    Scaled per term: B and G by their largest entry (G by its natural size
    sum mu L |g| when it is near zero), C by max|B| max|dq| (C vanishes at
    q = 0 by symmetry, so its own size is no scale), J by sum L.
    """
    import softarm
    from softarm.bench.numpy_timing import bench_state, nominal_arm

    worst: dict[int, float] = {}
    for n in sizes:
        arm, s = nominal_arm(n), bench_state(n)
        model = softarm.Model(arm.lengths, arm.masses, arm.stiffness, arm.damping,
                              gravity=tuple(arm.gravity_vector))
        b, c, g, j = arm.all_terms(s.q, s.dq)
        g_natural = float(np.sum(arm.masses * arm.lengths)) * np.linalg.norm(arm.gravity_vector)
        g_scale = max(np.abs(g).max(), g_natural)
        worst[n] = max(
            np.abs(b - model.inertia(s.q)).max() / np.abs(b).max(),
            np.abs(c - model.coriolis(s.q, s.dq)).max() / (np.abs(b).max() * np.abs(s.dq).max()),
            np.abs(g - model.gravity(s.q)).max() / g_scale,
            np.abs(j - model.jacobian(s.q)).max() / arm.lengths.sum(),
        )
    return worst


# ---- analysis -----------------------------------------------------------------------
def growth_exponent(times: dict[int, float]) -> float | None:
    """Slope of log t against log n (least squares) over n >= FIT_MIN_N."""
    points = sorted((n, t) for n, t in times.items() if n >= FIT_MIN_N and t > 0)
    if len(points) < 2:
        return None
    ns, ts = zip(*points)
    slope, _ = np.polyfit(np.log(ns), np.log(ts), 1)
    return float(slope)


def family_times(table: dict[tuple[str, int], Measurement], family: str) -> dict[int, float]:
    return {n: m.median_ns for (f, n), m in table.items() if f == family}


@dataclass(frozen=True)
class Target:
    description: str
    measured: str
    status: str  # "met", "not met", "not measured"


def _linear_target(results: Results, name: str, limit: float) -> Target:
    exponent = growth_exponent(family_times(results.cpp, name))
    return Target(
        f"{FAMILY_BY_NAME[name].title} in O(n) (`{name}`): fitted exponent of time vs n "
        f"(log-log least squares, n ≥ {FIT_MIN_N}) ≤ {limit}",
        "—" if exponent is None else f"{exponent:.2f}",
        "not measured" if exponent is None else ("met" if exponent <= limit else "not met"),
    )


def evaluate_targets(results: Results) -> list[Target]:
    targets = []
    all_terms = results.cpp.get(("BM_AllTerms_BCGJ", ALL_TERMS_N))
    targets.append(Target(
        f"B, C, G and J together at n = {ALL_TERMS_N} (`BM_AllTerms_BCGJ/{ALL_TERMS_N}`) "
        f"≤ {ALL_TERMS_LIMIT_NS / 1000:g} µs",
        "—" if all_terms is None else f"{all_terms.median_ns:,.0f} ns",
        "not measured" if all_terms is None
        else ("met" if all_terms.median_ns <= ALL_TERMS_LIMIT_NS else "not met"),
    ))
    targets += [_linear_target(results, name, LINEAR_EXPONENT_LIMIT) for name in LINEAR_FAMILIES]
    targets += [_linear_target(results, name, fd.EXPONENT_LIMIT) for name in fd.LINEAR_FAMILIES]
    return targets


# ---- machine description ------------------------------------------------------------
# One runnable process besides the benchmark, on average over the last minute,
# means the pinned core was likely shared for part of the run.
BUSY_LOAD = 1.0


def _load_average() -> tuple[float, float, float] | None:
    try:
        return os.getloadavg()
    except OSError:
        return None


def _format_load(load: tuple[float, float, float] | None) -> str:
    return "unknown" if load is None else " ".join(f"{x:.2f}" for x in load)


def busy(load: tuple[float, float, float] | None, own: float = 0.0) -> bool:
    """Whether others ran: `own` is the load the benchmark itself adds (about 1
    right after two minutes of one busy thread)."""
    return load is not None and load[0] - own >= BUSY_LOAD


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _cmake_cache(build_dir: Path) -> dict[str, str]:
    cache = {}
    path = build_dir / "CMakeCache.txt"
    if path.exists():
        for line in path.read_text(errors="replace").splitlines():
            match = re.match(r"([A-Za-z_0-9]+):[A-Z]+=(.*)$", line)
            if match:
                cache[match.group(1)] = match.group(2)
    return cache


def _compiler(build_dir: Path, cache: dict[str, str]) -> str:
    path = cache.get("CMAKE_CXX_COMPILER", "")
    for info in sorted(glob.glob(str(build_dir / "CMakeFiles" / "*" / "CMakeCXXCompiler.cmake"))):
        text = Path(info).read_text(errors="replace")
        ident = re.search(r'set\(CMAKE_CXX_COMPILER_ID "([^"]*)"\)', text)
        version = re.search(r'set\(CMAKE_CXX_COMPILER_VERSION "([^"]*)"\)', text)
        if ident and version:
            name = f"{ident.group(1)} {version.group(1)}"
            return f"{name} ({path})" if path else name
    return path or "unknown"


def _git_head() -> str:
    try:
        done = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    except OSError:
        return "unknown"
    return done.stdout.strip() if done.returncode == 0 else "unknown"


def machine_rows(build_dir: Path, results: Results, cv_column: bool = True) -> list[tuple[str, str]]:
    ctx = results.context
    cache = _cmake_cache(build_dir)
    build_type = cache.get("CMAKE_BUILD_TYPE") or "unknown (no CMAKE_BUILD_TYPE in CMakeCache.txt)"
    flags = " ".join(x for x in (cache.get("CMAKE_CXX_FLAGS", ""),
                                 cache.get(f"CMAKE_CXX_FLAGS_{build_type.upper()}", "")) if x)
    caches = ", ".join(
        f"L{c['level']}{'d' if c['type'] == 'Data' else 'i' if c['type'] == 'Instruction' else ''} "
        f"{c['size'] // 1024} KiB" for c in ctx.get("caches", []))
    rows = [
        ("Date", dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")),
        ("CPU", _cpu_model()),
        ("Cores", f"{os.cpu_count()} logical CPUs"
                  + (f", {ctx['mhz_per_cpu']} MHz" if "mhz_per_cpu" in ctx else "")
                  + (f"; {caches}" if caches else "")),
        ("Kernel", f"{platform.system()} {platform.release()} ({platform.machine()})"),
        ("Load average (1, 5, 15 min)", f"{_format_load(results.load_at_start)} before the run, "
                                        f"{_format_load(results.load_at_end)} after it"),
        ("Build", f"{build_type} ({flags})" if flags else build_type),
        ("Compiler", _compiler(build_dir, cache)),
        ("Commit", _git_head() + " (the working tree may differ)"),
        ("Pinning", f"`taskset -c {PINNED_CORE}` for both sides" if results.pinned
                    else "none (taskset unavailable or not permitted)"),
    ]
    if results.numpy_info:  # only the sections with a numpy reference ran one
        rows.append(("Python / numpy", f"{platform.python_version()} / {results.numpy_info.get('numpy_version', '?')}"
                     + (f", OPENBLAS_CORETYPE={os.environ['OPENBLAS_CORETYPE']}"
                        if os.environ.get("OPENBLAS_CORETYPE") else "")
                     + ", one BLAS thread"))
    if busy(results.load_at_start) or busy(results.load_at_end, own=1.0):
        rows.append(("Note", "the machine was busy (1-minute load, less the benchmark's own, reached "
                             f"{BUSY_LOAD:g}): other processes competed for the core, so the figures are "
                             "pessimistic" + ("; the cv column shows which ones were disturbed"
                                              if cv_column else "")))
    if ctx.get("cpu_scaling_enabled"):
        rows.append(("Note", "CPU frequency scaling was enabled: C++ timings may be noisy"))
    if ctx.get("library_build_type") == "debug":
        rows.append(("Note", "the Google Benchmark library reports library_build_type=debug: that is "
                             "the distribution's build of the library; softarm's code is built as above"))
    return rows


# ---- rendering ------------------------------------------------------------------------
def _ns(x: float) -> str:
    return f"{x:,.1f}" if x < 100 else f"{x:,.0f}"


def _ratio(x: float) -> str:
    return f"{x:,.1f}×" if x < 100 else f"{x:,.0f}×"


def render(results: Results, build_dir: Path, settings: RunSettings, benchmark_filter: str,
           quick: bool, elapsed_s: float) -> str:
    out = ["## Model terms (issue 2)", ""]
    out.append(
        f"Generated by `softarm bench{' --quick' if quick else ''}"
        f"{'' if build_dir == Path('build') else f' --build-dir {build_dir}'}` in {elapsed_s:.0f} s "
        f"(C++ {results.cpp_seconds:.0f} s, numpy {results.numpy_seconds:.0f} s). C++: Google Benchmark "
        f"`{build_dir / BENCH_BINARY}`, {settings.repetitions} repetitions of ≥ {settings.min_time_s:g} s, "
        f"median real time per call; filter `{benchmark_filter}`. numpy: the plain reference "
        "`softarm.bench.numpy_reference` on the same arm (L = 0.1 m, μ = 0.05 kg, g = (0, −9.81)) and "
        "state distribution, timeit median of the repeats, measured right after the C++ run in the same "
        "report on the same core."
    )
    out.append("")
    out += ["### Machine", "", "| | |", "|---|---|"]
    out += [f"| {k} | {v} |" for k, v in machine_rows(build_dir, results)]
    out.append("")

    out += ["### Targets", "", "| Target (SPEC 9, issue 2) | Measured | Status |", "|---|--:|---|"]
    out += [f"| {t.description} | {t.measured} | **{t.status}** |" for t in evaluate_targets(results)]
    out.append("")
    if results.agreement:
        worst = max(results.agreement.values())
        verdict = ("agree" if worst <= AGREEMENT_TOLERANCE
                   else "**DISAGREE — the ratios below are not comparable**")
        out.append(
            f"Reference check: at the benchmark states the numpy B, C, G, J and softarm.Model's "
            f"{verdict} (largest scaled difference {worst:.1e}, tolerance {AGREEMENT_TOLERANCE:g}; "
            f"n = {', '.join(str(n) for n in sorted(results.agreement))})."
        )
        out.append("")

    out += ["### Growth with n", "",
            f"Fitted exponent p of time ∝ n^p (log-log least squares over n ≥ {FIT_MIN_N}).", "",
            "| Term | C++ | numpy |", "|---|--:|--:|"]
    for fam in FAMILIES:
        if not family_times(results.cpp, fam.name):
            continue
        pc = growth_exponent(family_times(results.cpp, fam.name))
        pn = growth_exponent(family_times(results.numpy, fam.name))
        out.append(f"| {fam.title} (`{fam.name}`) | {'—' if pc is None else f'{pc:.2f}'} | "
                   f"{'—' if pn is None else f'{pn:.2f}'} |")
    out.append("")
    out += fd.comparison_lines(family_times(results.cpp, fd.DENSE),
                               family_times(results.cpp, fd.ARTICULATED))

    for fam in FAMILIES:
        sizes = sorted(n for (f, n) in results.cpp if f == fam.name)
        if not sizes:
            continue
        out += [f"### {fam.title} — `{fam.name}`", "",
                f"C++: {fam.cpp}. numpy: {fam.numpy}.", "",
                "| n | C++ median [ns] | C++ cv | numpy median [ns] | numpy / C++ |",
                "|--:|--:|--:|--:|--:|"]
        for n in sizes:
            c = results.cpp[(fam.name, n)]
            p = results.numpy.get((fam.name, n))
            cv = "—" if c.cv is None else f"{100 * c.cv:.1f} %"
            out.append(f"| {n} | {_ns(c.median_ns)} | {cv} | "
                       f"{'—' if p is None else _ns(p.median_ns)} | "
                       f"{'—' if p is None else _ratio(p.median_ns / c.median_ns)} |")
        out.append("")
    if results.ignored:
        out.append(f"Matched by the filter but not part of this section: {', '.join(results.ignored)}.")
        out.append("")
    return "\n".join(out)


# ---- entry -------------------------------------------------------------------------------
def run_report(build_dir: str | os.PathLike = "build", output: str | os.PathLike = "docs/BENCHMARKS.md",
               benchmark_filter: str | None = None, quick: bool = False,
               progress: TextIO = sys.stderr) -> str:
    """Measure, write the `model` section of `output`, return that section's Markdown."""
    start = time.monotonic()
    build_dir = Path(build_dir)
    binary = find_binary(build_dir)
    settings = QUICK if quick else FULL
    flt = benchmark_filter or default_filter()
    prefix = pin_prefix()
    results = Results(pinned=bool(prefix), load_at_start=_load_average())
    if busy(results.load_at_start):
        print(f"[bench] warning: load average {results.load_at_start[0]:.2f}: other processes are "
              "running, the figures will be pessimistic", file=progress, flush=True)

    t0 = time.monotonic()
    results.context, raw = run_cpp(binary, prefix, flt, settings, progress)
    results.cpp_seconds = time.monotonic() - t0
    measured = parse_aggregates(raw)
    results.ignored = sorted({f for f, _ in measured} - FAMILY_BY_NAME.keys())
    results.cpp = {k: m for k, m in measured.items() if k[0] in FAMILY_BY_NAME}
    if not results.cpp:
        raise BenchError(f"no model benchmark matched the filter {flt!r}")

    cases = sorted(results.cpp, key=lambda k: ([f.name for f in FAMILIES].index(k[0]), k[1]))
    print(f"[bench] numpy reference, {len(cases)} cases", file=progress, flush=True)
    t0 = time.monotonic()
    results.numpy_info = run_numpy(cases, prefix, quick)
    results.numpy_seconds = time.monotonic() - t0
    results.numpy = {(r["family"], r["n"]): Measurement(r["median_ns"])
                     for r in results.numpy_info["results"]}

    print("[bench] checking the reference against softarm.Model", file=progress, flush=True)
    results.agreement = check_agreement(sorted({n for _, n in cases}))
    results.load_at_end = _load_average()

    section = render(results, build_dir, settings, flt, quick, time.monotonic() - start)
    path = update_section_file(output, SECTION, section)
    print(f"[bench] wrote section '{SECTION}' of {path}", file=progress, flush=True)
    return section


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--filter", default=None,
                        help="Google Benchmark regex (default: every model-term benchmark)")
    parser.add_argument("--quick", action="store_true",
                        help=f"{QUICK.repetitions} repetitions of {QUICK.min_time_s:g} s (and fewer numpy "
                             f"repeats) instead of {FULL.repetitions} of {FULL.min_time_s:g} s")
    parser.add_argument("--build-dir", default="build",
                        help="CMake build with softarm_bench (default: build)")
    bench_output.add_arguments(parser)


def run_from_args(args: argparse.Namespace) -> int:
    try:
        section = run_report(args.build_dir, bench_output.resolve(args), args.filter, args.quick)
    except (BenchError, UsageError) as e:
        return fail(str(e), program="softarm bench")
    print(section)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m softarm.bench.report", description=__doc__)
    add_arguments(parser)
    return run_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
