"""The HIL-substitute suite: each scenario of config/scenarios/ through the harness.

softarm-plant and the real softarm-controller in sim clock (lockstep) with
softarm-recorder (in the lockstep too), in a private network namespace where one can be made, exactly as
`softarm run` / `softarm demo` run them. Each scenario must meet its
acceptance, and the figures the harness reports are recomputed here from the
raw .lcmlog (read with the PyPI lcm runtime's EventLog, decoded with the
generated types) with closed forms that share no code with softarm.metrics:
the paper's reference written out, the circle's and the wall's geometry, the
static response α ∆p / k of the plant's true parameters.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import lcm
import numpy as np
import pytest
import yaml

from softarm.controller_status_t import controller_status_t
from softarm.harness import Harness
from softarm.plant_state_t import plant_state_t
from softarm.processes import still_running
from softarm.sim_clock_t import sim_clock_t
from softarm.valve_command_t import valve_command_t

from harness_support import SCENARIOS, require_binaries


def _run(name: str, tmp_path_factory):
    require_binaries()
    lines = []
    harness = Harness(progress=lines.append)
    result = harness.run(SCENARIOS / f"{name}.yaml", directory=tmp_path_factory.mktemp(name))
    assert still_running(harness.started) == [], "a process of the run is still there"
    return result, lines


@pytest.fixture(scope="module")
def curvature(tmp_path_factory):
    return _run("curvature_tracking", tmp_path_factory)


@pytest.fixture(scope="module")
def surface(tmp_path_factory):
    return _run("surface_following", tmp_path_factory)


@pytest.fixture(scope="module")
def identification(tmp_path_factory):
    return _run("identification_pulses", tmp_path_factory)


# ---- the raw log, without softarm.logs -------------------------------------------------------
def raw_events(path: Path):
    return [(e.channel, e.data) for e in lcm.EventLog(str(path), "r") if e.channel != "LCM_SELF_TEST"]


def plant_log(path: Path) -> Path:
    """The plant's own log of a run, beside lcm-logger's."""
    return path.with_name(path.name.replace(".lcmlog", ".plant.lcmlog"))


def raw_truth(path: Path):
    """The plant states of a run, from the plant's own (complete) log."""
    states = {}
    for channel, data in raw_events(plant_log(path)):
        if channel == "SOFTARM_PLANT_STATE":
            s = plant_state_t.decode(data)
            states.setdefault(s.seq, s)
    return [states[k] for k in sorted(states)]


def raw_transitions(path: Path):
    seen = {}
    for channel, data in raw_events(path):
        if channel == "SOFTARM_STATUS":
            for t in controller_status_t.decode(data).transitions:
                seen[(t.utime, t.from_state, t.to_state, t.reason)] = t
    return [seen[k] for k in sorted(seen)]


def clock_tasks(path: Path):
    """The tasks of a sim run: they ride in the SOFTARM_SIM_CLOCK of their tick (once per seq)."""
    seen = set()
    for channel, data in raw_events(path):
        if channel == "SOFTARM_SIM_CLOCK":
            c = sim_clock_t.decode(data)
            if c.seq not in seen:
                seen.add(c.seq)
                yield from c.tasks


def first_transition(path: Path, reason: str):
    return next(t for t in raw_transitions(path) if t.reason == reason)


# ---- 1. curvature tracking -------------------------------------------------------------------
def paper_reference(t):
    return math.pi / 20 - math.pi / 24 * np.cos(2 * math.pi * t / 3.0)


def test_curvature_acceptance_the_integral_reduces_E(curvature):
    result, lines = curvature
    assert result.passed, result.checks
    e_without = result.runs["without_integral"].metrics["E"]
    e_with = result.runs["with_integral"].metrics["E"]
    assert e_with < 0.9 * e_without, (e_without, e_with)
    assert result.runs["without_integral"].metrics["use_integral"] is False
    assert result.runs["with_integral"].metrics["use_integral"] is True
    # Progress: one line per phase, with the sim time.
    assert any("IDLE -> TRACKING (task CURVATURE)" in line for line in lines)
    assert any("network: " in line for line in lines)
    assert (result.directory / "comparison.png").stat().st_size > 10_000
    assert (result.directory / "metrics.json").is_file()


@pytest.mark.parametrize("run", ["without_integral", "with_integral"])
def test_curvature_rms_recomputed_from_the_raw_log(curvature, run):
    result, _ = curvature
    r = result.runs[run]
    window = result.scenario.window
    t0 = first_transition(r.log, "task CURVATURE").utime * 1e-6
    truth = raw_truth(r.log)
    t = np.array([s.utime for s in truth]) * 1e-6
    q = np.array([s.q for s in truth])
    sel = (t >= t0 + window[0]) & (t <= t0 + window[1])
    assert sel.sum() > 0.99 * (window[1] - window[0]) * 1000, "the log must hold (nearly) every plant period"
    err = paper_reference(t[sel] - t0)[:, None] - q[sel]
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    np.testing.assert_allclose(r.metrics["rms"], rms, rtol=1e-12)
    assert r.metrics["E"] == pytest.approx(math.sqrt(np.sum(rms ** 2)), rel=1e-12)
    # The daemon's own q_ref is the paper's reference on the same clock.
    statuses = [controller_status_t.decode(d) for c, d in raw_events(r.log) if c == "SOFTARM_STATUS"]
    tracking = [s for s in statuses if s.state == controller_status_t.STATE_TRACKING]
    assert len(tracking) > 100
    for s in tracking:
        np.testing.assert_allclose(s.q_ref, paper_reference(s.utime * 1e-6 - t0), atol=1e-12)
    # The integral runs only when asked for.
    integral = np.array([s.integral_q for s in tracking])
    if run == "without_integral":
        assert np.all(integral == 0.0)
    else:
        assert np.all(integral[-1] > 0.0)


# ---- 2. surface following ------------------------------------------------------------------------
def test_surface_acceptance_on_circle_and_wall(surface):
    result, lines = surface
    assert result.passed, result.checks
    assert set(result.runs) == {"circle", "wall"}
    for name in ("circle", "wall"):
        assert any(f"[surface_following/{name}]" in line and "EXPLORING -> ARRIVED" in line for line in lines)


@pytest.mark.parametrize("run", ["circle", "wall"])
def test_surface_metrics_recomputed_from_the_raw_log(surface, run):
    result, _ = surface
    r = result.runs[run]
    controller = yaml.safe_load((r.directory / "controller.yaml").read_text())
    plant = yaml.safe_load((r.directory / "plant.yaml").read_text())
    surfaces = {s["name"]: s for s in controller["surfaces"]}
    # The plant's obstacle is the controller's surface, as the scenario says.
    assert plant["surfaces"] == [surfaces[run]]
    contact = controller["controller"]["contact"]
    epsilon, delta = contact["epsilon"], contact["delta"]

    # Algorithm 1's path, in order.
    path = [(t.from_state, t.to_state, t.reason) for t in raw_transitions(r.log)]
    S = controller_status_t
    assert path == [(S.STATE_IDLE, S.STATE_APPROACHING, "task IMPEDANCE"),
                    (S.STATE_APPROACHING, S.STATE_EXPLORING, "contact detected"),
                    (S.STATE_EXPLORING, S.STATE_ARRIVED, "target reached")], path
    t_task, t_explore, t_arrive = (t.utime * 1e-6 for t in raw_transitions(r.log))
    assert r.metrics["contact_time"] == pytest.approx(t_explore - t_task, abs=1e-9)
    assert r.metrics["arrival_time"] == pytest.approx(t_arrive - t_task, abs=1e-9)
    assert t_arrive - t_task <= result.scenario.acceptance["arrive_within"]

    truth = raw_truth(r.log)
    t = np.array([s.utime for s in truth]) * 1e-6
    contact_flags = np.array([s.in_contact for s in truth])
    exploring = (t >= t_explore) & (t < t_arrive)
    assert r.metrics["exploring_contact_fraction"] == pytest.approx(contact_flags[exploring].mean(), abs=1e-12)
    assert contact_flags[exploring].mean() >= 0.9
    assert contact_flags[t >= t_arrive].all(), "contact kept after ARRIVED"
    penetration = max(s.penetration for s in truth)
    assert r.metrics["max_penetration"] == pytest.approx(penetration, abs=1e-15)
    assert penetration <= 0.005

    # The final tangential error, from the geometry written out here: Algorithm 1's
    # x_d = x_t − n⊥ δ with n⊥ (and n∥) at the contact point, the tip's closest surface point.
    task = next(t for t in clock_tasks(r.log))
    spec = surfaces[run]
    tip = np.array(truth[-1].tip[:2])
    if spec["type"] == "circle":
        center = np.array(spec["center"])
        x_t = np.array(contact["x_target"]) if not any(task.x_target) else np.array(task.x_target)
        outward = (tip - center) / np.linalg.norm(tip - center)
    else:
        a, b = np.array(spec["a"]), np.array(spec["b"])
        d = (b - a) / np.linalg.norm(b - a)
        outward = np.array([-d[1], d[0]])  # left of a -> b
        x_t = np.array(task.x_target)
    tangent = np.array([-outward[1], outward[0]])
    x_d = x_t - outward * delta
    error = abs(tangent @ (tip - x_d))
    # The metrics take the controller's x_d, held since its arrival tick (normal read at the
    # contact point of that tick): the same up to delta times the angle the tip moved since.
    assert r.metrics["final_tangential_error"] == pytest.approx(error, abs=2e-4), \
        "x_d of the metrics is the controller's; it must be Algorithm 1's x_t − n⊥ δ"
    # Well inside ε, not just inside: a check that passes by a few percent is one change
    # of machine or seed from failing.
    assert error <= 0.5 * epsilon
    assert np.linalg.norm(tip - x_t) <= 2 * epsilon


# ---- 3. identification excitation ------------------------------------------------------------------
def test_identification_pulses_reach_the_valves_and_move_each_segment(identification):
    result, _ = identification
    assert result.passed, result.checks
    r = result.runs["pulses"]
    plant = yaml.safe_load((r.directory / "plant.yaml").read_text())["robot"]
    k_true, alpha_true = np.array(plant["stiffness"]), np.array(plant["actuator_gain"])
    events = raw_events(r.log)
    commands = {}
    for c, d in raw_events(plant_log(r.log)):  # the commands the plant applied
        if c == "SOFTARM_VALVE_CMD":
            v = valve_command_t.decode(d)
            commands.setdefault(v.seq, v)
    seqs = sorted(commands)
    modes = np.array([commands[k].mode for k in seqs])
    pressures = np.array([commands[k].pressures for k in seqs])
    diff = pressures[:, 0::2] - pressures[:, 1::2]
    truth = raw_truth(r.log)
    q_by_seq = {s.seq: np.array(s.q) for s in truth}
    n = diff.shape[1]
    for i in range(n):
        on = (modes == valve_command_t.MODE_PRESSURE) & (np.abs(diff[:, i]) > 1e-9)
        # Only this segment is pulsed meanwhile, by ±40 kPa: the tasks act at
        # their ticks (they ride in the lockstep's clock), so exactly 2 × 1000 ticks.
        assert on.sum() == 2000, f"segment {i + 1}: two 1 s pulses at 1 kHz: {on.sum()} ticks"
        assert np.all(np.abs(diff[on][:, [j for j in range(n) if j != i]]) < 1e-9)
        np.testing.assert_allclose(np.abs(diff[on, i]), 40.0)
        # At the end of each pulse the segment is at the static response of the
        # plant's true arm, q_i = α ∆p / k (level plane: G = 0; at rest B, C drop
        # out). Segment 1 swings the whole arm (ζ ≈ 0.2, period ≈ 1.4 s) and is
        # still oscillating about it after 1 s: a wider band there.
        starts = np.nonzero(np.diff(on.astype(int)) == 1)[0] + 1
        ends = np.nonzero(np.diff(on.astype(int)) == -1)[0]
        assert len(starts) == len(ends) == 2
        for a, b in zip(starts, ends):
            dp = diff[b, i]
            expected = alpha_true[i] * dp / k_true[i]
            settled = np.mean([q_by_seq[seqs[k] + 1][i] for k in range(b - 100, b)])
            assert settled == pytest.approx(expected, rel=0.3 if i == 0 else 0.1), (i, dp, settled, expected)
    # The excitation log is what `softarm identify` reads: the standard channels.
    channels = {c for c, _ in events}
    assert {"SOFTARM_VALVE_CMD", "SOFTARM_MOCAP", "SOFTARM_PLANT_STATE", "SOFTARM_SIM_CLOCK"} <= channels
    assert len(list(clock_tasks(r.log))) == len([t for t in result.runs["pulses"].analysis.log.tasks])
    assert (r.directory / "identification.png").is_file()


def test_the_logs_hold_every_plant_period(curvature, surface, identification):
    for result, _ in (curvature, surface, identification):
        for r in result.runs.values():
            expected = list(range(int(round(result.scenario.duration * 1000)) + 1))
            # The plant's own log: every period, and every command it applied.
            assert [s.seq for s in raw_truth(r.log)] == expected
            applied = {valve_command_t.decode(d).seq for c, d in raw_events(plant_log(r.log))
                       if c == "SOFTARM_VALVE_CMD"}
            assert applied == set(expected[:-1])
            # The recorder's log of the whole bus is complete: the recorder is
            # in the lockstep (the plant waits for its ack of every clock).
            heard = [plant_state_t.decode(d).seq for c, d in raw_events(r.log) if c == "SOFTARM_PLANT_STATE"]
            assert heard == expected, (r.log, len(heard))
            assert r.metrics["missing_plant_states"] == 0
            commands = {valve_command_t.decode(d).seq for c, d in raw_events(r.log) if c == "SOFTARM_VALVE_CMD"}
            assert applied <= commands
            channels = {c for c, _ in raw_events(r.log)}
            assert {"SOFTARM_STATUS", "SOFTARM_MOCAP", "SOFTARM_CONTACT", "SOFTARM_SIM_CLOCK",
                    "SOFTARM_VALVE_CMD", "SOFTARM_PLANT_STATE", "SOFTARM_RECORDER_ACK"} <= channels
            assert os.path.getsize(r.log) > 1_000_000
