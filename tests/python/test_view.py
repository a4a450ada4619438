"""`softarm view` (SPEC 13, issue 14 item 4): what it records, read back with Rerun's own reader.

- replay: a short curvature_tracking run of the real harness (sim clock), then
  `softarm view LOG --save FILE.rrd`; the .rrd, read with rerun.chunk.RrdReader,
  holds per status (at its utime) q, q̄, τ and the commanded pressures equal to
  the statuses the lcm runtime decodes from the log, the arm's frames whose last
  point is the tip of that q (the binding's tip_position and the SPEC 2
  kinematics written out in numpy), the surfaces of the config, the plant's true
  shape and the state transitions as text;
- live: against the real daemon + plant (wall clock, a private network
  namespace), `softarm view --lcm-url URL --save FILE.rrd` records while a
  curvature task runs, ends at SIGINT with exit 0, and its .rrd holds the
  statuses the test heard on the same bus, value for value;
- without a display (and neither --save nor --web): one line, exit 2.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, List, Tuple

import lcm
import numpy as np
import pytest
import yaml

import softarm
from softarm.harness import Harness

from harness_support import REPO, require_binaries, scenario_copy

N_SEGMENTS = 5


# ---- reading an .rrd back with Rerun's API --------------------------------------------------------
def read_rrd(path: Path) -> Dict[str, List[Tuple[int, Dict[str, object]]]]:
    """entity path -> rows (time on the "time" timeline [ns], or None for static; the components)."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    rows: Dict[str, List[Tuple[int, Dict[str, object]]]] = {}
    for chunk in RrdReader(str(path)).stream():
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if ":" in n]
        times = (batch.column("time").cast(pa.int64()).to_pylist() if "time" in batch.schema.names
                 else [None] * batch.num_rows)
        values = {n: batch.column(n).to_pylist() for n in names}
        for k, t in enumerate(times):
            rows.setdefault(chunk.entity_path, []).append((t, {n: values[n][k] for n in names}))
    for entity in rows:
        rows[entity].sort(key=lambda r: (r[0] is not None, r[0] or 0))
    return rows


def scalars(rows, entity: str) -> Dict[int, float]:
    return {t // 1000: r["Scalars:scalars"][0] for t, r in rows[entity]}  # utime [µs] -> value


def statuses_of(log: Path):
    from softarm.controller_status_t import controller_status_t

    return [controller_status_t.decode(e.data) for e in lcm.EventLog(str(log), "r")
            if e.channel == "SOFTARM_STATUS"]


def pcc_frames(lengths, base, q) -> np.ndarray:
    """SPEC 2's T_{i-1}^i chained, written out here (the test's own reference): (n+1, 2)."""
    x, y, theta = (float(v) for v in base)
    out = [(x, y)]
    for L, qi in zip(lengths, q):
        if abs(qi) < 1e-6:
            ax, ay = L * (1 - qi * qi / 6), L * qi / 2
        else:
            ax, ay = L * np.sin(qi) / qi, L * (1 - np.cos(qi)) / qi
        x += np.cos(theta) * ax - np.sin(theta) * ay
        y += np.sin(theta) * ax + np.cos(theta) * ay
        theta += qi
        out.append((x, y))
    return np.array(out)


def view(args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "softarm.cli", "view", *map(str, args)], capture_output=True,
                          text=True, timeout=kw.pop("timeout", 300), **kw)


# ---- replay of a real run's log -------------------------------------------------------------------
@pytest.fixture(scope="module")
def curvature_run(tmp_path_factory):
    require_binaries()
    tmp = tmp_path_factory.mktemp("curvature")

    def edit(doc):
        doc.update(duration=1.5, acceptance={})
        doc["metrics"] = {"window": [0.3, 1.2]}  # after the task at 0.2 s
        doc["runs"] = doc["runs"][:1]

    result = Harness(tmp / "runs", progress=lambda line: None, plots=False).run(scenario_copy(tmp, "curvature_tracking", edit))
    run = result.runs["without_integral"]
    rrd = tmp / "view.rrd"
    done = view([run.log, "--save", rrd])
    assert done.returncode == 0, done.stderr
    return run, rrd, read_rrd(rrd), done


def test_replay_scalars_equal_the_statuses_at_their_times(curvature_run):
    run, _, rows, _ = curvature_run
    statuses = statuses_of(run.log)
    assert len(statuses) > 50  # 1.5 s at 50 Hz
    by_utime = {s.utime: s for s in statuses}
    for i in range(N_SEGMENTS):
        q = scalars(rows, f"/q/{i + 1}/estimate")
        assert set(q) == set(by_utime)
        assert all(q[u] == by_utime[u].q[i] for u in q)
        q_ref = scalars(rows, f"/q/{i + 1}/reference")
        assert all(q_ref[u] == by_utime[u].q_ref[i] for u in by_utime)
        tau = scalars(rows, f"/tau/{i + 1}")
        assert all(tau[u] == by_utime[u].tau[i] for u in by_utime)
        for j, side in enumerate("ab"):
            p = scalars(rows, f"/pressure/{i + 1}{side}")
            assert all(p[u] == by_utime[u].pressures[2 * i + j] for u in by_utime)
    # The task moved q̄ off zero, and q followed: the values are the run's, not zeros.
    assert max(abs(s.q_ref[0]) for s in statuses) > 0.05
    assert max(abs(s.q[0]) for s in statuses) > 0.02


def test_replay_arm_frames_end_at_the_models_tip_of_the_status_q(curvature_run):
    run, _, rows, _ = curvature_run
    by_utime = {s.utime: s for s in statuses_of(run.log)}
    robot = softarm.load_robot_config(str(run.directory / "robot.yaml"))
    model = softarm.Model(robot["lengths"], robot["masses"], robot["stiffness"], robot["damping"],
                          base=tuple(robot["base"]))
    frames = rows["/arm/estimate/frames"]
    strips = {t: r["LineStrips2D:strips"][0] for t, r in rows["/arm/estimate"]}
    assert len(frames) == len(by_utime)
    for t, r in frames:
        q = np.array(by_utime[t // 1000].q)
        points = np.array(r["Points2D:positions"])
        assert points.shape == (N_SEGMENTS + 1, 2)
        # Rerun stores positions as float32.
        np.testing.assert_allclose(points[-1], model.tip_position(q), atol=1e-6)
        np.testing.assert_allclose(points, pcc_frames(robot["lengths"], robot["base"], q), atol=1e-6)
        np.testing.assert_allclose(strips[t][-1], points[-1], atol=1e-6)
        np.testing.assert_allclose(strips[t][0], points[0], atol=1e-6)


def test_replay_surfaces_truth_points_and_transitions(curvature_run):
    run, _, rows, done = curvature_run
    doc = yaml.safe_load((run.directory / "controller.yaml").read_text())
    for spec in doc["surfaces"]:
        ((t, r),) = rows[f"/surfaces/{spec['name']}"]
        assert t is None  # static
        strip = np.array(r["LineStrips2D:strips"][0])
        if spec["type"] == "circle":
            radius = np.linalg.norm(strip - np.array(spec["center"]), axis=1)
            np.testing.assert_allclose(radius, spec["radius"], rtol=1e-6)
        elif spec["type"] == "line":
            np.testing.assert_allclose(strip, [spec["a"], spec["b"]])
    # The plant's true shape, from SOFTARM_PLANT_STATE through the plant's model.
    from softarm.plant_state_t import plant_state_t

    truth = {s.utime: s for s in (plant_state_t.decode(e.data) for e in lcm.EventLog(str(run.log), "r")
                                  if e.channel == "SOFTARM_PLANT_STATE")}
    plant = softarm.Model.from_config(str(run.directory / "plant.yaml"))
    drawn = rows["/arm/truth/frames"]
    assert len(drawn) >= 0.9 * len(truth) / 20
    for t, r in drawn[:: max(1, len(drawn) // 10)]:
        np.testing.assert_allclose(np.array(r["Points2D:positions"])[-1],
                                   plant.tip_position(np.array(truth[t // 1000].q)), atol=1e-6)
    # x and x_d per status, the contact arrow from x.
    statuses = statuses_of(run.log)
    xs = {t // 1000: r["Points2D:positions"][0] for t, r in rows["/points/x"]}
    np.testing.assert_allclose([xs[s.utime] for s in statuses], [s.x for s in statuses], atol=1e-6)
    arrows = rows["/contact/force"]
    assert len(arrows) == len(statuses)
    # Every transition the statuses report, once, at its own time.
    transitions = {(tr.utime, tr.from_state, tr.to_state, tr.reason) for s in statuses for tr in s.transitions}
    texts = [(t // 1000, r["TextLog:text"][0]) for t, r in rows["/state"]]
    assert len(texts) == len(transitions) >= 1
    assert any("IDLE -> TRACKING" in text for _, text in texts), texts
    assert {u for u, _ in texts} == {u for u, *_ in transitions}
    assert "SOFTARM_STATUS" in done.stdout


# ---- errors -------------------------------------------------------------------------------------
def test_without_a_display_spawning_is_one_line_and_exit_2(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    log = tmp_path / "empty.lcmlog"
    lcm.EventLog(str(log), "w", overwrite=True).close()
    done = view([log], env=env, timeout=60)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "needs a display" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("args, message", [
    (["/nonexistent/run.lcmlog", "--save", "x.rrd"], "no such log file"),
    (["--save", "/nonexistent/dir/x.rrd"], "no such directory"),
    (["--config", "/nonexistent/controller.yaml", "--save", "x.rrd"], "No such file"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    done = view(args, cwd=tmp_path, timeout=60)
    assert done.returncode == 2 and message in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr


# ---- live from the bus ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    from operator_support import arm_fixture

    yield from arm_fixture(tmp_path_factory)


def _line(proc: subprocess.Popen, timeout: float) -> str:
    if select.select([proc.stdout], [], [], timeout)[0]:
        return proc.stdout.readline()
    return ""


def test_live_records_while_the_daemon_runs_and_ends_at_sigint(arm, tmp_path):
    from lcm_netns import Bus
    from operator_support import make_ready
    from softarm.client import Client
    from softarm.controller_status_t import controller_status_t

    rrd = tmp_path / "live.rrd"
    with Client(arm.url, timeout=5.0) as client:
        make_ready(client, arm)
        bus = Bus(arm.url)
        heard = bus.collect("SOFTARM_STATUS", controller_status_t)
        proc = subprocess.Popen([sys.executable, "-m", "softarm.cli", "view", "--lcm-url", arm.url, "--config",
                                 str(arm.config), "--save", str(rrd)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        try:
            assert "following" in _line(proc, 60.0), proc.stderr.read() if proc.poll() is not None else ""
            bus.drain()
            heard.clear()
            taken = client.curvature(constant=0.2)
            assert taken.state == "TRACKING", taken.line()
            client.wait_for(lambda s: abs(s.q[0] - 0.2) < 0.05, timeout=30.0)
            assert bus.wait_until(lambda: len(heard) >= 100, timeout=60.0, alive=arm.alive), arm.describe()
            bus.drain()
            proc.send_signal(signal.SIGINT)
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        client.idle()
        bus.close()
    assert proc.returncode == 0, err
    assert "SOFTARM_STATUS" in out
    rows = read_rrd(rrd)
    by_utime = {s.utime: s for s in heard}
    q = scalars(rows, "/q/1/estimate")
    common = set(q) & set(by_utime)
    # Both listeners hear the same datagrams (a loaded machine may drop a few on either side).
    assert len(common) >= 0.9 * len(by_utime) and len(common) >= 90, (len(q), len(by_utime), len(common))
    for u in common:
        assert q[u] == by_utime[u].q[0]
    # The recording saw the task taking the arm: q̄ 0.2 and q near it, on a realtime timeline.
    q_ref = scalars(rows, "/q/1/reference")
    assert any(abs(v - 0.2) < 1e-12 for v in q_ref.values())
    assert any(abs(v - 0.2) < 0.05 for v in q.values())
    assert min(q) > 10 ** 15  # µs since 1970: the wall clock's utimes
    texts = [r["TextLog:text"][0] for _, r in rows["/state"]]
    assert any("-> TRACKING" in t for t in texts), texts
    assert len(rows["/arm/estimate/frames"]) >= 90 and len(rows["/arm/truth/frames"]) >= 10
