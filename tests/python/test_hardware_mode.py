"""`softarm run SCENARIO --hardware` against "the arm": a real daemon and plant the test starts.

The harness in hardware mode must start neither (it is what the lab's services
are), refuse when no daemon reports or nobody confirms (nothing sent), send the
scenario's tasks and have each confirmed by its id, record with lcm-logger and
evaluate on the daemon's estimate (no ground truth), leave the arm IDLE after
the run, and on Ctrl-C send IDLE and exit 130. Everything in a private network
namespace, over real LCM, with the real binaries.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from daemon_support import (CONTROLLER_CONFIG, PLANT_CONFIG, STATUS, TASK, WALL_DAEMON_ARGS,
                            WALL_PLANT_PRIORITY, S, T, session_fixture)
from harness_support import require_binaries, scenario_copy
from lcm_netns import LCM_URL, netns  # noqa: F401 (fixture)
from softarm.task_command_t import task_command_t


@pytest.fixture
def session(netns, tmp_path):  # noqa: F811 (the fixture above)
    yield from session_fixture(netns, tmp_path)


def _robust_wall_config(tmp_path):
    """The shipped controller config at 200 Hz with a 0.5 s mocap timeout: on this
    shared VM a whole-machine stall must not fault a wall-clock daemon (the fault
    timing itself is tested in the lockstep)."""
    doc = yaml.safe_load(CONTROLLER_CONFIG.read_text())
    doc["controller"]["rate"] = 200.0
    doc["controller"]["safety"]["mocap_timeout"] = 0.5
    doc["robot_file"] = str((CONTROLLER_CONFIG.parent / doc["robot_file"]).resolve())
    path = tmp_path / "arm-controller.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _the_arm(session, tmp_path):
    """Daemon + plant as the lab's services would be: started here, not by the harness."""
    config = _robust_wall_config(tmp_path)
    session.start_daemon(config, clock_mode="wall", extra_args=WALL_DAEMON_ARGS)
    session.start_plant(PLANT_CONFIG, clock_mode="wall", fifo_priority=WALL_PLANT_PRIORITY)
    session.wait_status(lambda s: s.mocap_age < 0.1, 15.0, "the daemon estimating from the plant's mocap")
    return config


def _scenario(tmp_path, config, duration=5.0):
    def edit(doc):
        doc["controller"] = str(config)
        doc["duration"] = duration
        doc["metrics"]["window"] = [1.0, 4.0]
        doc["runs"] = [doc["runs"][1]]  # with_integral
        doc["acceptance"] = {"max_E": 0.2}
    return scenario_copy(tmp_path, "curvature_tracking", edit, "hardware")


def _hardware(scenario, out, *extra, stdin=subprocess.DEVNULL, timeout=120):
    return subprocess.run([sys.executable, "-m", "softarm", "run", str(scenario), "--hardware",
                           "--lcm-url", LCM_URL, "--out", str(out), "--no-plots", *extra],
                          capture_output=True, text=True, timeout=timeout, stdin=stdin)


def test_hardware_run_drives_the_arm_on_the_bus_and_evaluates_the_estimate(session, tmp_path):
    require_binaries()
    config = _the_arm(session, tmp_path)
    tasks = session.bus.collect(TASK, task_command_t)
    out = tmp_path / "hw"
    done = _hardware(_scenario(tmp_path, config), out, "--yes")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "--hardware: on the arm at" in done.stdout and "task CURVATURE" in done.stdout
    assert "taken" in done.stdout
    # It started no plant and no daemon: its only child was the logger.
    run_dir = out / "with_integral"
    started = sorted(p.name for p in run_dir.glob("*.stderr"))
    assert started == ["lcm-logger.stderr"], started
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["ground_truth"] is False and metrics["hardware"] is True
    assert 0.0 < metrics["E"] < 0.2, metrics["E"]
    assert json.loads((out / "metrics.json").read_text())["passed"] is True
    # The tasks it sent: the curvature task, then IDLE at the run's end, each confirmed.
    session.bus.drain()
    modes = [t.mode for t in tasks]
    assert T.MODE_CURVATURE in modes and modes[-1] == T.MODE_IDLE, modes
    assert len({t.id for t in tasks}) == len({(t.id, t.mode) for t in tasks})  # re-sends keep their id
    final = session.wait_status(lambda s: s.task_mode == T.MODE_IDLE, 5.0, "the arm left IDLE")
    assert final.state == S.STATE_IDLE


def test_hardware_run_refuses_without_a_daemon(netns, tmp_path):  # noqa: F811
    require_binaries()
    done = _hardware(_scenario(tmp_path, _robust_wall_config(tmp_path)), tmp_path / "hw", "--yes")
    assert done.returncode == 4, done.stdout + done.stderr
    assert "no daemon reports on" in done.stderr and "nothing was sent" in done.stderr
    assert done.stderr.count("\n") == 1


def test_hardware_run_refuses_unconfirmed_and_sends_nothing(session, tmp_path):
    require_binaries()
    config = _the_arm(session, tmp_path)
    tasks = session.bus.collect(TASK, task_command_t)
    done = _hardware(_scenario(tmp_path, config), tmp_path / "hw")  # no --yes, stdin not a terminal
    assert done.returncode == 4, done.stdout + done.stderr
    assert "pass --yes" in done.stderr
    assert "t =   0.20 s  CURVATURE" in done.stdout  # it showed what it would have done
    time.sleep(0.3)
    session.bus.drain()
    assert tasks == []


def test_hardware_run_ctrl_c_sends_idle_and_exits_130(session, tmp_path):
    require_binaries()
    config = _the_arm(session, tmp_path)
    tasks = session.bus.collect(TASK, task_command_t)
    scenario = _scenario(tmp_path, config, duration=60.0)
    proc = subprocess.Popen([sys.executable, "-m", "softarm", "run", str(scenario), "--hardware", "--lcm-url",
                             LCM_URL, "--out", str(tmp_path / "hw"), "--no-plots", "--yes"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL)
    try:
        session.wait_status(lambda s: s.state == S.STATE_TRACKING, 30.0, "the hardware run's CURVATURE task")
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, out + err
    session.bus.drain()
    assert tasks and tasks[-1].mode == T.MODE_IDLE, [t.mode for t in tasks]
    final = session.wait_status(lambda s: s.task_mode == T.MODE_IDLE, 5.0, "IDLE after Ctrl-C")
    assert final.state == S.STATE_IDLE
    assert "sent IDLE" in out
    # The recording of the interrupted run is kept (flushed by lcm-logger on SIGINT).
    logs = list((tmp_path / "hw").rglob("*.lcmlog"))
    assert logs and logs[0].stat().st_size > 0
