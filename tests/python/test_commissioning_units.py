"""Commissioning's pieces without an arm: the pulse plan, its judgement, the record.

The judgement is checked on curvature changes built from the static response
of the arm (K q = α Δp on a level plane: only the pulsed segment bends, by
α step / k), then on what a swapped chamber pair and a wrong body→segment map
make of them. The record is written here and judged by the core's check (the
daemon's, softarm.commissioning_problem).
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import softarm
from softarm.commission import check_record, judge, plan, write_record

N, P_BIAS, STEP = 5, 50.0, 10.0
ALPHA, K = 0.004, 0.4  # config/robot.yaml's nominal gain and stiffness


def _static_response(pressures, tubing=None, body_order=None):
    """Δq at rest for chamber pressures, through a tubing map (chamber j fed by valve tubing[j])
    and read through a body order (segment i's angle read from body_order[i])."""
    p = np.asarray(pressures)
    if tubing is not None:
        p = p[np.asarray(tubing)]
    tau = ALPHA * (p[0::2] - p[1::2])
    q = tau / K
    if body_order is not None:  # segment frames' absolute angles permuted, curvatures re-derived
        angles = np.cumsum(q)[np.asarray(body_order)]
        q = np.diff(np.concatenate([[0.0], angles]))
    return q


def _judge_all(**wiring):
    rest = np.zeros((10, N))
    results = []
    for pulse in plan(N, P_BIAS, STEP, [ALPHA] * N):
        dq = _static_response(pulse.pressures, **wiring) - _static_response([P_BIAS] * (2 * N), **wiring)
        noise = np.random.default_rng(pulse.index).normal(0.0, 1e-3, (10, N))
        results.append(judge(pulse, rest + noise, dq + noise, min_response=0.02))
    return results


def test_plan_pulses_every_chamber_once_with_the_expected_sign():
    pulses = plan(N, P_BIAS, STEP, [ALPHA, ALPHA, -ALPHA, ALPHA, ALPHA])
    assert [(p.segment, p.chamber) for p in pulses] == [(i, c) for i in range(1, N + 1) for c in "ab"]
    for p in pulses:
        raised = [k for k, v in enumerate(p.pressures) if v != P_BIAS]
        assert raised == [p.index] and p.pressures[p.index] == P_BIAS + STEP
    assert [p.expected_sign for p in pulses[4:6]] == [-1, 1]  # segment 3 has a negative gain
    with pytest.raises(ValueError, match="step must be > 0"):
        plan(N, P_BIAS, 0.0, [ALPHA] * N)


def test_the_right_wiring_passes_every_chamber():
    results = _judge_all()
    assert all(r.passed for r in results), [r.reason for r in results if not r.passed]
    assert [r.moved_segment for r in results] == [i for i in range(1, N + 1) for _ in "ab"]


def test_a_swapped_chamber_pair_is_caught_as_bending_the_wrong_way():
    tubing = list(range(2 * N))
    tubing[2], tubing[3] = 3, 2  # segment 2's chambers a and b swapped
    results = _judge_all(tubing=tubing)
    failed = [r for r in results if not r.passed]
    assert [(r.segment, r.chamber) for r in failed] == [(2, "a"), (2, "b")]
    assert all("bent the wrong way" in r.reason and "positive feedback" in r.reason for r in failed)


def test_a_wrong_body_to_segment_map_is_caught_as_another_segment_moving():
    # The markers of segments 2 and 3 swapped. Pulsing segment 2 turns frames 2..n
    # alike, which the swap cannot show in angles; pulsing segment 3 moves frame 3
    # alone, read as frame 2: segments 2, 3 and 4 appear to bend, 2 the most.
    results = _judge_all(body_order=[0, 2, 1, 3, 4])
    failed = {(r.segment, r.chamber): r for r in results if not r.passed}
    assert set(failed) == {(3, "a"), (3, "b")}, {k: r.reason for k, r in failed.items()}
    assert all("moved most" in r.reason or "nearly as much" in r.reason for r in failed.values())


def test_nothing_moving_is_no_supply_or_no_tracking():
    pulse = plan(N, P_BIAS, STEP, [ALPHA] * N)[0]
    r = judge(pulse, np.zeros((5, N)), np.full((5, N), 1e-3), min_response=0.02)
    assert not r.passed and r.moved_segment == 0 and "no segment moved" in r.reason


def test_record_is_judged_by_the_core_against_its_config(tmp_path):
    robot = tmp_path / "robot.yaml"
    robot.write_text((softarm_config_dir() / "robot.yaml").read_text())
    doc = yaml.safe_load((softarm_config_dir() / "controller.yaml").read_text())
    doc["robot_file"] = "robot.yaml"
    config = tmp_path / "controller.yaml"
    config.write_text(yaml.safe_dump(doc, sort_keys=False))
    record = tmp_path / "commissioning.yaml"
    assert "no commissioning record" in check_record(record, config)

    write_record(record, config, _judge_all(), lcm_url="udpm://239.255.76.67:7667?ttl=0")
    written = yaml.safe_load(record.read_text())
    assert written["passed"] is True and written["config_hash"] == softarm.config_hash(str(config))
    assert len(written["chambers"]) == 2 * N
    assert check_record(record, config) == ""

    robot.write_text(robot.read_text() + "\n# recalibrated\n")
    assert "is for another config" in check_record(record, config)

    tubing = list(range(2 * N))
    tubing[0], tubing[1] = 1, 0
    write_record(record, config, _judge_all(tubing=tubing))
    problem = check_record(record, config)
    assert "failed: chamber 1a: segment 1 bent the wrong way" in problem, problem


def softarm_config_dir():
    from softarm import paths

    return paths.repo_root() / "config"
