"""The lockstep section of docs/BENCHMARKS.md (`softarm bench --lockstep`, issue 15 item 4).

Each run of the demo's scenarios (config/scenarios/curvature_tracking.yaml,
surface_following.yaml: sim clock, n = 5, 1 kHz) goes through the harness
exactly as `softarm demo` runs it — softarm-recorder, softarm-controller
--clock sim and softarm-plant --clock sim over real LCM in a private network
namespace — and is measured three ways:

- the lockstep's speed: simulated seconds per wall second of the plant's
  sim-clock loop (the plant reports its loop's wall time; start-up and the
  evaluation are not in it);
- the plant alone on the same scenario in the same run: softarm-plant --clock
  offline replaying the valve commands that plant applied (its own log), same
  config and seed, writing the same log — the ceiling a lockstep of real
  processes approaches, and the ratio to it;
- where the wall time of a tick goes: each process's CPU (main thread and
  the others — LCM's receive thread, the plant's bus publisher — apart), time runnable but waiting for a CPU, and
  context switches, per tick (softarm.bench.process_load), with the datagrams
  per tick on the bus (from the recorder's log) — every member of the
  multicast group receives every datagram;
- the first run once more over LCM alone (the harness without its sim links,
  docs/TIME.md): the transport's share, in the same session.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, TextIO

from softarm.bench import output as bench_output
from softarm.bench.markdown_sections import update_section_file
from softarm.bench.process_load import LoadSampler, ProcessFigures, per_tick
from softarm.commandline import UsageError, fail

SECTION = "lockstep"
SCENARIOS = ("curvature_tracking", "surface_following")
TARGET = 10.0  # issue 15: simulated s per wall s of the sim closed loop at n = 5
OFFLINE_REPEATS = 3
HARNESS = "harness (Python)"


class BenchError(RuntimeError):
    """A problem the user can fix (missing build, a run that failed)."""


@dataclass
class RunFigures:
    scenario: str
    run: str
    sim_s: float
    ticks: int
    loop_wall_s: float  # the plant's sim-clock loop
    offline_wall_s: float  # the plant alone, same commands (median of the repeats)
    offline_dq: float  # max |q_offline - q_lockstep| over the run [rad]: the same simulation?
    processes: List[ProcessFigures] = field(default_factory=list)
    sampled_s: float = 0.0
    datagrams: Dict[str, int] = field(default_factory=dict)  # per channel, from the bus log

    @property
    def speed(self) -> float:
        return self.sim_s / self.loop_wall_s

    @property
    def offline_speed(self) -> float:
        return self.sim_s / self.offline_wall_s


def plant_loop(stderr: str) -> tuple:
    """(simulated s, ticks, wall s) of the plant's sim-clock loop, from its last line."""
    from softarm.harness import lockstep_loop

    loop = lockstep_loop(stderr)
    if loop is None:
        raise BenchError("softarm-plant did not report its sim-clock loop (an old build? rebuild the apps)")
    return loop


def _events(path: Path):
    import lcm

    return [(e.channel, e.timestamp, e.data) for e in lcm.EventLog(str(path), "r")]


def write_pressure_schedule(plant_log: Path, csv_path: Path) -> int:
    """The valve commands a sim-clock plant applied (its own log: each at its tick's
    time) as the offline plant's --pressures CSV; returns the rows."""
    from softarm.valve_command_t import valve_command_t

    rows = []
    for channel, stamp, data in _events(plant_log):
        if channel == "SOFTARM_VALVE_CMD":
            m = valve_command_t.decode(data)
            rows.append(f"{stamp * 1e-6!r}," + ",".join(repr(p) for p in m.pressures))
    if not rows:
        raise BenchError(f"{plant_log}: no applied valve command to replay")
    csv_path.write_text("\n".join(rows) + "\n")
    return len(rows)


def _curvatures(path: Path) -> List[List[float]]:
    from softarm.plant_state_t import plant_state_t

    return [list(plant_state_t.decode(d).q) for c, _, d in _events(path) if c == "SOFTARM_PLANT_STATE"]


def max_difference(a: List[List[float]], b: List[List[float]]) -> float:
    """max |a - b| over equal-length runs of curvature vectors (inf if the lengths differ)."""
    if len(a) != len(b):
        return float("inf")
    return max((abs(x - y) for qa, qb in zip(a, b) for x, y in zip(qa, qb)), default=0.0)


def offline_replay(binary: Path, plant_config: Path, plant_log: Path, sim_s: float, seed: int,
                   workdir: Path) -> tuple:
    """(median wall s of the offline runs, max |Δq| of their ground truth against the lockstep's)."""
    schedule = workdir / "applied.csv"
    write_pressure_schedule(plant_log, schedule)
    walls = []
    out = workdir / "offline.lcmlog"
    for _ in range(OFFLINE_REPEATS):
        out.unlink(missing_ok=True)
        start = time.monotonic()
        done = subprocess.run([str(binary), "--config", str(plant_config), "--clock", "offline",
                               "--pressures", str(schedule), "--duration", repr(sim_s), "--seed", str(seed),
                               "--log", str(out)], capture_output=True, text=True)
        walls.append(time.monotonic() - start)
        if done.returncode != 0:
            raise BenchError(f"softarm-plant --clock offline failed ({done.returncode}): {done.stderr.strip()}")
    return statistics.median(walls), max_difference(_curvatures(out), _curvatures(plant_log))


def _memory_root() -> Optional[str]:
    shm = Path("/dev/shm")
    return str(shm) if shm.is_dir() and os.access(shm, os.W_OK) else None


def measure(scenario_name: str, workdir: Path, progress: TextIO, sim_links: bool = True,
            first_run_only: bool = False) -> List[RunFigures]:
    from softarm import paths
    from softarm.harness import Harness, HarnessError
    from softarm.scenario import load_scenario

    scenario = load_scenario(paths.repo_root() / "config" / "scenarios" / f"{scenario_name}.yaml")
    figures = []
    for run in scenario.runs[:1] if first_run_only else scenario.runs:
        harness = Harness(workdir, progress=lambda line: print(line, file=progress, flush=True), plots=False,
                          sim_links=sim_links)
        sampler_tid: List[int] = []

        def processes() -> Dict[str, int]:
            if not sampler_tid:
                sampler_tid.append(threading.get_native_id())
            sup = harness.last_supervisor
            found = {name: c.pid for name, c in (sup.children.items() if sup else ()) if c.running()}
            found[HARNESS] = os.getpid()
            return found

        directory = workdir / f"{scenario_name}-{run.name}{'' if sim_links else '-lcm-alone'}"
        with LoadSampler(processes, anchor="softarm-plant", exclude=sampler_tid) as sampler:
            try:
                result = harness.run(scenario, directory=directory, only=[run.name])
            except HarnessError as e:
                raise BenchError(str(e)) from None
        r = result.runs[run.name]
        plant_stderr = (r.directory / "softarm-plant.stderr").read_text(errors="replace")
        sim_s, ticks, loop_wall = plant_loop(plant_stderr)
        plant_log = r.log.with_name(r.log.name[:-len(".lcmlog")] + ".plant.lcmlog")
        offline_wall, dq = offline_replay(paths.binary("softarm-plant"), r.directory / "plant.yaml", plant_log,
                                            scenario.duration, run.seed, r.directory)
        datagrams: Dict[str, int] = {}
        for channel, _, _ in _events(r.log):
            datagrams[channel] = datagrams.get(channel, 0) + 1
        figures.append(RunFigures(scenario_name, run.name, sim_s, ticks, loop_wall, offline_wall, dq,
                                  sampler.window(), sampler.window_seconds(), datagrams))
        f = figures[-1]
        print(f"[bench] {scenario_name}/{run.name}{'' if sim_links else ' over LCM alone'}: "
              f"{f.speed:.1f}x real time (plant offline "
              f"{f.offline_speed:.1f}x, ratio {f.speed / f.offline_speed:.2f})", file=progress, flush=True)
    return figures


# ---- the report ----------------------------------------------------------------------------
_ORDER = ("softarm-plant", "softarm-controller", "softarm-recorder", HARNESS)


def _breakdown(f: RunFigures) -> List[str]:
    lines = ["| process | thread | CPU µs/tick | waiting for a CPU µs/tick | voluntary switches/tick | "
             "preempted/tick |", "|---|---|--:|--:|--:|--:|"]
    total_cpu = 0.0
    ticks = _sampled_ticks(f)
    for p in sorted(f.processes, key=lambda p: _ORDER.index(p.name) if p.name in _ORDER else 99):
        for label, t in (("main", p.main), (f"other ({p.threads - 1})", p.others)):
            if label.startswith("other") and p.threads <= 1:
                continue
            cpu, wait, vol, inv = per_tick(t, ticks)
            total_cpu += cpu
            lines.append(f"| {p.name} | {label} | {cpu:.1f} | {wait:.1f} | {vol:.2f} | {inv:.2f} |")
    wall_us = f.loop_wall_s / max(f.ticks, 1) * 1e6
    lines += ["", f"Sum: {total_cpu:.1f} µs of CPU per tick in {wall_us:.1f} µs of wall time per tick "
                  f"(2 cores give at most {2 * wall_us:.1f}); sampled over {f.sampled_s:.2f} s of the "
                  f"plant's {f.loop_wall_s:.2f} s loop."]
    return lines


def _sampled_ticks(f: RunFigures) -> int:
    """The ticks of the sampled window (the plant's loop ran at a steady pace)."""
    return max(1, round(f.ticks * f.sampled_s / f.loop_wall_s))


def _wall_cpu_per_tick(f: RunFigures) -> tuple:
    ticks = _sampled_ticks(f)
    cpu = sum(per_tick(t, ticks)[0] for p in f.processes for t in (p.main, p.others) if t is not None)
    return f.loop_wall_s / max(f.ticks, 1) * 1e6, cpu


def render(figures: List[RunFigures], elapsed: float, load_before, load_after, commit: str,
           lcm_alone: Optional[RunFigures] = None) -> str:
    now = dt.datetime.now(dt.timezone.utc)
    lines = ["## Sim lockstep of the real processes (issue 15)", "",
             f"Generated by `softarm bench --lockstep` on {now:%Y-%m-%d %H:%M} UTC in {elapsed:.0f} s, commit "
             f"{commit}. Each run of the demo's scenarios through the harness, as `softarm demo` runs it "
             "(softarm-recorder, softarm-controller --clock sim, softarm-plant --clock sim over real LCM in a "
             "private network namespace, the round trips over the sim links, docs/TIME.md; n = 5, 1 kHz). "
             "Speed: simulated seconds per wall second of the "
             "plant's sim-clock loop. Offline: softarm-plant --clock offline replaying the commands that "
             f"plant applied, same config, seed and log (median of {OFFLINE_REPEATS}), right after the run; "
             "the last column compares its true curvatures with the lockstep's (0: the same trajectory "
             "bit for bit, so the offline figure times exactly the integration the lockstep did).",
             "", "| | |", "|---|---|",
             f"| Load average (1, 5, 15 min) | {' '.join(f'{x:.2f}' for x in load_before)} before, "
             f"{' '.join(f'{x:.2f}' for x in load_after)} after |",
             f"| CPUs | {os.cpu_count()} |", "",
             "| scenario / run | simulated s | ticks | lockstep wall s | lockstep × real time | "
             "plant offline × real time | lockstep / offline | max \\|Δq\\| offline vs lockstep [rad] |",
             "|---|--:|--:|--:|--:|--:|--:|---|"]
    for f in figures:
        lines.append(f"| {f.scenario}/{f.run} | {f.sim_s:.1f} | {f.ticks} | {f.loop_wall_s:.2f} | "
                     f"{f.speed:.1f} | {f.offline_speed:.1f} | {f.speed / f.offline_speed:.2f} | "
                     f"{f.offline_dq:.2g} |")
    worst = min(f.speed for f in figures)
    lines += ["", f"Target ≥ {TARGET:.0f}× real time in every run: slowest {worst:.1f}×, "
                  f"**{'met' if worst >= TARGET else 'not met'}**."]
    if max(load_before[0], load_after[0]) >= 1.0:
        lines += ["", "The machine was busy (load average above): other processes competed for the cores, "
                      "so the figures are pessimistic."]
    f = figures[0]
    lines += ["", f"### Where a tick's wall time goes ({f.scenario}/{f.run})", "",
              "From /proc schedstat and status, sampled every 20 ms while the plant ran; a process's other "
              "threads are LCM's receive thread, and with the sim links the plant's is its bus publisher "
              "(cpp/apps/plant/bus_publisher.hpp). Datagrams per tick "
              "on the bus (each one received by every member of the group; with the sim links only the "
              "recorder is one): " + _datagrams(f), ""]
    lines += _breakdown(f)
    if lcm_alone is not None:
        wall_l, cpu_l = _wall_cpu_per_tick(f)
        wall_a, cpu_a = _wall_cpu_per_tick(lcm_alone)
        lines += ["", f"### The same run over LCM alone ({lcm_alone.scenario}/{lcm_alone.run}, no sim links)", "",
                  "The harness without its socket pairs (`Harness(sim_links=False)`): every round trip over LCM "
                  "udpm, each process a member of the group with its receive thread. Right after the runs "
                  "above, same machine.", "",
                  "| | LCM alone | with the sim links | ratio |", "|---|--:|--:|--:|",
                  f"| lockstep × real time | {lcm_alone.speed:.1f} | {f.speed:.1f} | "
                  f"{f.speed / lcm_alone.speed:.2f} |",
                  f"| wall time per tick [µs] | {wall_a:.1f} | {wall_l:.1f} | {wall_a / wall_l:.2f} |",
                  f"| CPU per tick, all processes [µs] | {cpu_a:.1f} | {cpu_l:.1f} | {cpu_a / cpu_l:.2f} |",
                  f"| max \\|Δq\\| offline vs lockstep [rad] | {lcm_alone.offline_dq:.2g} | {f.offline_dq:.2g} | |",
                  "", "Datagrams per tick on the bus: " + _datagrams(lcm_alone), ""]
        lines += _breakdown(lcm_alone)
    lines.append("")
    return "\n".join(lines)


def _datagrams(f: RunFigures) -> str:
    return ", ".join(f"{c.replace('SOFTARM_', '')} {n / max(f.ticks, 1):.3g}"
                     for c, n in sorted(f.datagrams.items(), key=lambda x: -x[1]) if c != "LCM_SELF_TEST") + "."


def _git_head() -> str:
    from softarm.paths import repo_root

    done = subprocess.run(["git", "-C", str(repo_root()), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True)
    return done.stdout.strip() or "unknown"


def run_report(output, scenarios=SCENARIOS, progress: TextIO = sys.stderr) -> str:
    start = time.monotonic()
    load_before = os.getloadavg()
    figures: List[RunFigures] = []
    with tempfile.TemporaryDirectory(prefix="softarm-bench-lockstep-", dir=_memory_root()) as tmp:
        for name in scenarios:
            figures += measure(name, Path(tmp), progress)
        lcm_alone = measure(scenarios[0], Path(tmp), progress, sim_links=False, first_run_only=True)[0]
    section = render(figures, time.monotonic() - start, load_before, os.getloadavg(), _git_head(), lcm_alone)
    path = update_section_file(output, SECTION, section)
    print(f"[bench] wrote section '{SECTION}' of {path}", file=progress, flush=True)
    return section


def run_from_args(args: argparse.Namespace) -> int:
    from softarm.paths import MissingBinary

    try:
        section = run_report(bench_output.resolve(args))
    except (BenchError, UsageError, MissingBinary) as e:
        return fail(str(e), program="softarm bench --lockstep")
    print(section)
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m softarm.bench.lockstep", description=__doc__)
    bench_output.add_arguments(parser)
    return run_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
