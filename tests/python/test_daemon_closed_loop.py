"""The real daemon against the real plant in lockstep (issue 5, item 7).

softarm-controller --clock sim and softarm-plant --clock sim talk over real LCM
in a private network namespace; this test is the operator: it sends the tasks
on SOFTARM_TASK and reads SOFTARM_STATUS and the plant's ground truth
(SOFTARM_PLANT_STATE). The closed loops must reproduce what the in-process
tests establish for the core (tests/cpp/controller_test.cpp, test_impedance.py):

- curvature: a constant reference on a plant whose stiffness and actuator gain
  differ from the controller's nominal ones settles short by the offset the
  mismatch predicts (computed here from the two configs, not by the code under
  test); the integral term removes it.
- impedance: the surface-following task goes APPROACHING → EXPLORING →
  ARRIVED on the circle, keeps contact while exploring, does not dig in, and
  ends at the target within the arrival tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

import softarm
from daemon_support import (CONTROLLER_CONFIG, N, PLANT_CONFIG, PLANT_STATE, STATUS, TASK, S, Session,
                            T, constant_curvature, edited_controller_config, effective_config, task)
from lcm_netns import netns  # noqa: F401 (fixture)
from softarm.plant_state_t import plant_state_t


@pytest.fixture
def session(netns, tmp_path):  # noqa: F811 (the fixture above)
    s = Session(tmp_path)
    yield s
    s.close()


def start_lockstep(session, controller_config=CONTROLLER_CONFIG, plant_config=PLANT_CONFIG):
    truth = session.bus.collect(PLANT_STATE, plant_state_t)
    session.start_daemon(controller_config, "sim")
    session.start_plant(plant_config, "sim")
    session.wait_status(lambda s: s.utime >= 100_000, 20.0, "the daemon ticking on the plant's clock")
    return truth


def window(truth, t_from_us, t_to_us):
    rows = [m for m in truth if t_from_us <= m.utime <= t_to_us]
    assert rows, f"no plant state between {t_from_us} and {t_to_us} us"
    return rows


# ---- curvature ----------------------------------------------------------------------------
# Bending toward -y keeps the arm away from the obstacle of the shipped plant
# config (a disc above the straight arm); contact would add its force to the offset.
TARGET = -0.2
SETTLE_S = 12.0  # the integral's time constant is ~K_true / (0.9 I_q) ≈ 2.7 s


def predicted_offset_free_curvature(q_ref: float) -> np.ndarray:
    """Steady state without the integral: the law's τ = K q̄ (q̄ constant, q̇ = 0) acts on the
    plant through its own actuator gain against its own stiffness: q = (α_p/α_c) K_c q̄ / K_p."""
    nominal = softarm.load_robot_config(str(CONTROLLER_CONFIG.parent / "robot.yaml"))
    true = softarm.load_robot_config(str(PLANT_CONFIG))
    return (true["actuator_gain"] / nominal["actuator_gain"]) * nominal["stiffness"] * q_ref / true["stiffness"]


def run_curvature(session, use_integral: bool):
    truth = start_lockstep(session)
    session.send(TASK, constant_curvature([TARGET] * N, use_integral, utime=session.now_utime()))
    status = session.wait_status(lambda s: s.state == S.STATE_TRACKING, 5.0, "TRACKING")
    t0 = status.utime
    session.wait(lambda: truth and truth[-1].utime >= t0 + SETTLE_S * 1e6, 90.0,
                 f"{SETTLE_S} s of simulated tracking")
    last = window(truth, t0 + (SETTLE_S - 1.0) * 1e6, t0 + SETTLE_S * 1e6)
    q = np.mean([m.q for m in last], axis=0)
    assert not any(m.in_contact for m in window(truth, t0, t0 + SETTLE_S * 1e6)), "the arm touched the obstacle"
    final = session.statuses[-1]
    assert final.state == S.STATE_TRACKING and final.fault_reason == "", final.fault_reason
    np.testing.assert_allclose(final.q_ref, [TARGET] * N)
    return q, final


def test_curvature_offset_without_integral(session):
    q, status = run_curvature(session, use_integral=False)
    predicted = predicted_offset_free_curvature(TARGET)
    offset = np.abs(TARGET - predicted)  # 0.25 |q̄| for the shipped configs
    assert np.all(offset > 0.01), "the configs must differ for this test to mean anything"
    # As in-process: the settled posture is the mismatch's, within 20 % of the offset.
    np.testing.assert_array_less(np.abs(q - predicted), 0.2 * offset)
    np.testing.assert_array_equal(status.integral_q, np.zeros(N))


def test_curvature_integral_removes_the_offset(session):
    q, status = run_curvature(session, use_integral=True)
    offset = np.abs(TARGET - predicted_offset_free_curvature(TARGET))
    # As in-process: the integral leaves less than 5 % of the offset.
    np.testing.assert_array_less(np.abs(q - TARGET), 0.05 * offset)
    # And it is the integral that does it: its steady state supplies the torque
    # the nominal K q̄ lacks, I_q ∫ = (K_p/α_p·α_c − K_c) q̄ (same sign as q̄).
    assert np.all(np.sign(status.integral_q) == np.sign(TARGET))


# ---- impedance (surface following) -----------------------------------------------------------
# The shipped plant (config/plant.yaml: its circle is the controller's, contact
# k_n = 2000 N/m) and the shipped controller config with the gains of
# config/scenarios/surface_following.yaml (its comment says why): the Cartesian
# damping D_c = 5 N s/m, chosen against the in-process plant of
# test_impedance.py (which applies any torque, has no valves, no mocap and no
# torque filter), drives the real actuation into its pressure limits and a
# limit cycle that never reaches the surface; D_c = 1.5 N s/m with K_c =
# diag(40, 20) N/m is what the full loop needs to hold the target well inside ε.
IMPEDANCE_EDITS = {"controller.impedance.damping": "[1.5, 1.5]",
                   "controller.impedance.stiffness": "[40.0, 20.0]"}


def test_impedance_surface_following_arrives(session, tmp_path):
    controller = edited_controller_config(tmp_path, "impedance", IMPEDANCE_EDITS)
    cfg = effective_config(controller)
    assert cfg["controller.contact.surface"] == "circle"
    center, radius = np.array([0.35, 0.25]), 0.1
    text = controller.read_text()
    assert "center: [0.35, 0.25]" in text and "radius: 0.1" in text
    plant_text = PLANT_CONFIG.read_text()
    assert "center: [0.35, 0.25]" in plant_text and "radius: 0.1" in plant_text, \
        "the plant's obstacle is the controller's circle"

    truth = start_lockstep(session, controller, PLANT_CONFIG)
    session.send(TASK, task(T.MODE_IMPEDANCE, utime=session.now_utime()))  # default surface and targets
    started = session.wait_status(lambda s: s.state == S.STATE_APPROACHING, 5.0, "APPROACHING")
    arrived = session.wait_status(lambda s: s.state == S.STATE_ARRIVED, 60.0, "ARRIVED")
    session.wait(lambda: truth and truth[-1].utime >= arrived.utime + 1_000_000, 30.0,
                 "one second of holding at the target")
    final = session.statuses[-1]
    assert final.state == S.STATE_ARRIVED, final.state

    # Exactly Algorithm 1's nominal path, with the Controller's reasons.
    path = [(t.from_state, t.to_state, t.reason) for t in final.transitions]
    assert path[-3:] == [
        (S.STATE_IDLE, S.STATE_APPROACHING, "task IMPEDANCE"),
        (S.STATE_APPROACHING, S.STATE_EXPLORING, "contact detected"),
        (S.STATE_EXPLORING, S.STATE_ARRIVED, "target reached"),
    ], path
    t_explore, t_arrive = final.transitions[-2].utime, final.transitions[-1].utime
    assert t_arrive - started.utime <= 8_000_000, "arrival within 8 s (as in-process)"

    exploring = window(truth, t_explore, t_arrive)
    assert len(exploring) > 100
    assert np.mean([m.in_contact for m in exploring]) >= 0.9, "contact kept while exploring"
    assert max(m.penetration for m in truth) <= 0.005, "penetration at most 5 mm"

    # At the end, from the plant's true tip: Algorithm 1's tangential error
    # n∥ᵀ(x − x_d), x_d = x_t − n⊥ δ with n∥, n⊥ at the tip (so it is n∥ᵀ(x − x_t)),
    # is well within ε (half of it: a check that passes by a few percent is one change of
    # machine or seed from failing), and the tip is next to x_t.
    x_t = np.array(cfg["controller.contact.x_target"])
    delta, eps = cfg["controller.contact.delta"], cfg["controller.contact.epsilon"]
    tip = np.array(truth[-1].tip[:2])
    normal = (tip - center) / np.linalg.norm(tip - center)
    tangent = np.array([-normal[1], normal[0]])
    x_d = x_t - normal * delta
    assert abs(tangent @ (tip - x_d)) <= 0.5 * eps, (tip, x_d)
    # The set point the daemon holds is Algorithm 1's of its arrival tick, x_t − n⊥ δ with the
    # outward unit normal at the contact point of that tick, a few millimetres from the final tip.
    n_held = (x_t - np.array(final.x_d)) / delta
    assert np.linalg.norm(n_held) == pytest.approx(1.0, abs=1e-9), final.x_d
    assert np.linalg.norm(n_held - normal) <= 0.05, (n_held, normal)
    assert np.linalg.norm(tip - x_t) <= 0.01, (tip, x_t)
    assert truth[-1].in_contact
