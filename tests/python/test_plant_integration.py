"""The plant's integration against independent references.

- CVODE (through softarm.simulate) against scipy's DOP853 on the same model:
  the right-hand side is written here from the bindings' forward_dynamics,
  with the valve lag integrated as an ODE (the plant carries it in closed form).
- Energy: the change of E = T + V (bindings' energy) equals the actuator work
  minus the damping work (and minus the friction work, recomputed here from
  the friction law and the mass-point velocities by differences).
- Contact onset: a single segment coasting without stiffness or damping toward
  a wall; energy conservation gives the time of arrival as a quadrature.
- The penalty force against k_n phi + d_n phi_dot recomputed from the truth.
"""

import numpy as np
import pytest
from scipy.integrate import quad, simpson, solve_ivp
from scipy.optimize import brentq

import softarm

# A 3-segment arm heavy and long enough that its modes are slow (~1 Hz), so the
# explicit reference integrator and 0.5 ms samples resolve them; gravity in the
# plane exercises G.
ARM3 = {
    "segments": 3,
    "lengths": [0.3, 0.25, 0.2],
    "masses": [0.4, 0.3, 0.2],
    "inertias": [1e-4, 2e-4, 5e-5],
    "stiffness": [0.5, 0.4, 0.3],
    "damping": [0.02, 0.03, 0.015],
    "actuator_gain": [0.01, 0.008, 0.006],
    "gravity": [0.5, -2.0],
    "base": [0.1, -0.2, 0.3],
}
TIME_CONSTANTS = [0.02, 0.03, 0.025, 0.04, 0.05, 0.015]
Q0 = [0.3, -0.2, 0.5]
DQ0 = [0.0, 1.0, -1.0]


def plant_config(robot, period=0.001, friction=None, surfaces=None, contact=None, q0=None, dq0=None,
                 time_constant=0.02, tolerances=(1e-10, 1e-12)):
    plant = {
        "period": period,
        "seed": 4,
        "initial": {"q": q0 if q0 is not None else 0.0, "dq": dq0 if dq0 is not None else 0.0,
                    "pressures": 50.0},
        "integrator": {"rtol": tolerances[0], "atol": tolerances[1]},
        "valves": {"time_constant": time_constant, "p_min": 0.0, "p_max": 150.0},
        "friction": friction or {"viscous": 0.0, "coulomb": 0.0},
    }
    if contact is not None:
        plant["contact"] = contact
    config = {"robot": robot, "plant": plant}
    if surfaces is not None:
        config["surfaces"] = surfaces
    return config


def model_of(robot):
    return softarm.Model(robot["lengths"], robot["masses"], robot["stiffness"], robot["damping"],
                         gravity=robot["gravity"], inertias=robot["inertias"], base=robot["base"])


def reference(robot, rows, t_eval, q0, dq0, time_constants=TIME_CONSTANTS):
    """DOP853 on [q, dq, p] with the valve lag as an ODE, piecewise between rows."""
    model = model_of(robot)
    n = model.n
    alpha = np.array(robot["actuator_gain"])
    T = np.broadcast_to(np.array(time_constants, dtype=float), (2 * n,))
    y = np.concatenate([q0, dq0, np.full(2 * n, 50.0)])
    times = [r[0] for r in rows] + [t_eval[-1]]
    out = np.empty((len(t_eval), 4 * n))
    for k, row in enumerate(rows):
        u = np.array(row[1:])

        def f(_t, x):
            q, dq, p = x[:n], x[n:2 * n], x[2 * n:]
            tau = alpha * (p[0::2] - p[1::2])
            return np.concatenate([dq, model.forward_dynamics(q, dq, tau), (u - p) / T])

        lo, hi = times[k], times[k + 1]
        mask = (t_eval >= lo) & (t_eval <= hi)
        sol = solve_ivp(f, (lo, hi), y, method="DOP853", rtol=1e-12, atol=1e-13,
                        t_eval=t_eval[mask], dense_output=True)
        assert sol.success, sol.message
        out[mask] = sol.y.T
        y = sol.sol(hi)
    return out


@pytest.mark.parametrize("case", ["free", "pressure_step"])
def test_cvode_trajectory_matches_solve_ivp(case):
    rows = [[0.0] + [50.0] * 6]
    if case == "pressure_step":
        rows.append([0.2, 80.0, 40.0, 30.0, 60.0, 55.0, 45.0])
    config = plant_config(ARM3, q0=Q0, dq0=DQ0, time_constant=TIME_CONSTANTS)
    sim = softarm.simulate(config, rows, duration=1.0)
    assert sim.time.shape == (1001,)
    ref = reference(ARM3, rows, sim.time, np.array(Q0), np.array(DQ0))
    n = 3
    assert np.max(np.abs(sim.q - ref[:, :n])) < 1e-8
    assert np.max(np.abs(sim.dq - ref[:, n:2 * n])) < 1e-7
    assert np.max(np.abs(sim.pressures - ref[:, 2 * n:])) < 1e-8
    # The motion is not trivial: it moved far from the start.
    assert np.max(np.abs(sim.q - sim.q[0])) > 0.3


# Three segments of the nominal arm (light: its fast modes make the step
# after a kink small at tight tolerances).
LIGHT3 = {"segments": 3, "lengths": [0.1] * 3, "masses": [0.05] * 3, "inertias": [0.0] * 3,
          "stiffness": [0.4] * 3, "damping": [0.03] * 3, "actuator_gain": [0.004] * 3,
          "gravity": [0.0, 0.0], "base": [0.0, 0.0, 0.0]}


def test_pressure_steps_from_rest_at_the_tightest_and_the_default_tolerance():
    """A level arm at rest (y = 0, f = 0: CVODE's step grows without bound)
    hit by pressure steps, the first at 0.1 s: at rtol = atol = 1e-12 the
    step across that kink ended in CV_ERR_FAILURE (h = 1e-9) before the plant
    restarted the method there. Against DOP853 at rtol 1e-12, at the tightest
    tolerance the config accepts and at config/plant.yaml's."""
    dp = lambda *v: [x for d in v for x in (50.0 + d / 2, 50.0 - d / 2)]  # noqa: E731
    rows = [[0.0] + dp(0, 0, 0), [0.1] + dp(40, 40, 40), [0.25] + dp(-40, 0, 0),
            [0.3] + dp(-40, 30, -10), [0.301] + dp(-38, 30, -10)]
    n, duration = 3, 0.4
    ref = None
    for (rtol, atol), bound in (((1e-12, 1e-12), 1e-9), ((1e-6, 1e-5), 1e-3)):
        config = plant_config(LIGHT3, time_constant=0.02, tolerances=(rtol, atol))
        sim = softarm.simulate(config, rows, duration=duration)
        if ref is None:
            ref = reference(LIGHT3, rows, sim.time, np.zeros(n), np.zeros(n), time_constants=0.02)
        err_q = np.max(np.abs(sim.q - ref[:, :n]))
        err_dq = np.max(np.abs(sim.dq - ref[:, n:2 * n]))
        print(f"rtol {rtol:g}, atol {atol:g}: |q - ref| {err_q:.2e}, |dq - ref| {err_dq:.2e}, "
              f"restarts after command changes {sim.stats['command_restarts']}")
        assert np.all(sim.q[sim.time <= 0.1] == 0.0)  # at rest until the first step
        assert np.max(np.abs(sim.q)) > 0.2
        assert err_q < bound and err_dq < 10 * bound


def mass_point_velocities(model, q, dq, h=1e-6):
    """(n, 2) velocities of the chord midpoints, by central differences along dq."""
    def centers(x):
        frames = model.forward_kinematics(x)[:, :2]
        return 0.5 * (frames[:-1] + frames[1:])
    return (centers(q + h * dq) - centers(q - h * dq)) / (2 * h)


@pytest.mark.parametrize("with_friction", [False, True])
def test_energy_change_equals_actuator_minus_dissipated_work(with_friction):
    friction = None
    viscous, coulomb, g_n, eps = 0.05, 0.02, 9.81, 0.05
    if with_friction:
        friction = {"viscous": viscous, "coulomb": coulomb, "normal_acceleration": g_n,
                    "regularization_velocity": eps}
    rows = [[0.0] + [50.0] * 6, [0.2, 80.0, 40.0, 30.0, 60.0, 55.0, 45.0]]
    # 0.1 ms samples: Simpson resolves the fastest mode (~200 rad/s) to ~1e-9.
    config = plant_config(ARM3, period=0.0001, friction=friction, q0=Q0, dq0=DQ0,
                          time_constant=TIME_CONSTANTS)
    sim = softarm.simulate(config, rows, duration=1.0)
    model = model_of(ARM3)
    alpha = np.array(ARM3["actuator_gain"])
    D = np.array(ARM3["damping"])
    masses = np.array(ARM3["masses"])
    energy = np.array([sum(model.energy(q, dq)) for q, dq in zip(sim.q, sim.dq)])
    tau = alpha * (sim.pressures[:, 0::2] - sim.pressures[:, 1::2])
    power = np.einsum("ki,ki->k", tau, sim.dq) - np.einsum("i,ki,ki->k", D, sim.dq, sim.dq)
    damping_work = simpson(np.einsum("i,ki,ki->k", D, sim.dq, sim.dq), x=sim.time)
    if with_friction:
        for k, (q, dq) in enumerate(zip(sim.q, sim.dq)):
            v = mass_point_velocities(model, q, dq)
            speed2 = np.sum(v * v, axis=1)
            f = -(viscous + coulomb * masses * g_n / np.sqrt(speed2 + eps * eps))[:, None] * v
            power[k] += np.sum(f * v)
    # tau has a kink at the pressure step: integrate each smooth piece.
    step = int(np.argmin(np.abs(sim.time - 0.2)))
    work = simpson(power[:step + 1], x=sim.time[:step + 1]) + simpson(power[step:], x=sim.time[step:])
    change = energy[-1] - energy[0]
    assert damping_work > 1e-3  # the check is not vacuous
    assert abs(change - work) < 1e-7 * damping_work, (change, work)


# --- contact onset in closed form --------------------------------------------------------------

L1, MU1, Q_START, DQ_START, Q_HIT = 0.1, 0.05, 0.3, 2.0, 0.8


def chord(q):
    return L1 * np.array([np.sin(q) / q, (1.0 - np.cos(q)) / q])


def chord_derivative(q):
    return L1 * np.array([(q * np.cos(q) - np.sin(q)) / q**2, (q * np.sin(q) - 1.0 + np.cos(q)) / q**2])


def inertia1(q):
    """B(q) of one segment: the mass at the chord midpoint r(q)/2, no rotational inertia."""
    d = chord_derivative(q)
    return MU1 * (d @ d) / 4.0


WALL_Y = float(chord(Q_HIT)[1])
SINGLE = {"segments": 1, "lengths": L1, "masses": MU1, "stiffness": 0.0, "damping": 0.0,
          "actuator_gain": 0.004}
WALL = [{"name": "wall", "type": "line", "a": [1.0, WALL_Y], "b": [-1.0, WALL_Y]}]  # outward -y


def onset_time_closed_form():
    # No stiffness, damping, gravity or torque: B(q) dq^2 / 2 is conserved, so
    # dt = sqrt(B(q) / B(q0)) dq / dq0 up to the first touch at q = Q_HIT.
    assert abs(brentq(lambda q: chord(q)[1] - WALL_Y, Q_START, 1.5, xtol=1e-15) - Q_HIT) < 1e-12
    value, error = quad(lambda q: np.sqrt(inertia1(q) / inertia1(Q_START)) / DQ_START, Q_START,
                        Q_HIT, epsabs=1e-14, epsrel=1e-13)
    assert error < 1e-12
    return value


def test_single_segment_inertia_matches_the_binding():
    model = softarm.Model([L1], [MU1], [0.0], [0.0])
    for q in (0.3, 0.55, 0.8):
        assert abs(model.inertia([q])[0, 0] - inertia1(q)) < 1e-12 * inertia1(q)


@pytest.mark.parametrize("tolerances", [(1e-10, 1e-12), (1e-12, 1e-12)])
def test_contact_onset_time_is_located_exactly(tolerances):
    contact = {"points": "tip", "stiffness": 1000.0, "damping": 0.5, "friction": 0.0}
    config = plant_config(SINGLE, surfaces=WALL, contact=contact, q0=Q_START, dq0=DQ_START,
                          tolerances=tolerances)
    sim = softarm.simulate(config, [[0.0, 50.0, 50.0]], duration=0.4)
    onsets = sim.events("onset")
    assert len(onsets) >= 1
    expected = onset_time_closed_form()
    assert 0.1 < expected < 0.4
    assert abs(onsets[0] - expected) < 1e-6, (onsets[0], expected)
    # Nothing before the onset, and the arm bounced off (released) afterwards.
    assert sim.event_kind[0] == "onset"
    assert sim.event_frame[0] == 1 and sim.event_surface[0] == 0
    assert len(sim.events("release")) >= 1 and sim.events("release")[0] > onsets[0]
    assert not sim.in_contact[sim.time < expected].any()
    assert np.all(sim.contact_force[sim.time < expected] == 0.0)


@pytest.mark.parametrize("damping,friction", [(0.5, 0.3), (3.0, 0.0)])
def test_contact_force_is_the_penalty_law_and_never_pulls(damping, friction):
    k_n, eps = 1000.0, 1e-3
    contact = {"points": "tip", "stiffness": k_n, "damping": damping, "friction": friction,
               "regularization_velocity": eps}
    config = plant_config(SINGLE, period=0.0002, surfaces=WALL, contact=contact, q0=Q_START,
                          dq0=DQ_START)
    sim = softarm.simulate(config, [[0.0, 50.0, 50.0]], duration=0.4)
    model = softarm.Model([L1], [MU1], [0.0], [0.0])
    phi = sim.tip[:, 1] - WALL_Y                         # penetration (the wall is above)
    velocity = np.array([model.jacobian(q) @ dq for q, dq in zip(sim.q, sim.dq)])
    phi_dot = velocity[:, 1]
    law = k_n * phi + damping * phi_dot
    fn = -sim.contact_force[:, 1]                        # along the outward normal -y
    pressing = sim.in_contact
    assert pressing.sum() > 20
    assert np.all(fn >= 0.0)
    assert np.all(sim.contact_force[~pressing] == 0.0)
    assert np.all(phi[pressing] > -1e-12)
    np.testing.assert_allclose(fn[pressing], law[pressing], rtol=1e-9, atol=1e-9)
    vt = velocity[pressing, 0]
    np.testing.assert_allclose(sim.contact_force[pressing, 0],
                               -friction * fn[pressing] * vt / np.sqrt(vt * vt + eps * eps),
                               rtol=1e-9, atol=1e-9)
    # Penetrating but not pressing: only when the law would pull (the arm leaves
    # faster than the spring relaxes), and then there is no force at all.
    separating = (phi > 1e-9) & ~pressing
    assert np.all(law[separating] <= 1e-9)
    if damping == 3.0:
        assert separating.sum() > 0  # this case does reach the never-pull regime
    np.testing.assert_allclose(sim.tip_contact_force, sim.contact_force, atol=0)
    np.testing.assert_allclose(sim.penetration, np.maximum(phi, 0.0), atol=1e-12)
