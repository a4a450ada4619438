"""Commissioning against "the arm" (a real daemon and plant the test starts, wall clock, netns).

The daemon runs a config that requires commissioning. Until a passing record
of that config exists, closed loop is refused — by the daemon, by the client's
in-process check and by `softarm run --hardware`. `softarm commission` pulses
every chamber through the daemon and judges from its mocap estimate: a plant
with a swapped pair of tubes (segment 1's chambers) and one whose mocap bodies
are published for the wrong segments are both caught (record written, failed,
closed loop still refused); with the right wiring the record passes and the
daemon tracks.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

from daemon_support import (CONTROLLER_CONFIG, PLANT_CONFIG, S, TASK, WALL_DAEMON_ARGS, WALL_PLANT_PRIORITY,
                            session_fixture)
from harness_support import require_binaries, scenario_copy
from lcm_netns import LCM_URL, netns  # noqa: F401 (fixture)
from softarm.runconfig import blank_task
from softarm.task_command_t import task_command_t as T


@pytest.fixture
def session(netns, tmp_path):  # noqa: F811 (the fixture above)
    yield from session_fixture(netns, tmp_path)


def _real_arm_config(tmp_path):
    doc = yaml.safe_load(CONTROLLER_CONFIG.read_text())
    doc["robot_file"] = str((CONTROLLER_CONFIG.parent / doc["robot_file"]).resolve())
    doc["controller"]["rate"] = 200.0  # real time on a shared machine (see test_hardware_mode.py)
    doc["controller"]["safety"]["mocap_timeout"] = 0.5
    doc["controller"]["commissioning"] = {"required": True, "record": "commissioning.yaml"}
    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _plant(tmp_path, name, edit=None):
    doc = yaml.safe_load(PLANT_CONFIG.read_text())
    doc["surfaces"] = [{"name": "out_of_reach", "type": "circle", "center": [0.0, -2.0], "radius": 0.1}]
    if edit:
        edit(doc["plant"])
    path = tmp_path / f"plant-{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _swap_tubes(plant):
    plant["valves"]["tubing"] = [1, 0, 2, 3, 4, 5, 6, 7, 8, 9]  # segment 1: a fed by b's valve and back


def _swap_markers(plant):
    plant["mocap"]["body_ids"] = [-1, 1, 3, 2, 4, 5]  # the markers of segments 2 and 3 exchanged


def _commission(config, *extra):
    return subprocess.run([sys.executable, "-m", "softarm", "commission", "--lcm-url", LCM_URL, "--config",
                           str(config), "--yes", "--rest", "0.6", "--hold", "0.6", *extra],
                          capture_output=True, text=True, timeout=120)


def _arm(session, plant):
    if "plant" in session.procs.procs:
        session.procs.stop("plant")
    session.start_plant(plant, clock_mode="wall", fifo_priority=WALL_PLANT_PRIORITY)
    session.wait_status(lambda s: s.mocap_age < 0.1 and s.state == S.STATE_IDLE, 15.0, "a fresh estimate")


def _curvature():
    t = blank_task(T.MODE_CURVATURE)
    t.reference, t.num_segments, t.q_constant = T.REFERENCE_CONSTANT, 5, [0.1] * 5
    return t


def _daemon_refuses_closed_loop(session, task_id) -> str:
    task = _curvature()
    task.id, task.utime = task_id, session.now_utime()
    session.send(TASK, task)
    st = session.wait_status(lambda s: s.task_refused_id == task_id, 5.0, "the daemon's refusal")
    return st.task_refused_reason


def test_commissioning_catches_miswiring_and_gates_closed_loop(session, tmp_path):
    require_binaries()
    from softarm.client import Client, TaskRejected

    config = _real_arm_config(tmp_path)
    record = tmp_path / "commissioning.yaml"
    session.start_daemon(config, clock_mode="wall", extra_args=WALL_DAEMON_ARGS)
    _arm(session, _plant(tmp_path, "swapped-tubes", _swap_tubes))

    # No record: refused by the daemon, by the client's in-process check, and by hardware mode.
    assert "not commissioned: no commissioning record" in _daemon_refuses_closed_loop(session, 101)
    with Client(LCM_URL, config=config) as client:
        with pytest.raises(TaskRejected, match="not commissioned"):
            client.curvature(constant=0.1)
    scenario = scenario_copy(tmp_path, "curvature_tracking", lambda d: d.update(controller=str(config)), "hw")
    hardware = subprocess.run([sys.executable, "-m", "softarm", "run", str(scenario), "--hardware", "--lcm-url",
                               LCM_URL, "--yes", "--out", str(tmp_path / "hw")],
                              capture_output=True, text=True, timeout=60)
    assert hardware.returncode == 4 and "not commissioned" in hardware.stderr, hardware.stderr

    # Segment 1's tubes swapped: it bends the wrong way, the record fails.
    done = _commission(config)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "chamber 1a: segment 1 bent the wrong way" in done.stdout, done.stdout
    assert "chamber 1b: segment 1 bent the wrong way" in done.stdout, done.stdout
    written = yaml.safe_load(record.read_text())
    assert written["passed"] is False
    assert [c["passed"] for c in written["chambers"]] == [False, False] + [True] * 8, done.stdout
    assert "bent the wrong way" in _daemon_refuses_closed_loop(session, 102)

    # The markers of segments 2 and 3 exchanged: another segment moves than the pulsed one.
    _arm(session, _plant(tmp_path, "swapped-markers", _swap_markers))
    done = _commission(config)
    assert done.returncode == 1, done.stdout + done.stderr
    written = yaml.safe_load(record.read_text())
    failed = [c for c in written["chambers"] if not c["passed"]]
    assert written["passed"] is False and failed, done.stdout
    assert {c["segment"] for c in failed} & {2, 3}, done.stdout
    assert "failed" in _daemon_refuses_closed_loop(session, 103)

    # The right wiring: every chamber as configured, and the daemon closes the loop.
    _arm(session, _plant(tmp_path, "right"))
    done = _commission(config)
    print(done.stdout)  # the per-chamber Δq, shown with pytest -rP
    assert done.returncode == 0, done.stdout + done.stderr
    written = yaml.safe_load(record.read_text())
    assert written["passed"] is True and len(written["chambers"]) == 10
    for c in written["chambers"]:
        own = c["delta_q"][c["segment"] - 1]
        assert abs(own) > 0.02 and (own > 0) == (c["chamber"] == "a"), c
    with Client(LCM_URL, config=config) as client:
        client.curvature(constant=0.1)
        client.wait_for("TRACKING", timeout=5.0)
