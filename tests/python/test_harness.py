"""The harness itself: scenario checking, process lifetime, the CLI, replay, lcm-spy.

- a scenario with a bad value fails with a clear error naming the key, before
  any process starts (Harness.started stays empty);
- a run that fails midway (the plant killed, Ctrl-C, the harness itself
  killed) leaves no process behind;
- the logs replay with the real lcm-logplayer into a listener in the same
  private namespace, byte for byte, and decode with the Python lcm runtime;
- `softarm plot LOG` evaluates a kept log; `softarm spy` refuses clearly
  without a display.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import lcm
import pytest
import yaml

from softarm import paths
from softarm.harness import Harness, HarnessError
from softarm.netns import network
from softarm.processes import Supervisor, still_running
from softarm.scenario import ScenarioError, load_scenario

from harness_support import REPO, SCENARIOS, require_binaries, scenario_copy


_scenario_copy = scenario_copy


def _short(doc, duration=2.0):
    doc["duration"] = duration
    doc["runs"] = doc["runs"][:1]
    doc["acceptance"] = {}
    return doc


# ---- bad scenarios: one clear error, no process -----------------------------------------------------
def _set(path, value):
    def edit(doc):
        node = doc
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = value
    return edit


def _del(path):
    def edit(doc):
        node = doc
        for part in path[:-1]:
            node = node[part]
        del node[path[-1]]
    return edit


BAD = [
    ("surface_following", _set(["duration"], -1.0), "duration: must be in (0, 3600], got -1"),
    ("surface_following", _set(["clock"], "fast"), "clock: must be one of sim, wall, got 'fast'"),
    ("surface_following", _set(["runs", 0, "tasks", 0, "surface"], 7), "runs[0].tasks[0].surface: must be"),
    ("surface_following", _set(["runs", 0, "tasks", 0, "surface"], "moon"),
     "runs[0].tasks[0].surface: 'moon' is not a surface of the controller config"),
    ("surface_following", _set(["runs", 1, "tasks", 0, "x_target"], [0.3]),
     "runs[1].tasks[0].x_target: has 1 entries, expected 2"),
    ("surface_following", _set(["runs", 1, "tasks", 0, "x_target"], [3.0, 0.12]),
     "runs[1].tasks[0]: the controller would reject this task at 0.2 s: impedance target out of reach"),
    ("surface_following", _set(["controller_overrides"], {"controller.impedance.dampingg": [1.0, 1.0]}),
     "controller_overrides.controller.impedance.dampingg: "),
    ("surface_following", _set(["controller_overrides"], {"controller.filter.zeta": -1.0}),
     "controller.filter.zeta"),
    ("surface_following", _set(["runs", 0, "plant_overrides"], {"plant.mocap.dropout": 1.5}),
     "plant.mocap.dropout: must be in [0, 1], got 1.5"),
    ("surface_following", _set(["runs", 0, "plant_surfaces"], ["lake"]),
     "runs[0].plant_surfaces[0]: 'lake' is not a surface of"),
    ("surface_following", _set(["acceptance", "arrive_whithin"], 3.0), "acceptance.arrive_whithin: unknown key"),
    ("identification_pulses", _set(["runs", 0, "tasks", 0, "amplitude"], "forty"),
     "runs[0].tasks[0].amplitude: must be a number (or arithmetic of numbers and pi), got 'forty'"),
    ("identification_pulses", _set(["runs", 0, "tasks", 0, "amplitude"], 400.0),
     "runs[0].tasks[0]: the controller would reject this task at 0.2 s: pressure task outside [p_min, p_max]"),
    ("identification_pulses", _set(["runs", 0, "tasks", 0, "segments"], [1, 6]),
     "runs[0].tasks[0].segments[1]: segment 6, the arm has 5"),
    ("identification_pulses", _set(["runs", 0, "tasks", 0, "width"], 5.0),
     "runs[0].tasks[0]: its pulses end at"),
    ("identification_pulses", _set(["runs", 0, "tasks", 0, "count"], 2.5), "runs[0].tasks[0].count: must be an integer"),
    ("curvature_tracking", _del(["metrics"]), "metrics.window: is missing"),
    ("curvature_tracking", _set(["metrics", "window"], [3.0, 20.0]), "metrics.window: ends at 20 s"),
    ("curvature_tracking", _set(["runs", 1, "tasks", 0, "offset"], "pi/"), "runs[1].tasks[0].offset: must be a number"),
    ("curvature_tracking", _set(["runs", 1, "tasks", 0, "amplitude"], 4.0),
     "runs[1].tasks[0]: the controller would reject this task at 0.2 s: reference beyond curvature_limit"),
    ("curvature_tracking", _set(["acceptance", "E_reduction", "improved"], "with_integrall"),
     "acceptance.E_reduction.improved: must be one of without_integral, with_integral"),
    ("curvature_tracking", _set(["runs", 0, "tasks", 0, "colour"], "red"), "runs[0].tasks[0].colour: unknown key"),
    ("valve_terminal", _set(["runs", 1, "valves"], "festo_vtm"),
     "runs[1].valves: must be one of festo_cpx, festo_vtem, generic, got 'festo_vtm'"),
    ("valve_terminal", _set(["clock"], "sim"), "runs[1].valves: the valve chain runs on the wall clock"),
    ("valve_terminal", _del(["valve_bridge"]), "valve_bridge: is missing: run 'festo_cpx' drives the valves"),
    ("valve_terminal", _set(["acceptance", "E_within", "runs"], ["direct"]),
     "acceptance.E_within.runs[0]: must be a run other than the reference"),
    ("valve_terminal", _set(["acceptance", "E_within", "fraction"], 0.0), "acceptance.E_within.fraction: must be in (0"),
]


@pytest.mark.parametrize("name,edit,message", BAD, ids=[m.split(":")[0] for _, _, m in BAD])
def test_bad_scenario_is_a_clear_error_before_any_process(tmp_path, name, edit, message):
    path = _scenario_copy(tmp_path, name, edit)
    harness = Harness(tmp_path / "runs", progress=lambda line: None)
    with pytest.raises(ScenarioError) as err:
        harness.run(path)
    text = str(err.value)
    assert message in text, text
    assert text.startswith(str(path.resolve())), text
    assert "\n" not in text
    assert harness.started == [], "no process may start for a bad scenario"
    assert not list((tmp_path / "runs").rglob("*.lcmlog"))


def test_cli_run_of_a_bad_scenario_exits_2_naming_the_key(tmp_path):
    path = _scenario_copy(tmp_path, "surface_following", _set(["seed"], "x"))
    done = subprocess.run([sys.executable, "-m", "softarm.cli", "run", str(path), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done
    assert "seed: must be an integer, got 'x'" in done.stderr
    assert done.stderr.count("\n") == 1


def test_shipped_scenarios_load():
    names = sorted(p.stem for p in SCENARIOS.glob("*.yaml"))
    assert {"curvature_tracking", "surface_following", "identification_pulses", "valve_terminal"} <= set(names)
    for name in names:
        s = load_scenario(SCENARIOS / f"{name}.yaml")
        # The valve chain runs on the wall clock (the bridge and the terminal have no
        # simulated time); every other shipped scenario is in the lockstep.
        assert s.clock == ("wall" if name == "valve_terminal" else "sim") and s.runs


# ---- no process left behind ----------------------------------------------------------------------------
def _children_of_self():
    kids = set()
    for task in os.listdir("/proc/self/task"):
        try:
            kids |= set(Path(f"/proc/self/task/{task}/children").read_text().split())
        except OSError:
            pass
    return kids


def _processes_mentioning(text: str):
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in cmdline:
            found.append((int(pid), cmdline))
    return found


def test_no_process_left_when_the_plant_dies_midway(tmp_path):
    require_binaries()
    path = _scenario_copy(tmp_path, "surface_following", _short)
    harness = Harness(tmp_path / "runs", plots=False)
    killed = []

    def progress(line):
        if " task " in line and not killed:  # the run is under way: the plant dies
            plant = harness.last_supervisor["softarm-plant"]
            os.kill(plant.pid, signal.SIGKILL)
            killed.append(plant.pid)

    harness.say = progress
    before = _children_of_self()
    with pytest.raises(HarnessError) as err:
        harness.run(path)
    assert killed
    assert "the plant failed: softarm-plant exited with code -9" in str(err.value)
    assert len(harness.started) == 3
    assert still_running(harness.started) == []
    assert _children_of_self() <= before
    assert (tmp_path / "runs").rglob("error.txt")


def test_no_process_left_after_ctrl_c_in_the_harness(tmp_path):
    require_binaries()
    path = _scenario_copy(tmp_path, "surface_following", _short)

    def progress(line):
        if "APPROACHING" in line:
            raise KeyboardInterrupt

    harness = Harness(tmp_path / "runs", plots=False, progress=progress)
    with pytest.raises(KeyboardInterrupt):
        harness.run(path)
    assert len(harness.started) == 3
    assert still_running(harness.started) == []


def _start_cli(tmp_path, path, until=" task "):
    """`softarm run` of `path`, returned once it printed a line containing `until`."""
    proc = subprocess.Popen([sys.executable, "-u", "-m", "softarm.cli", "run", str(path), "--out",
                             str(tmp_path / "out"), "--no-plots"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    lines = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if select.select([proc.stdout], [], [], 1.0)[0]:
            line = proc.stdout.readline()
            lines.append(line)
            if until in line:
                return proc, lines
        if proc.poll() is not None:
            break
    proc.kill()
    pytest.fail(f"the run did not reach {until!r}: {lines} {proc.stderr.read()}")


def _wait_none_left(marker: str, timeout: float):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        left = _processes_mentioning(marker)
        if not left:
            return []
        time.sleep(0.05)
    return _processes_mentioning(marker)


# At start-up (the network is up, the processes starting) and running (a task was
# taken): always 130. (Once the plant is done, the moment is too short to hit
# from outside: test_a_signal_once_the_plant_is_done_is_never_evaluated.)
@pytest.mark.parametrize("moment, duration, sig", [("network:", 30.0, signal.SIGINT),
                                                    (" task ", 30.0, signal.SIGINT),
                                                    (" task ", 30.0, signal.SIGTERM)])
def test_cli_sigint_stops_every_process_and_exits_130(tmp_path, moment, duration, sig):
    require_binaries()
    path = _scenario_copy(tmp_path, "surface_following", lambda d: _short(d, duration))
    proc, _ = _start_cli(tmp_path, path, until=moment)
    os.kill(proc.pid, sig)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, (out, err)
    assert "interrupted: every process of the run was stopped" in err
    # Before exiting it stopped and waited for all: none is left at all.
    assert _processes_mentioning(str(tmp_path / "out")) == []
    assert _processes_mentioning(f"softarm-log-{proc.pid}-") == []


def test_a_signal_once_the_plant_is_done_is_never_evaluated(tmp_path):
    """SIGINT between the end of the run's processes and its evaluation, delivered at
    that very moment (from the harness's "done:" line, to this process, under the CLI's
    signal handling): KeyboardInterrupt, and no metrics of a run the operator stopped.
    From outside the window is a few ms wide (the evaluation of a short run is fast)."""
    require_binaries()
    from softarm import interrupt

    path = _scenario_copy(tmp_path, "surface_following", lambda d: _short(d, 0.6))
    seen = []

    def progress(line):
        seen.append(line)
        if "] done:" in line:
            os.kill(os.getpid(), signal.SIGINT)

    try:
        with interrupt.handling():
            harness = Harness(tmp_path / "runs", plots=False, progress=progress)
            with pytest.raises(KeyboardInterrupt):
                harness.run(path)
            assert interrupt.interrupted()
    finally:
        # The signal stays remembered after handling() (the CLI reads it there);
        # a new handling() forgets it, for the tests that follow in this process.
        with interrupt.handling():
            pass
    assert any("] done:" in line for line in seen), seen
    assert still_running(harness.started) == []
    assert not list((tmp_path / "runs").rglob("metrics.json"))


def test_the_children_die_with_a_killed_harness(tmp_path):
    require_binaries()
    path = _scenario_copy(tmp_path, "surface_following", lambda d: _short(d, 30.0))
    proc, _ = _start_cli(tmp_path, path)
    running = [p for p in _processes_mentioning(str(tmp_path / "out")) if p[0] != proc.pid]
    assert len(running) == 2, running  # the plant and the daemon (the logger writes to /dev/shm)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    # PR_SET_PDEATHSIG: each child got SIGTERM when the harness died.
    assert _wait_none_left(str(tmp_path / "out"), 10.0) == []
    assert _wait_none_left(f"softarm-log-{proc.pid}-", 10.0) == []
    for leftover in Path("/dev/shm").glob(f"softarm-log-{proc.pid}-*"):
        for f in leftover.iterdir():
            f.unlink()
        leftover.rmdir()


def test_supervisor_escalates_to_sigkill_and_reaps(tmp_path):
    with Supervisor(tmp_path, grace=0.3) as sup:
        child = sup.start("stubborn", [sys.executable, "-c",
                                       "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); "
                                       "print('ready', flush=True); time.sleep(60)"])
        deadline = time.monotonic() + 10
        while "ready" not in child.stdout_path.read_text() and time.monotonic() < deadline:
            time.sleep(0.01)
        start = time.monotonic()
        assert sup.stop("stubborn") == -signal.SIGKILL
        assert time.monotonic() - start < 3.0
    assert still_running(sup.process_ids()) == []


# ---- replay with the real lcm-logplayer ----------------------------------------------------------------
@pytest.fixture(scope="module")
def short_log(tmp_path_factory):
    require_binaries()
    tmp = tmp_path_factory.mktemp("short")
    def edit(doc):
        doc.update(duration=2.2, acceptance={})
        doc["runs"][0]["tasks"][0].update(segments=[1, 2], count=1, width=0.4, gap=0.4)  # 0.2 s + 2 × 0.8 s

    path = _scenario_copy(tmp, "identification_pulses", edit)
    result = Harness(tmp / "runs", progress=lambda line: None).run(path)
    return result.runs["pulses"]


def test_log_replays_with_lcm_logplayer_byte_for_byte(short_log, tmp_path):
    logplayer = paths.system_program("lcm-logplayer", "liblcm-bin")
    recorded = [(e.channel, e.data) for e in lcm.EventLog(str(short_log.log), "r")]
    assert len(recorded) > 5000
    with network() as net:
        listener = lcm.LCM(net.url + "&recv_buf_size=4194304")
        heard = []
        sub = listener.subscribe(".*", lambda channel, data: heard.append((channel, data)))
        sub.set_queue_capacity(len(recorded) + 100)
        with Supervisor(tmp_path) as sup:
            player = sup.start("lcm-logplayer", [logplayer, "-s", "0.5", f"--lcm-url={net.url}",
                                                 str(short_log.log)])
            deadline = time.monotonic() + 60
            quiet_since = None
            while time.monotonic() < deadline:
                if select.select([listener.fileno()], [], [], 0.05)[0]:
                    listener.handle()
                    quiet_since = None
                elif not player.running():
                    quiet_since = quiet_since or time.monotonic()
                    if time.monotonic() - quiet_since > 0.5:
                        break
            assert player.returncode() == 0, player.stderr()
        listener.unsubscribe(sub)
        del listener
    # The player publishes every event of the file, in order (LCM_SELF_TEST too).
    assert heard == recorded
    # And they decode with the generated types.
    from softarm.plant_state_t import plant_state_t

    states = [plant_state_t.decode(d) for c, d in heard if c == "SOFTARM_PLANT_STATE"]
    assert [s.seq for s in states] == list(range(states[0].seq, states[0].seq + len(states)))


def test_plot_command_evaluates_a_kept_log(short_log, tmp_path):
    done = subprocess.run([sys.executable, "-m", "softarm.cli", "plot", str(short_log.log), "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "identification.png").stat().st_size > 10_000
    import json

    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["experiment"] == "identification"
    assert metrics == {**metrics, **{k: v for k, v in short_log.metrics.items()
                                      if k in ("segments", "pressure_tasks", "pressure_tasks_applied")}}
    assert "segment 1: pulses, peak |q| [rad]" in done.stdout


# ---- lcm-spy ------------------------------------------------------------------------------------------
def test_spy_without_a_display_says_so_and_fails():
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    done = subprocess.run([sys.executable, "-m", "softarm.cli", "spy"], capture_output=True, text=True,
                          env=env, timeout=60)
    assert done.returncode == 2
    assert "needs a display, but DISPLAY is not set" in done.stdout


def test_spy_command_uses_our_jar_without_debian_launcher():
    from softarm.lcmtypes import JAR
    from softarm.spy import SpyUnavailable, spy_command

    try:
        argv = spy_command("udpm://239.255.76.67:7667?ttl=0")
    except SpyUnavailable as e:
        pytest.skip(str(e))
    assert argv[1:3] == ["-cp", f"/usr/share/java/lcm.jar:/usr/share/java/jchart2d.jar:{JAR}"]
    assert argv[3:] == ["lcm.spy.Spy", "--lcm-url=udpm://239.255.76.67:7667?ttl=0"]
    assert "-Xincgc" not in argv
    # The jar holds our types, by their LCM names.
    listing = subprocess.run(["jar", "tf", str(JAR)], capture_output=True, text=True)
    if listing.returncode == 0:
        assert "softarm/controller_status_t.class" in listing.stdout


@pytest.mark.skipif(not (Path("/usr/bin/xvfb-run").exists()), reason="xvfb is not installed (not a dependency)")
def test_spy_starts_under_xvfb():
    proc = subprocess.Popen(["xvfb-run", "-a", sys.executable, "-m", "softarm.cli", "spy"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    time.sleep(8)
    alive = proc.poll() is None
    os.killpg(proc.pid, signal.SIGTERM)
    proc.wait(timeout=10)
    assert alive, proc.stderr.read()


def test_a_sim_run_is_followed_in_the_log_as_it_is_written(tmp_path):
    """The harness follows a sim run in the recorder's log, off the bus: events
    that arrive in pieces (the recorder's buffer flushed mid-event) come out
    once each, whole and in order."""
    from softarm.harness import _LogTail

    source = tmp_path / "source.lcmlog"
    log = lcm.EventLog(str(source), "w", overwrite=True)
    events = [(f"SOFTARM_{'STATUS' if k % 3 else 'RECORDER_ACK'}".encode(), bytes([k % 251]) * (k * 7 % 300))
              for k in range(200)]
    for k, (channel, data) in enumerate(events):
        log.write_event(k, channel.decode(), data)
    log.close()
    raw = source.read_bytes()
    live = tmp_path / "live.lcmlog"
    tail = _LogTail(live)
    assert tail.read() == []  # not written yet
    seen = []
    with open(live, "wb") as out:
        for start in range(0, len(raw), 97):  # cuts through headers, channels and payloads
            out.write(raw[start:start + 97])
            out.flush()
            seen += tail.read()
    tail.close()
    assert seen == events
