"""One scenario on a real arm: probe, confirm, record, send, evaluate, stop safely.

Nothing here simulates: the daemon and the bridges are the lab's. What this
process may do to the arm is send task_command_t on SOFTARM_TASK; it sends IDLE
at the end of every run, when a task is refused, when the daemon stops
reporting, and on Ctrl-C/SIGTERM (then exit 130).
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from datetime import datetime
from pathlib import Path
from typing import Callable, List, Optional, Sequence

from softarm import interrupt
from softarm import paths
from softarm.analysis import analyze, write_json
from softarm.harness import HarnessError, RunResult, ScenarioResult, _with_receive_buffer, conclude
from softarm.processes import Supervisor, wait_for_file
from softarm.runconfig import PreparedRun, prepare_run
from softarm.scenario import Scenario

__all__ = ["HardwareRefused", "run_hardware"]

PROBE_TIMEOUT = 3.0     # [s] for a daemon's first status
CONFIRM_TIMEOUT = 3.0   # [s] for a task's confirmation (the client re-sends a lost one)
SILENCE_LIMIT = 1.0     # [s] without a status during a run: the daemon is gone


class HardwareRefused(HarnessError):
    """Nothing was sent to the arm: no daemon, another arm, not commissioned, not confirmed."""


class _Arm:
    """The daemon on the bus through softarm.client: tasks confirmed by id, state changes reported."""

    def __init__(self, url: str, config: Path, mocap_timeout: float):
        from softarm.client import Client

        self.url = url
        self.client = Client(_with_receive_buffer(url), config=config, timeout=CONFIRM_TIMEOUT)
        self.mocap_timeout = mocap_timeout
        self._lock = threading.Lock()
        self._changes: List[str] = []
        self._last_state: Optional[str] = None
        self.client.add_listener(self._on_status)

    def _on_status(self, status) -> None:  # on the client's LCM thread
        with self._lock:
            if self._last_state is not None and status.state != self._last_state:
                self._changes.append(f"{self._last_state} -> {status.state}"
                                     + (f" ({status.fault_reason})" if status.fault_reason else ""))
            self._last_state = status.state

    def changes(self) -> List[str]:
        with self._lock:
            out, self._changes = self._changes, []
        return out

    @property
    def status(self):
        return self.client.latest

    def estimate_ok(self) -> bool:
        s = self.status
        return s is not None and s.mocap_age < self.mocap_timeout and s.state != "FAULT"

    def silent_for(self) -> float:
        s = self.status
        return float("inf") if s is None else time.monotonic() - s.received

    def send(self, message, label: str) -> None:
        """Stamped now, a fresh id, confirmed (HarnessError with the daemon's reason if refused)."""
        from softarm.client import TaskRefused, Timeout

        try:
            self.client.send(message)
        except TaskRefused as e:
            raise HarnessError(f"the daemon refused task {label}: {e.reason}") from None
        except Timeout as e:
            raise HarnessError(f"the daemon did not confirm task {label}: {e}") from None

    def idle(self, say: Callable[[str], None]) -> bool:
        """IDLE, confirmed if the daemon answers (True); sent in any case."""
        try:
            self.client.idle()
            say("sent IDLE: the daemon took it (p_bias on every chamber)")
            return True
        except Exception as e:  # noqa: BLE001 (whatever went wrong, it was sent)
            say(f"sent IDLE; not confirmed: {e}")
            return False

    def close(self) -> None:
        self.client.close()


def _status_line(s) -> str:
    return "none received" if s is None else s.line()


def plan_lines(scenario: Scenario, prepared: Sequence[PreparedRun], status, url: str) -> List[str]:
    lines = [f"softarm run {scenario.name} --hardware: on the arm at {url}",
             f"  the daemon: {status.n} segments, {_status_line(status)}",
             "  no plant and no daemon are started; the scenario's plant config and overrides are not used; "
             "tasks go out on SOFTARM_TASK at these times (wall clock), IDLE after each run:"]
    for p in prepared:
        lines.append(f"  run {p.run.name}: {scenario.duration:g} s")
        for t in p.messages:
            if t.label:
                lines.append(f"    t = {t.at:6.2f} s  {t.label}")
    return lines


def _refuse_uncommissioned(scenario: Scenario) -> None:
    """A config that requires commissioning (a real arm's) runs only with its matching passing record."""
    import yaml

    import softarm
    from softarm.commission.record import default_record_path

    document = yaml.safe_load(Path(scenario.controller).read_text()) or {}
    section = (document.get("controller") or {}).get("commissioning") or {}
    if section.get("required"):
        problem = softarm.commissioning_problem(str(default_record_path(scenario.controller)),
                                                str(scenario.controller))
        if problem:
            raise HardwareRefused(f"{scenario.controller}: {problem}; nothing was sent")


def _refuse_scenario(scenario: Scenario, prepared: Sequence[PreparedRun]) -> None:
    for p in prepared:
        if p.run.valves is not None:
            raise HardwareRefused(f"{scenario.path}: {p.run.key}.valves: that run drives an emulated valve "
                                  f"terminal; on a real arm the lab's softarm-valves is already on the bus "
                                  f"(run a scenario without `valves`, or --run another run)")


def run_hardware(scenario: Scenario, url: str, yes: bool = False, directory: Optional[Path] = None,
                 only: Optional[Sequence[str]] = None, progress: Callable[[str], None] = print,
                 ask: Callable[[str], str] = input, interactive: Optional[bool] = None,
                 plots: bool = True, probe_timeout: float = PROBE_TIMEOUT) -> ScenarioResult:
    runs = [r for r in scenario.runs if only is None or r.name in only]
    if directory is None:
        root = paths.repo_root() / "runs"
        directory = root / f"{datetime.now().strftime('%Y%m%d-%H%M%S')}-{scenario.name}-hardware"
    directory = Path(directory)
    prepared = [prepare_run(scenario, r, directory / r.name) for r in runs]  # tasks checked in-process
    _refuse_scenario(scenario, prepared)
    logger = paths.system_program("lcm-logger", "liblcm-bin")
    _refuse_uncommissioned(scenario)
    arm = _Arm(url, scenario.controller, min(p.mocap_timeout for p in prepared))
    try:
        from softarm.client import NoDaemon

        try:
            status = arm.client.status(timeout=probe_timeout)
        except NoDaemon:
            raise HardwareRefused(f"no daemon reports on {url} (no SOFTARM_STATUS within {probe_timeout:g} s): "
                                  f"start softarm-controller (systemctl start softarm-controller) or check "
                                  f"--lcm-url; nothing was sent") from None
        if abs(status.utime * 1e-6 - time.time()) > 5.0:
            raise HardwareRefused(f"the daemon on {url} is not on the wall clock (its status time is "
                                  f"{status.utime * 1e-6 - time.time():+.1f} s from this host's): a simulated "
                                  f"run? nothing was sent")
        n = prepared[0].n
        if status.n != n:
            raise HardwareRefused(f"the daemon on {url} runs a {status.n}-segment arm, the scenario's "
                                  f"controller config {scenario.controller} has {n}: nothing was sent")
        for line in plan_lines(scenario, prepared, status, url):
            progress(line)
        if not yes:
            if interactive is None:
                interactive = sys.stdin.isatty()
            if not interactive:
                raise HardwareRefused("no terminal to confirm on: pass --yes to run on the arm without asking; "
                                      "nothing was sent")
            answer = ask(f"Run these tasks on the arm at {url}? [y/N] ").strip().lower()
            if answer not in ("y", "yes"):
                raise HardwareRefused("not confirmed: nothing was sent")
        result = ScenarioResult(scenario, directory, {})
        for p in prepared:
            result.runs[p.run.name] = _run_one(p, arm, logger, progress, plots)
        conclude(result, prepared, plots, extra={"hardware": True, "ground_truth": False, "lcm_url": url})
        return result
    finally:
        arm.close()


def _run_one(p: PreparedRun, arm: _Arm, logger: str, progress, plots: bool) -> RunResult:
    label = f"{p.scenario.name}/{p.run.name}"
    say = lambda text: progress(f"[{label}] {text}")  # noqa: E731
    log_path = p.directory / f"{p.scenario.name}-{p.run.name}.lcmlog"
    duration = p.scenario.duration
    with Supervisor(p.directory, 3.0) as sup:
        recorder = sup.start("lcm-logger", [logger, "-q", f"--lcm-url={_with_receive_buffer(arm.url)}", log_path],
                             stop_signal=signal.SIGINT)
        if not wait_for_file(log_path, 10.0, alive=recorder.running):
            raise HarnessError(f"{label}: lcm-logger did not open {log_path}:\n{recorder.stderr_tail(8)}")
        started = time.monotonic()
        pending = list(p.messages)
        say(f"recording to {log_path}; {len(pending)} task(s) over {duration:g} s")
        try:
            while True:
                time.sleep(0.01)
                interrupt.check()
                now = time.monotonic() - started
                if arm.silent_for() > SILENCE_LIMIT:
                    raise HarnessError(f"{label}: the daemon stopped reporting ({SILENCE_LIMIT:g} s without a "
                                       f"status) at t = {now:.2f} s")
                while pending and now >= pending[0].at and (arm.estimate_ok() or not _needs_estimate(pending[0])):
                    task = pending.pop(0)
                    arm.send(task.message, task.label or task.key)
                    if task.label:
                        say(f"t = {now:6.2f} s  task {task.label}: taken")
                for change in arm.changes():
                    say(f"t = {now:6.2f} s  {change}")
                if not recorder.running():
                    raise HarnessError(f"{label}: lcm-logger stopped:\n{recorder.stderr_tail(8)}")
                if now >= duration:
                    break
            if pending:
                raise HarnessError(f"{label}: {len(pending)} task(s) never sent (the first: {pending[0].key}): "
                                   f"the daemon reported no fresh estimate ({_status_line(arm.status)})")
        except BaseException:
            arm.idle(say)  # whatever went wrong, the arm is left relaxed
            raise
        arm.idle(say)
        sup.stop("lcm-logger")
    interrupt.check()
    analysis = analyze(log_path, p.scenario.experiment, p.scenario.window, p.controller_config, None,
                       p.directory, p.run.name, plots=plots, ground_truth=False)
    analysis.metrics.update({"hardware": True, "lcm_url": arm.url, "wall_seconds": duration})
    write_json(p.directory / "metrics.json", analysis.metrics)
    result = RunResult(p.run.name, p.directory, log_path, f"hardware, LCM {arm.url}", duration, duration,
                       analysis)
    return result


def _needs_estimate(task) -> bool:
    from softarm.task_command_t import task_command_t as T

    return task.message.mode not in (T.MODE_IDLE, T.MODE_RESET_FAULT)
