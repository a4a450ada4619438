"""The closed-loop harness: plant + daemon + logger, wired from one scenario file.

For each run of a scenario (softarm.scenario), in a directory of its own:

1. the effective configs are written and checked, the tasks built and checked
   against an in-process Controller (softarm.runconfig) — before any process;
2. in a private network namespace when one can be made (else on the host with
   ttl=0 and a port of its own; the first progress line says which):
   the recorder, then softarm-controller (ready once it reports its clock),
   then softarm-plant, each in a process group of its own (softarm.processes);
3. sim clock: everything is in the lockstep. The scenario's tasks go to the
   plant as a schedule (--tasks): each rides in the SOFTARM_SIM_CLOCK of its
   tick, round(t / period), whatever this process's speed; the recorder is
   softarm-recorder, which acknowledges the clocks it has written, and the
   plant runs at most a window ahead of that (--recorder, --recorder-window),
   so the bus log is complete; the harness follows the run in that log, off
   the bus (every process on the group receives every datagram). Wall clock:
   the tasks go out on SOFTARM_TASK at their times through softarm.client
   (stamped with the realtime clock, re-sent with the same id if lost; a task
   the daemon refuses is reported with its reason), not before the controller
   reports a fresh estimate; the recorder is lcm-logger. State transitions are
   reported as they happen;
4. when the plant has run its duration: the recorder catches up, the daemon is
   stopped (SIGTERM: safe command, exit 0), then the recorder (SIGINT). On any
   failure, timeout or Ctrl-C every process is stopped the same way
   (SIGKILL after a grace) and waited for: nothing is left behind;
5. sim clock: the bus log is checked against the plant's own record (every
   message the plant published and every command it applied must be in it) —
   an incomplete log fails the run; then the log is evaluated
   (softarm.analysis), up to the plant's last state (a wall-clock daemon
   faults on stale mocap once the plant is gone: that is not the run):
   metrics.json and plots beside it. Times are seconds since the run's start.

Then the scenario's acceptance is checked over its runs and written with the
comparison table into the scenario's directory (runs/<timestamp>-<name>/).
"""

from __future__ import annotations

import os
import re
import select
import shutil
import socket
import signal
import tempfile
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

from softarm import interrupt
from softarm import metrics as M
from softarm import paths
from softarm.analysis import Analysis, analyze, write_json
from softarm.logs import LCM_HEADER, LCM_SYNC, STATE_NAMES
from softarm.netns import network
from softarm.processes import ProcessId, Supervisor, wait_for_file
from softarm.runconfig import PreparedRun, describe, prepare_run
from softarm.scenario import Scenario, load_scenario

__all__ = ["Harness", "HarnessError", "RunResult", "ScenarioResult", "run_scenario"]


class HarnessError(RuntimeError):
    """A run did not complete: which process did what, with its stderr."""


@dataclass
class RunResult:
    name: str
    directory: Path
    log: Path
    network: str
    wall_seconds: float
    sim_seconds: float
    analysis: Optional[Analysis] = None

    @property
    def metrics(self) -> Dict[str, Any]:
        return self.analysis.metrics if self.analysis else {}


@dataclass
class ScenarioResult:
    scenario: Scenario
    directory: Path
    runs: Dict[str, RunResult]
    checks: List[Dict[str, Any]] = field(default_factory=list)
    plots: List[Path] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(c["passed"] for c in self.checks)

    def table(self) -> str:
        return M.format_comparison(self.scenario.experiment, {k: r.metrics for k, r in self.runs.items()})


class _Monitor:
    """The harness's view of the run: its clock, the daemon's status, the valve bridge.

    Wall clock: on the bus (LCM). Sim clock (follow: the recorder's log): off the
    bus — every member of the multicast group receives every datagram of the
    lockstep, ~5 per tick, and a Python listener among them cost the lockstep
    more CPU than the daemon's control law (docs/TIME.md). The recorder's log
    holds the same messages once the recorder has them: the run's time is the
    newest clock it acknowledged, the statuses are read as the log grows."""

    def __init__(self, url: str, clock: str, valves: bool = False, follow: Optional[Path] = None):
        self.clock = clock
        self.sim_utime: Optional[int] = None  # sim: the newest clock the recorder acknowledged
        self.utime0 = 0  # the run's start on its clock [µs] (wall: set when the plant starts)
        self.status = None
        self.statuses = 0
        self.transitions: Dict[tuple, Any] = {}
        self.new_transitions: List[Any] = []
        self.wall_start: Optional[float] = None
        self.valve_state = None  # the bridge's last SOFTARM_VALVE_STATE (runs through the valve chain)
        self.valve_states = 0
        self.lcm = None
        self._subs: List[Any] = []
        self._tail = _LogTail(follow) if follow is not None else None
        if self._tail is not None:
            return
        import lcm

        self.lcm = lcm.LCM(url)
        self._subs = [self.lcm.subscribe("SOFTARM_STATUS", lambda _c, data: self._on_status(data))]
        if valves:
            self._subs.append(self.lcm.subscribe("SOFTARM_VALVE_STATE", lambda _c, data: self._on_valve_state(data)))

    def _on_status(self, data: bytes):
        from softarm.controller_status_t import controller_status_t

        s = controller_status_t.decode(data)
        self.status = s
        self.statuses += 1
        for tr in s.transitions:
            key = (tr.utime, tr.from_state, tr.to_state, tr.reason)
            if key not in self.transitions:
                self.transitions[key] = tr
                self.new_transitions.append(tr)
        return s

    def _on_statuses(self, batch: List[bytes]) -> None:
        """The statuses the log grew by: the newest is decoded (a Python decode
        costs more than the rest of following the run); the others only if it
        does not show every transition since the last one decoded (each status
        carries the 16 most recent)."""
        if not batch:
            return
        seen = self.status.transitions_total if self.status is not None else 0
        self.statuses += len(batch) - 1
        newest = self._on_status(batch[-1])
        if newest.transitions_total - seen > newest.num_transitions:
            self.statuses -= len(batch)
            for data in batch:
                self._on_status(data)
            self.new_transitions.sort(key=lambda tr: tr.utime)

    def _on_ack(self, data: bytes) -> None:
        from softarm.recorder_ack_t import recorder_ack_t

        utime = recorder_ack_t.decode(data).utime
        if self.sim_utime is None or utime > self.sim_utime:
            self.sim_utime = utime

    def _on_valve_state(self, data: bytes) -> None:
        from softarm.valve_state_t import valve_state_t

        self.valve_state = valve_state_t.decode(data)
        self.valve_states += 1

    def now(self) -> Optional[float]:
        """The run's time [s]: the sim clock (as far as the recorder has it), or wall
        seconds since the plant started."""
        if self.clock == "sim":
            return None if self.sim_utime is None else self.sim_utime * 1e-6
        return None if self.wall_start is None else time.monotonic() - self.wall_start

    def pump(self, timeout: float, limit: int = 500) -> None:
        if self._tail is not None:
            time.sleep(timeout)
            events = self._tail.read()
            self._on_statuses([data for channel, data in events if channel == b"SOFTARM_STATUS"])
            acks = [data for channel, data in events if channel == b"SOFTARM_RECORDER_ACK"]
            if acks:
                self._on_ack(acks[-1])
            return
        fd = self.lcm.fileno()
        handled = 0
        wait = timeout
        while handled < limit and select.select([fd], [], [], wait)[0]:
            self.lcm.handle()
            handled += 1
            wait = 0.0

    def seconds(self, utime: int) -> float:
        """A message's utime as seconds since the run's start."""
        return (utime - self.utime0) * 1e-6

    def close(self) -> None:
        if self._tail is not None:
            self._tail.close()
        for s in self._subs:
            self.lcm.unsubscribe(s)
        self._subs.clear()
        self.lcm = None


class _LogTail:
    """The events of an LCM log another process is writing, as they come: each
    read() returns (channel, data) of the complete events appended since the last."""


    def __init__(self, path: Path):
        self.path = Path(path)
        self._file = None
        self._pending = b""

    def read(self) -> List[tuple]:
        if self._file is None:
            try:
                self._file = open(self.path, "rb")
            except FileNotFoundError:
                return []
        buf = self._pending + self._file.read()
        out, at, header = [], 0, LCM_HEADER
        while len(buf) - at >= header.size:
            sync, _, _, channel_len, data_len = header.unpack_from(buf, at)
            if sync != LCM_SYNC:
                raise HarnessError(f"{self.path}: not an LCM log at byte {self._file.tell() - len(buf) + at}")
            end = at + header.size + channel_len + data_len
            if end > len(buf):
                break  # the rest of this event is still in the recorder's buffer
            start = at + header.size
            out.append((buf[start:start + channel_len], buf[start + channel_len:end]))
            at = end
        self._pending = buf[at:]
        return out

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def _timestamp() -> str:
    return datetime.now().strftime("%Y%m%d-%H%M%S")


class Harness:
    """Runs scenarios. progress: called with one line per phase (default: print)."""

    def __init__(self, out_root: Union[str, Path, None] = None, progress: Callable[[str], None] = print,
                 network_mode: str = "auto", plots: bool = True, grace: float = 3.0,
                 progress_every: float = 5.0, host_url: Optional[str] = None, sim_links: bool = True):
        """sim_links: in sim runs, the lockstep's round trips go over socket
        pairs (the plant's --sim-link-fd and --recorder-link-fd; docs/TIME.md);
        False: over LCM alone, as processes started by hand run it."""
        self.sim_links = sim_links
        self.out_root = Path(out_root) if out_root is not None else None
        self.say = progress
        self.network_mode = network_mode
        self.host_url = host_url
        self.plots = plots
        self.grace = grace
        self.progress_every = progress_every
        self.last_supervisor: Optional[Supervisor] = None
        self.started: List[ProcessId] = []  # every process any run started (to check none is left)

    # -- the scenario -------------------------------------------------------------------------
    def run(self, scenario: Union[Scenario, str, Path], directory: Optional[Path] = None,
            only: Optional[Sequence[str]] = None) -> ScenarioResult:
        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario)
        runs = [r for r in scenario.runs if only is None or r.name in only]
        if directory is None:
            root = self.out_root or (paths.repo_root() / "runs")
            directory = root / f"{_timestamp()}-{scenario.name}"
            k = 1
            while directory.exists():
                k += 1
                directory = root / f"{_timestamp()}-{scenario.name}-{k}"
        directory = Path(directory)
        # Everything that can be checked is checked before the first process starts.
        prepared = [prepare_run(scenario, r, directory / r.name) for r in runs]
        binaries = {
            "plant": paths.binary("softarm-plant"),
            "controller": paths.binary("softarm-controller"),
            "recorder": paths.binary("softarm-recorder"),
            "logger": paths.system_program("lcm-logger", "liblcm-bin"),
        }
        if any(p.valves is not None for p in prepared):
            binaries["valves"] = paths.binary("softarm-valves")
        result = ScenarioResult(scenario, directory, {})
        for p in prepared:
            result.runs[p.run.name] = self.run_prepared(p, binaries)
        conclude(result, prepared, self.plots)
        return result

    # -- one run ------------------------------------------------------------------------------
    def run_prepared(self, p: PreparedRun, binaries: Dict[str, Path]) -> RunResult:
        label = f"{p.scenario.name}/{p.run.name}"
        log_path = p.directory / f"{p.scenario.name}-{p.run.name}.lcmlog"
        started = time.monotonic()
        try:
            description, sim_end = self._execute(p, binaries, log_path, label)
        except BaseException as e:
            (p.directory / "error.txt").write_text(f"{type(e).__name__}: {e}\n")
            raise
        wall = time.monotonic() - started
        interrupt.check()  # an interrupted run is never evaluated
        result = RunResult(p.run.name, p.directory, log_path, description, wall, sim_end)
        if p.scenario.clock == "sim":
            missing = check_complete(log_path, _plant_log(log_path))
            if missing:
                raise HarnessError(f"{label}: the bus log {log_path} is incomplete: " + "; ".join(missing))
        analysis = analyze(log_path, p.scenario.experiment, p.scenario.window, p.controller_config,
                           p.plant_config, p.directory, p.run.name, plots=self.plots,
                           sent_tasks=[t.message for t in p.messages] if p.scenario.clock == "wall" else None)
        lost, kept = analysis.log.missing_plant_states, len(analysis.log.truth_seq)
        tasks_lost = analysis.metrics["tasks_not_in_log"]
        if lost or tasks_lost:
            self.say(f"[{label}] note: lcm-logger missed {lost} of {kept} plant states"
                     + (f" and {tasks_lost} task(s)" if tasks_lost else "")
                     + f" (wall clock: it is outside any lockstep); the metrics use the plant's own log "
                     f"({_plant_log(log_path).name})")
        analysis.metrics.update({"network": description, "wall_seconds": wall, "sim_seconds": sim_end,
                                 "clock": p.scenario.clock, "seed": p.run.seed,
                                 "valves": p.run.valves or "direct"})
        if p.valves is not None:
            analysis.metrics["valve_bridge_counters"] = p.valve_counters
        write_json(p.directory / "metrics.json", analysis.metrics)
        result.analysis = analysis
        return result

    def _execute(self, p: PreparedRun, binaries: Dict[str, Path], log_path: Path, label: str):
        say = lambda text: self.say(f"[{label}] {text}")  # noqa: E731
        # The logger writes to memory (tmpfs) while the run lasts: a write-back
        # stall of the disk blocks it for 100+ ms (its flush holds the lock its
        # receive path needs) and the messages of that moment are lost. The
        # file moves into the run directory afterwards, also when the run fails.
        staging = Path(tempfile.mkdtemp(prefix=f"softarm-log-{os.getpid()}-", dir=_memory_dir()))
        live = staging / log_path.name
        try:
            return self._execute_in_network(p, binaries, live, label, say)
        finally:
            for f in (live, _plant_log(live)):
                if f.exists():
                    shutil.move(str(f), str(log_path.parent / f.name))
            shutil.rmtree(staging, ignore_errors=True)

    def _execute_in_network(self, p: PreparedRun, binaries: Dict[str, Path], log_path: Path, label: str,
                            say) -> tuple:
        with network(self.network_mode, self.host_url) as net:
            say(f"network: {net.description}")
            monitor: Optional[_Monitor] = None
            sender = None
            with Supervisor(p.directory, self.grace, on_start=self.started.append) as sup:
                self.last_supervisor = sup
                try:
                    follow = log_path if p.scenario.clock == "sim" else None  # the recorder's log
                    monitor = _Monitor(_with_receive_buffer(net.url), p.scenario.clock, p.valves is not None, follow)
                    if p.scenario.clock == "wall":
                        # Wall clock: tasks go out through softarm.client (stamped on the
                        # daemon's clock, confirmed by id, re-sent if lost); sim: in the lockstep.
                        from softarm.client import Client

                        sender = Client(_with_receive_buffer(net.url), timeout=10.0)
                    sim_end = self._supervise(p, binaries, log_path, net.url, sup, monitor, say, sender)
                    return net.description, sim_end
                finally:
                    if sender is not None:
                        sender.close()
                    if monitor is not None:
                        monitor.close()

    def _supervise(self, p: PreparedRun, binaries, log_path: Path, url: str, sup: Supervisor,
                   monitor: _Monitor, say, sender=None) -> float:
        """Runs the processes of one run to the plant's end; returns the simulated seconds."""
        scenario, run = p.scenario, p.run
        sim = scenario.clock == "sim"
        plant_log = _plant_log(log_path)
        deadline = time.monotonic() + scenario.wall_timeout

        def failed(what: str, child) -> HarnessError:
            rc = child.returncode()
            state = f"exited with code {rc}" if rc is not None else "is still running"
            return HarnessError(f"{p.scenario.name}/{run.name}: {what}: {child.name} {state}; its stderr "
                                f"({child.stderr_path}):\n{child.stderr_tail(12)}")

        def wait_ready(child, line: str, timeout: float, what: str) -> None:
            end = time.monotonic() + timeout
            while line not in child.stderr():
                if not child.running():
                    raise failed(f"the {what} did not start", child)
                if time.monotonic() > end:
                    raise failed(f"the {what} did not report ready within {timeout:g} s", child)
                time.sleep(0.01)

        # The recorder. sim: softarm-recorder, pacing the lockstep (the plant
        # sends clock k once the recorder has acknowledged clock k -
        # RECORDER_WINDOW), so no more than that window is ever in flight to
        # it: the log is complete whatever the load. It is not on the
        # lockstep's critical path: SCHED_BATCH, not SCHED_FIFO (each of its
        # wake-ups preempted the plant or the daemon). wall: lcm-logger (no lockstep to take
        # part in); under SCHED_FIFO where permitted, -q (its once-a-second
        # summary line on disk stalled it).
        # Its acks reach the plant over a socket pair (--ack-link-fd /
        # --recorder-link-fd), and on the bus, for its log.
        ack_link = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET) if sim and self.sim_links else None
        if sim:
            argv = [binaries["recorder"], f"--lcm-url={_with_receive_buffer(url)}", "--output", log_path, "--ack",
                    "--ack-every", str(RECORDER_ACK_EVERY)]
            try:
                recorder = sup.start("softarm-recorder",
                                     argv + ([f"--ack-link-fd={ack_link[0].fileno()}"] if ack_link else []),
                                     stop_signal=signal.SIGINT, batch=True,
                                     pass_fds=[ack_link[0].fileno()] if ack_link else ())
            finally:
                if ack_link:
                    ack_link[0].close()  # the recorder's end is the recorder's now
            wait_ready(recorder, "softarm-recorder: recording", 10.0, "recorder")
        else:
            recorder = sup.start("lcm-logger", [binaries["logger"], "-q", f"--lcm-url={_with_receive_buffer(url)}",
                                                log_path], stop_signal=signal.SIGINT, fifo_priority=5)
            if not wait_for_file(log_path, 10.0, alive=recorder.running):
                raise failed("the logger did not open its log", recorder)
            if not recorder.realtime:
                say("warning: lcm-logger runs without real-time priority (SCHED_FIFO not permitted): the "
                    "log may miss messages (metrics.json counts missing plant states)")
        chain = None
        if p.valves is not None:
            chain = self._start_valve_chain(p, binaries, url, sup, monitor, failed, say)
        # Wall clock: the loop and the plant keep their deadlines on a busy
        # machine under SCHED_FIFO (where permitted; the sim lockstep needs none).
        # sim: the lockstep's round trip goes over a socket pair between the
        # plant and the daemon (--sim-link-fd, cpp/apps/common/sim_link.hpp),
        # 2 wake-ups a tick instead of LCM's 4; everything is on the bus too.
        link = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET) if sim and self.sim_links else None
        try:
            controller_argv = [binaries["controller"], "--config", p.controller_config, "--clock", scenario.clock,
                               "--lcm-url", url]
            if link:
                controller_argv.append(f"--sim-link-fd={link[0].fileno()}")
            controller = sup.start("softarm-controller", controller_argv, fifo_priority=None if sim else 20,
                                   pass_fds=[link[0].fileno()] if link else ())
            if link:
                link[0].close()  # the daemon's end is the daemon's now
            # It prints this line once its LCM subscriptions are made.
            wait_ready(controller, f"softarm-controller: {scenario.clock} clock", 15.0, "controller")
            # The plant also records what it publishes and the commands it applies
            # (--log): the reference the bus log is checked against.
            plant_argv = [binaries["plant"], "--config", p.plant_config, "--clock", scenario.clock, "--lcm-url",
                          url, "--duration", repr(scenario.duration), "--seed", str(run.seed), "--expect-segments",
                          str(p.n), "--log", plant_log]
            if sim:
                schedule = write_task_schedule(p.directory / "tasks.lcmlog", p.messages)
                plant_argv += ["--tasks", schedule, "--recorder", "--recorder-window", str(RECORDER_WINDOW)]
            if link:
                plant_argv += [f"--sim-link-fd={link[1].fileno()}", f"--recorder-link-fd={ack_link[1].fileno()}"]
            plant = sup.start("softarm-plant", plant_argv, fifo_priority=None if sim else 10,
                              pass_fds=[link[1].fileno(), ack_link[1].fileno()] if link else ())
        finally:
            for pair in (link, ack_link):
                for end in pair or ():
                    end.close()
        monitor.wall_start = time.monotonic()
        if not sim:
            monitor.utime0 = int(time.time() * 1e6)
        say(f"started {recorder.name}, softarm-controller{' (watching the valve bridge)' if chain else ''} and "
            f"softarm-plant ({scenario.clock} clock, {scenario.duration:g} s, seed {run.seed})")
        pending = [] if sim else list(p.messages)
        posted: List[tuple] = []  # wall: (PlannedTask, softarm.client PendingTask) not yet answered
        # sim: each task is reported once the recorder has its tick (it rides in that clock).
        riding = [(_tick_time(t.at, p.rate), t.label) for t in p.messages if t.label] if sim else []

        def report_tasks(upto: Optional[float]) -> None:
            while riding and upto is not None and upto >= riding[0][0]:
                say(f"t = {riding[0][0]:6.2f} s  task {riding.pop(0)[1]}")

        next_progress = self.progress_every
        wall0 = time.monotonic()
        while True:
            monitor.pump(0.02)
            interrupt.check()
            now = monitor.now()
            report_tasks(now)
            for tr in monitor.new_transitions:
                report_tasks(monitor.seconds(tr.utime))  # a task before the transition it caused
                say(f"t = {monitor.seconds(tr.utime):6.2f} s  {STATE_NAMES.get(tr.from_state, tr.from_state)} -> "
                    f"{STATE_NAMES.get(tr.to_state, tr.to_state)} ({tr.reason})")
            monitor.new_transitions.clear()
            status = monitor.status
            estimate_ok = (status is not None and status.mocap_age < p.mocap_timeout and status.state != 4)
            while (pending and now is not None and now >= pending[0].at
                   and (estimate_ok or not _needs_estimate(pending[0]))):
                task = pending.pop(0)
                posted.append((task, _post(sender, task, p)))  # stamped on the daemon's (realtime) clock
                if task.label:
                    say(f"t = {now:6.2f} s  task {task.label}")
            for task, post in [x for x in posted if x[1].done]:
                if post.error is not None:
                    say(f"t = {now:6.2f} s  task {task.label or describe(task.message)} ({task.key}) refused "
                        f"by the daemon: {post.error.reason}")
                sender.forget(post)
            posted = [x for x in posted if not x[1].done]
            if now is not None and now >= next_progress and self.progress_every > 0:
                say(f"t = {now:6.2f} s  ({time.monotonic() - wall0:.1f} s wall)")
                next_progress += self.progress_every
            if not plant.running():
                break
            for child in (controller, recorder, *(chain or ())):
                if not child.running():
                    raise failed("stopped during the run", child)
            if time.monotonic() > deadline:
                raise HarnessError(f"{scenario.name}/{run.name}: wall timeout: {scenario.wall_timeout:g} s "
                                   f"passed at sim time {now} s of {scenario.duration:g} s "
                                   f"(scenario key wall_timeout)")
        interrupt.check()  # the plant may have ended on the same signal: not a finished run
        rc = plant.returncode()
        if rc != 0:
            raise failed("the plant failed", plant)
        wall = time.monotonic() - wall0
        sim_end = monitor.now() or 0.0
        if pending:
            raise HarnessError(f"{scenario.name}/{run.name}: {len(pending)} task(s) never sent (the first: "
                               f"{pending[0].key} at {pending[0].at:g} s): the controller reported no fresh "
                               f"estimate (last status: {_status_line(monitor.status)})")
        # The recorder writes asynchronously: let it write the last messages.
        _wait_settled(log_path, 0.15, 3.0)
        rc_controller = sup.stop("softarm-controller")
        if chain:
            self._stop_valve_chain(p, chain, sup, monitor, failed, say)
        _wait_settled(log_path, 0.1, 2.0)
        rc_recorder = sup.stop(recorder.name)
        if rc_controller != 0:
            raise HarnessError(f"{scenario.name}/{run.name}: softarm-controller exited with {rc_controller} "
                               f"on SIGTERM:\n{controller.stderr_tail(12)}")
        if sim and rc_recorder != 0:
            raise failed("the recorder failed", recorder)
        loop = lockstep_loop(plant.stderr()) if sim else None
        speed = (f"; the lockstep {loop[0]:g} s in {loop[2]:.2f} s: {loop[0] / loop[2]:.1f}x real time"
                 if loop and loop[2] > 0 else "")
        say(f"done: {scenario.duration:g} s simulated in {wall:.1f} s wall{speed}")
        return scenario.duration if sim else sim_end


    # -- the valve-terminal chain (softarm.chains.valve_terminal) -------------------------------
    def _start_valve_chain(self, p: PreparedRun, binaries, url: str, sup: Supervisor, monitor: _Monitor,
                           failed, say) -> tuple:
        """The emulator, then the bridge; returns both once the bridge exchanges cyclically."""
        from softarm.chains import valve_terminal as chain
        from softarm.valve_state_t import valve_state_t as VS

        port = chain.free_port()
        chain.write_config(p.valves, p.directory, port)
        emulator = sup.start("valve-emulator", chain.emulator_argv(p.valves, port, url), fifo_priority=12)
        if not chain.wait_listening(port, 20.0, emulator.running):
            raise failed(f"the valve-terminal emulator did not listen on 127.0.0.1:{port}", emulator)
        bridge = sup.start("softarm-valves", [binaries["valves"], "--config", p.valves.config_path,
                                              "--lcm-url", url], fifo_priority=18)
        end = time.monotonic() + 15.0
        while monitor.valve_state is None or monitor.valve_state.connection != VS.CONNECTION_RUNNING:
            monitor.pump(0.05)
            interrupt.check()
            if not bridge.running():
                raise failed("the valve bridge did not start", bridge)
            if time.monotonic() > end:
                raise failed("the valve bridge reported no cyclic exchange (SOFTARM_VALVE_STATE, connection "
                             "RUNNING) within 15 s", bridge)
        say(f"valves: softarm-valves ({p.valves.profile}) drives the emulated terminal on 127.0.0.1:{port}; "
            f"the plant takes the terminal's pressures (valve lag {p.valves.time_constant:g} s, once)")
        return emulator, bridge

    def _stop_valve_chain(self, p: PreparedRun, chain: tuple, sup: Supervisor, monitor: _Monitor,
                          failed, say) -> None:
        """The bridge first (SIGTERM: vent, the profile's shut-down sequence, exit 0), then the terminal."""
        emulator, bridge = chain
        monitor.pump(0.05)
        last = monitor.valve_state
        rc_bridge = sup.stop("softarm-valves")
        rc_emulator = sup.stop("valve-emulator")
        if rc_bridge != 0:
            raise failed(f"softarm-valves exited with {rc_bridge} on SIGTERM", bridge)
        if rc_emulator != 0:
            raise failed(f"the valve-terminal emulator exited with {rc_emulator} on SIGTERM", emulator)
        if last is not None:
            counters = dict(zip(last.counter_names, last.counter_values))
            p.valve_counters = counters
            shown = ", ".join(f"{k} {v}" for k, v in counters.items() if v)
            say(f"valves: {monitor.valve_states} states from the bridge; its counters: {shown or 'all zero'}")


def conclude(result: ScenarioResult, prepared: List[PreparedRun], plots: bool = True,
             extra: Optional[Dict[str, Any]] = None) -> None:
    """The scenario's acceptance over the runs it ran (a comparison needs both
    of its runs), the comparison plot, metrics.json and table.txt."""
    scenario = result.scenario
    runs = {k: r.metrics for k, r in result.runs.items()}
    epsilon = prepared[0].contact.epsilon if prepared else None
    names = set(runs)
    acceptance = dict(scenario.acceptance)
    if "E_reduction" in acceptance and not {acceptance["E_reduction"]["baseline"],
                                            acceptance["E_reduction"]["improved"]} <= names:
        del acceptance["E_reduction"]  # a partial run (only=...) cannot compare
    if "E_within" in acceptance:
        within = acceptance["E_within"]
        compared = [r for r in within["runs"] if r in names]
        if within["reference"] not in names or not compared:
            del acceptance["E_within"]
        else:
            acceptance["E_within"] = {**within, "runs": compared}
    result.checks = M.check_acceptance(scenario.experiment, acceptance, runs,
                                       epsilon if scenario.experiment == "surface" else None)
    if plots and scenario.experiment == "curvature" and len(result.runs) > 1:
        from softarm.plots import plot_curvature

        result.plots.append(plot_curvature(
            {k: (r.analysis.log, r.metrics) for k, r in result.runs.items()},
            result.directory / "comparison.png"))
    write_json(result.directory / "metrics.json", {
        "scenario": scenario.name,
        "scenario_file": str(scenario.path),
        "experiment": scenario.experiment,
        **(extra or {}),
        "runs": runs,
        "checks": result.checks,
        "passed": result.passed,
    })
    (result.directory / "table.txt").write_text(result.table() + "\n\n" + M.format_checks(result.checks) + "\n")


def _post(sender, task, p: PreparedRun):
    """A wall-clock run's task, sent with its own id through the client (HarnessError if
    no daemon reports)."""
    from softarm.client import NoDaemon

    try:
        return sender.post(task.message, task_id=task.message.id)
    except NoDaemon as e:
        raise HarnessError(f"{p.scenario.name}/{p.run.name}: task {task.key}: {e}") from None


_LOCKSTEP_LINE = re.compile(r"sim clock stopped at ([0-9.]+) s after (\d+) ticks in ([0-9.]+) s wall")


def lockstep_loop(plant_stderr: str) -> Optional[tuple]:
    """(simulated s, ticks, wall s) of softarm-plant's sim-clock loop — its own
    timing, start-up and the evaluation not in it — from its last report, or None."""
    m = None
    for m in _LOCKSTEP_LINE.finditer(plant_stderr):
        pass
    return (float(m.group(1)), int(m.group(2)), float(m.group(3))) if m else None


def write_task_schedule(path: Path, tasks: Sequence[Any]) -> Path:
    """The plant's --tasks file: each task_command_t at its scenario time (the
    event's timestamp, µs), in time order."""
    import lcm

    log = lcm.EventLog(str(path), "w", overwrite=True)
    try:
        for t in tasks:
            log.write_event(int(round(t.at * 1e6)), "SOFTARM_TASK", t.message.encode())
    finally:
        log.close()
    return path


# sim: the plant runs up to RECORDER_WINDOW ticks ahead of the recorder's last
# ack, which comes every RECORDER_ACK_EVERY clocks (and for the last one):
# at most 65 ticks (~350 datagrams, ~100 kB) in flight to the recorder, far
# inside its socket buffer (_with_receive_buffer) and LCM's receive ring (1 MB,
# 2000 buffers), and the plant waits for the recorder only when it is that far
# behind — the lockstep is paced to what it records.
RECORDER_WINDOW = 64
RECORDER_ACK_EVERY = 16


def _tick_time(at: float, rate: float) -> float:
    """The time [s] of the tick a task at `at` rides in: round(t / period), as the
    plant computes it from the schedule's µs stamps (round half up)."""
    period_ns = int(round(1e9 / rate))
    tick = (int(round(at * 1e6)) * 1000 + period_ns // 2) // period_ns
    return tick * period_ns * 1e-9


# Channels the plant publishes (and records in its own log) in sim mode.
_PLANT_CHANNELS = ("SOFTARM_SIM_CLOCK", "SOFTARM_MOCAP", "SOFTARM_CONTACT", "SOFTARM_PLANT_STATE")


def check_complete(bus_log: Path, plant_log: Path) -> List[str]:
    """What the bus log of a sim run lacks against the plant's own record: every
    message the plant published (per channel, in order, byte for byte) and every
    valve command it applied. Empty when complete."""
    import lcm

    def by_channel(path: Path) -> Dict[str, List[bytes]]:
        out: Dict[str, List[bytes]] = {}
        for e in lcm.EventLog(str(path), "r"):
            out.setdefault(e.channel, []).append(e.data)
        return out

    bus, plant = by_channel(bus_log), by_channel(plant_log)
    problems = []
    for channel in _PLANT_CHANNELS:
        sent = plant.get(channel, [])
        heard = bus.get(channel, [])
        if channel == "SOFTARM_SIM_CLOCK":
            # A clock re-sent while unanswered is on the bus, not in the plant's log.
            heard = [d for i, d in enumerate(heard) if i == 0 or d != heard[i - 1]]
        if heard != sent:
            lost = len(sent) - len(heard)
            problems.append(f"{channel}: {len(heard)} messages on the bus, the plant published {len(sent)}"
                            + (f" ({lost} missing)" if lost > 0 else " (payloads differ)"))
    applied = plant.get("SOFTARM_VALVE_CMD", [])
    commands = set(bus.get("SOFTARM_VALVE_CMD", []))
    absent = sum(1 for c in applied if c not in commands)
    if absent:
        problems.append(f"SOFTARM_VALVE_CMD: {absent} of the {len(applied)} commands the plant applied are missing")
    statuses = bus.get("SOFTARM_STATUS", [])
    if not statuses:
        problems.append("SOFTARM_STATUS: no status at all")
    else:
        # In sim the daemon publishes at exact multiples of its status period
        # (the last status, at shutdown, may repeat a time): a longer gap is a loss.
        from softarm.controller_status_t import controller_status_t

        utimes = sorted({controller_status_t.decode(d).utime for d in statuses})
        gaps = [b - a for a, b in zip(utimes, utimes[1:])]
        if gaps:
            period = min(gaps)
            lost = sum(round(g / period) - 1 for g in gaps if g > 1.5 * period)
            if lost:
                problems.append(f"SOFTARM_STATUS: {lost} statuses missing (gaps in the {period} us grid)")
    return problems


def _plant_log(log_path: Path) -> Path:
    """The plant's own log beside the bus log (softarm.logs.plant_log_beside finds it)."""
    return log_path.with_name(log_path.name[:-len(".lcmlog")] + ".plant.lcmlog")


def _memory_dir() -> Optional[str]:
    """/dev/shm when it is a writable tmpfs, else the default temporary directory."""
    shm = Path("/dev/shm")
    return str(shm) if shm.is_dir() and os.access(shm, os.W_OK) else None


def _receive_buffer_limit() -> int:
    try:
        return int(Path("/proc/sys/net/core/rmem_max").read_text())
    except (OSError, ValueError):
        return 2 ** 21


def _with_receive_buffer(url: str) -> str:
    size = max(_receive_buffer_limit(), 2 ** 20)
    return f"{url}{'&' if '?' in url else '?'}recv_buf_size={size}"


def _needs_estimate(task) -> bool:
    """Tasks that start a control mode wait for a fresh estimate (before the first
    mocap frame the controller would fault at once); IDLE and RESET_FAULT do not."""
    from softarm.task_command_t import task_command_t as T

    return task.message.mode not in (T.MODE_IDLE, T.MODE_RESET_FAULT)


def _status_line(status) -> str:
    if status is None:
        return "none received"
    return (f"state {STATE_NAMES.get(status.state, status.state)}, mocap age {status.mocap_age:.3g} s, "
            f"fault {status.fault_reason!r}")


def _wait_settled(path: Path, quiet: float, limit: float) -> None:
    """Until `path` has not grown for `quiet` seconds (at most `limit`)."""
    end = time.monotonic() + limit
    size, since = -1, time.monotonic()
    while time.monotonic() < end:
        now_size = path.stat().st_size if path.exists() else 0
        if now_size != size:
            size, since = now_size, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return
        time.sleep(0.02)


def run_scenario(scenario: Union[Scenario, str, Path], out_root: Union[str, Path, None] = None,
                 **options) -> ScenarioResult:
    """Harness(out_root, **options).run(scenario)."""
    return Harness(out_root, **options).run(scenario)
