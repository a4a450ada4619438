"""Surface following through the bindings: the Cartesian impedance law (notes
Eq. 1) against numpy, the surface and state-machine bindings, and the closed
loop (Algorithm 1) on a plant whose parameters differ from the controller's.
"""

import numpy as np
import pytest

import softarm

N = 5
NOMINAL = dict(lengths=[0.1] * N, masses=[0.05] * N, stiffness=[0.4] * N, damping=[0.03] * N)


def random_model(rng, n):
    return softarm.Model(
        rng.uniform(0.05, 0.2, n),
        rng.uniform(0.02, 0.1, n),
        rng.uniform(0.1, 1.0, n),
        rng.uniform(0.01, 0.1, n),
        gravity=rng.uniform(-9.81, 9.81, 2),
        inertias=rng.uniform(1e-5, 1e-4, n),
        base=(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3)),
    )


def law_reference(m, q, dq, x_d, n_par, s, g):
    """Eq. 1 evaluated in numpy from the model's J, C, G, K (s: the integral, already updated)."""
    J = m.jacobian(q)
    x = m.tip_position(q)
    Kc, Dc = np.diag(g["stiffness"]), np.diag(g["damping"])
    tau = (
        J.T @ (Kc @ (x_d - x) - Dc @ J @ dq)
        + m.coriolis(q, dq) @ dq
        + m.gravity(q)
        + m.stiffness() @ q
        + g["integral_gain"] * J.T @ n_par * s
    )
    if g.get("null_space"):
        N_proj = np.eye(len(q)) - J.T @ np.linalg.inv(J @ J.T) @ J
        tau = tau + N_proj @ (g["null_stiffness"] * (g["posture"] - q) - g["null_damping"] * dq)
    return tau


def make_gains(g):
    return softarm.ImpedanceGains(
        g["stiffness"],
        g["damping"],
        integral_gain=g["integral_gain"],
        integral_limit=g["integral_limit"],
        null_space=g.get("null_space", False),
        posture=g.get("posture"),
        null_stiffness=g.get("null_stiffness", 0.0),
        null_damping=g.get("null_damping", 0.0),
    )


# The null-space term only for n >= 3 (with n <= 2 there is no null space).
@pytest.mark.parametrize("n, null_space", [(1, False), (2, False), (3, False), (5, False),
                                           (8, False), (3, True), (5, True), (8, True)])
def test_law_matches_numpy_with_and_without_integral(n, null_space):
    rng = np.random.default_rng(100 + n + 1000 * null_space)
    for _ in range(5):
        m = random_model(rng, n)
        g = dict(
            stiffness=rng.uniform(2, 30, 2),
            damping=rng.uniform(0.2, 3, 2),
            integral_gain=rng.uniform(1, 50),
            integral_limit=0.01,
            null_space=null_space,
            posture=rng.uniform(-0.5, 0.5, n),
            null_stiffness=rng.uniform(0.01, 0.3),
            null_damping=rng.uniform(0.001, 0.03),
        )
        ctl = softarm.ImpedanceController(m, make_gains(g))
        s = 0.0
        dt = 1e-3
        for k in range(30):
            q = rng.uniform(-1, 1, n)
            dq = rng.uniform(-2, 2, n)
            x_d = m.tip_position(q) + rng.uniform(-0.05, 0.05, 2)
            phi = rng.uniform(-np.pi, np.pi)
            n_par = np.array([np.cos(phi), np.sin(phi)])
            integrate = k % 3 != 2  # some ticks hold the integral
            if integrate:
                s = float(np.clip(s + n_par @ (x_d - m.tip_position(q)) * dt, -0.01, 0.01))
            tau = ctl.compute(q, dq, x_d, n_par, integrate, dt)
            ref = law_reference(m, q, dq, x_d, n_par, s, g)
            assert ctl.integral == pytest.approx(s, abs=1e-15)
            assert np.linalg.norm(tau - ref) <= 1e-10 * np.linalg.norm(ref)
            np.testing.assert_allclose(ctl.tip, m.tip_position(q), atol=1e-14)
            np.testing.assert_allclose(ctl.tip_velocity, m.jacobian(q) @ dq, atol=1e-12)


def test_integral_term_off_when_not_exploring():
    rng = np.random.default_rng(3)
    m = random_model(rng, 4)
    g = dict(stiffness=[10.0, 10.0], damping=[1.0, 1.0], integral_gain=30.0, integral_limit=0.05)
    ctl = softarm.ImpedanceController(m, make_gains(g))
    q, dq = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
    x_d = m.tip_position(q) + [0.02, 0.0]
    for _ in range(10):
        ctl.compute(q, dq, x_d, [1.0, 0.0], True, 1e-3)
    s = ctl.integral
    assert s == pytest.approx(10 * 0.02 * 1e-3, rel=1e-12)
    # Approaching: n_par = 0 and no integration; the law is the plain impedance.
    tau = ctl.compute(q, dq, x_d, [0.0, 0.0], False, 1e-3)
    assert ctl.integral == s
    ref = law_reference(m, q, dq, x_d, np.zeros(2), 0.0, g)
    assert np.linalg.norm(tau - ref) <= 1e-11 * np.linalg.norm(ref)
    ctl.reset_integral()
    assert ctl.integral == 0.0


def test_bad_arguments_raise():
    m = softarm.Model(**NOMINAL)
    ctl = softarm.ImpedanceController(m, softarm.ImpedanceGains(10.0, 1.0))
    with pytest.raises(ValueError, match="q"):
        ctl.compute(np.zeros(4), np.zeros(5), [0, 0], [0, 0], False, 1e-3)
    with pytest.raises(ValueError, match="n_par"):
        ctl.compute(np.zeros(5), np.zeros(5), [0, 0], [0, 0, 1], False, 1e-3)
    with pytest.raises(ValueError, match="stiffness"):
        softarm.ImpedanceGains([-1.0, 1.0], 1.0)
    with pytest.raises(ValueError, match="posture"):
        softarm.ImpedanceController(m, softarm.ImpedanceGains(1.0, 1.0, posture=np.zeros(3)))
    with pytest.raises(TypeError):
        softarm.ImpedanceController("not a model", softarm.ImpedanceGains(1.0, 1.0))
    with pytest.raises(ValueError, match="radius"):
        softarm.Surface.circle([0, 0], 0.0)
    with pytest.raises(ValueError, match="points"):
        softarm.Surface.polyline(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="force_on"):
        softarm.ContactConfig([0, 0], [1, 0], force_on=0.01, force_off=0.02)


def test_surfaces_closed_forms():
    c, r = np.array([0.35, 0.25]), 0.1
    circle = softarm.Surface.circle(c, r)
    for phi in np.linspace(-np.pi, np.pi, 13):
        u = np.array([np.cos(phi), np.sin(phi)])
        p = circle.closest(c + 0.3 * u)
        np.testing.assert_allclose(p.point, c + r * u, atol=1e-15)
        np.testing.assert_allclose(p.normal, u, atol=1e-15)
        np.testing.assert_allclose(p.tangent, [-u[1], u[0]], atol=1e-15)
        assert p.signed_distance == pytest.approx(0.2, abs=1e-15)
    line = softarm.Surface.line([1.0, 0.15], [0.0, 0.15])
    p = line.closest([0.3, 0.1])
    np.testing.assert_allclose(p.point, [0.3, 0.15])
    np.testing.assert_allclose(p.normal, [0.0, -1.0])
    assert p.signed_distance == pytest.approx(0.05)
    chain = softarm.Surface.polyline([[0, 0], [1, 0], [1, -1]])
    p = chain.closest([1.3, 0.4])  # convex vertex region: normal from the vertex to x
    np.testing.assert_allclose(p.normal, [0.6, 0.8], atol=1e-15)
    assert p.signed_distance == pytest.approx(0.5)
    assert chain.kind == "polyline" and chain.points.shape == (3, 2)


def test_state_machine_bindings():
    surface = softarm.Surface.line([0.0, 0.0], [1.0, 0.0])  # outward +y
    cfg = softarm.ContactConfig([0.2, 0.0], [0.6, 0.0], delta=0.005, approach_delta=0.003,
                                settle_time=0.0)
    sm = softarm.ContactStateMachine(cfg, surface, transition_log_capacity=2)
    assert sm.state == softarm.ContactState.IDLE
    assert sm.start(1.0)
    out = sm.update(1.1, [0.3, 0.1], [0.0, 0.0], True)
    np.testing.assert_allclose(out.x_d, [0.2, -0.003])
    out = sm.update(1.2, [0.3, 0.0], [0.0, 0.06], True)
    assert sm.state == softarm.ContactState.EXPLORING and out.exploring and out.in_contact
    np.testing.assert_allclose(out.x_d, [0.6, -0.005])
    np.testing.assert_allclose(out.n_par, [-1.0, 0.0])
    assert sm.fault(1.3, "made-up reason")
    assert [(t.time, t.to_state.name, t.reason) for t in sm.transitions] == [
        (1.2, "EXPLORING", "contact detected"),
        (1.3, "FAULT", "made-up reason"),
    ]
    assert sm.transition_count == 3
    assert not sm.start(1.4)
    assert sm.clear_fault(1.5) and sm.state == softarm.ContactState.IDLE


@pytest.mark.parametrize("surface_kind", ["line", "circle"])
def test_state_machine_is_algorithm1_every_tick(surface_kind):
    """Through the bindings: a tip sliding along the surface (pressed 0.5..1.5 mm in), each
    tick's x_d, n∥, n⊥ and arrival against Algorithm 1 lines 7-9 written here from the
    primitive's closed form at the point closest to x (not through softarm.Surface)."""
    delta, eps = 0.02, 0.005
    if surface_kind == "line":
        a, b = np.array([0.55, 0.05]), np.array([0.25, 0.21])
        d = (b - a) / np.linalg.norm(b - a)
        normal_at = lambda x: np.array([-d[1], d[0]])  # noqa: E731  (outward: left of a -> b)
        point_at = lambda s: a + s * d  # noqa: E731
        s0, s_t = 0.3, 0.2
        surface = softarm.Surface.line(a, b)
    else:
        c, r = np.array([0.35, 0.25]), 0.1
        normal_at = lambda x: (x - c) / np.linalg.norm(x - c)  # noqa: E731
        point_at = lambda s: c + r * np.array([np.cos(s), np.sin(s)])  # noqa: E731
        s0, s_t = -np.pi / 4, np.radians(-100.0)
        surface = softarm.Surface.circle(c, r)
    x0, x_t = point_at(s0), point_at(s_t)
    sm = softarm.ContactStateMachine(softarm.ContactConfig(
        x0, x_t, delta=delta, epsilon=eps, settle_time=0.0, approach_delta=0.012), surface)
    sm.start(0.0)
    held = None
    ticks = 4000
    for k in range(1, ticks + 500):
        u = max(0.0, 1.0 - k / ticks)
        on = point_at(s_t + (s0 - s_t) * u * u)
        x = on - (0.001 + 0.0005 * np.sin(0.013 * k)) * normal_at(on)
        out = sm.update(1e-3 * k, x, [0.0, 0.1], True)
        if held is None:
            n_perp = normal_at(x)
            n_par = np.array([-n_perp[1], n_perp[0]])
            x_d = x_t - n_perp * delta
            np.testing.assert_allclose(out.n_perp, n_perp, atol=1e-12, err_msg=f"tick {k}")
            np.testing.assert_allclose(out.n_par, n_par, atol=1e-12, err_msg=f"tick {k}")
            np.testing.assert_allclose(out.x_d, x_d, atol=1e-12, err_msg=f"tick {k}")
            arrive = abs(n_par @ (x - x_d)) <= eps
            expected = softarm.ContactState.ARRIVED if arrive else softarm.ContactState.EXPLORING
            assert sm.state == expected, f"tick {k}"
            if arrive:
                held = (x_d, n_par)
        else:
            assert sm.state == softarm.ContactState.ARRIVED
            np.testing.assert_allclose(out.x_d, held[0], atol=1e-12)
            np.testing.assert_allclose(out.n_par, held[1], atol=1e-12)
    assert held is not None


# ---- closed loop -----------------------------------------------------------------
#
# The plant is the bindings' forward dynamics of a "true" arm (stiffness +20 %,
# damping +30 %, mass +10 % over the controller's nominal model) with a penalty
# contact force at the tip written here: f_n = k_n phi + d_n dphi/dt for the
# penetration phi > 0, never pulling, with regularised Coulomb friction.
#
# The arm is numerically stiff: the distal RPPR modes have tiny inertia (the
# smallest eigenvalue of B is ~4e-8 kg m^2) against d_i = 0.039 N m s, which
# puts a real eigenvalue near -9e5 1/s. A fixed-step explicit RK4 at 1 kHz is
# unstable on it (it would need steps of ~3 us) and scipy's BDF per 1 ms
# interval costs ~3 ms of wall time per tick, so the plant is integrated with a
# linearly implicit Euler step (two 0.5 ms substeps per controller tick), implicit
# in the stiff linear parts (K, D and the contact spring/damper through J):
#   (B + h D' + h^2 K') dv = h (B a(q, v) - h K' v),  q += h (v + dv),  v += dv,
# with a(q, v) = forward_dynamics(q, v, tau, f_ext(q, v)) and K' = K + k_n J^T n n^T J,
# D' = D + d_n J^T n n^T J while in contact. tau is zero-order held over the tick.

K_N, D_N, MU, V_SLIP = 200.0, 2.0, 0.05, 0.01
DT = 1e-3
# The defaults this test establishes for config/controller.yaml.
GAINS = dict(stiffness=[20.0, 20.0], damping=[5.0, 5.0], integral_gain=10.0, integral_limit=0.1)
CONTACT = dict(delta=0.005, approach_delta=0.012, epsilon=0.005, settle_time=0.5,
               settle_speed=0.005, contact_lost_time=0.2, force_on=0.05, force_off=0.02)


class Circle:
    def __init__(self, center, radius):
        self.c, self.r = np.asarray(center, float), radius

    def penetration(self, x):  # (phi, outward normal)
        d = x - self.c
        rho = np.linalg.norm(d)
        return self.r - rho, d / rho

    def on_surface(self, deg):
        a = np.radians(deg)
        return self.c + self.r * np.array([np.cos(a), np.sin(a)])


class Line:
    def __init__(self, y):
        self.y = y

    def penetration(self, x):  # obstacle above y
        return x[1] - self.y, np.array([0.0, -1.0])


def contact_force(plant, obstacle, q, dq):
    """Penalty force at the tip and the contact normal (None when not touching)."""
    phi, n = obstacle.penetration(plant.tip_position(q))
    if phi <= 0.0:
        return np.zeros(2), None
    v = plant.jacobian(q) @ dq
    fn = K_N * phi - D_N * (n @ v)
    if fn <= 0.0:
        return np.zeros(2), None
    t = np.array([-n[1], n[0]])
    return fn * n - MU * fn * np.tanh((t @ v) / V_SLIP) * t, n


def plant_step(plant, obstacle, q, dq, tau, h):
    f_ext, n = contact_force(plant, obstacle, q, dq)
    a = plant.forward_dynamics(q, dq, tau, f_ext)
    B = plant.inertia(q)
    K, D = plant.stiffness(), plant.damping()
    if n is not None:
        Jn = n @ plant.jacobian(q)
        K = K + K_N * np.outer(Jn, Jn)
        D = D + D_N * np.outer(Jn, Jn)
    dv = np.linalg.solve(B + h * D + h * h * K, h * (B @ a - h * K @ dq))
    return q + h * (dq + dv), dq + dv


def run_surface_following(surface, obstacle, x0, x_t, t_max):
    nominal = softarm.Model(**NOMINAL)
    plant = softarm.Model(NOMINAL["lengths"], [0.055] * N, [0.48] * N, [0.039] * N)
    ctl = softarm.ImpedanceController(nominal, softarm.ImpedanceGains(**GAINS))
    sm = softarm.ContactStateMachine(softarm.ContactConfig(x0, x_t, **CONTACT), surface)
    q, dq = np.zeros(N), np.zeros(N)  # straight along +x, tip at (0.5, 0)
    sm.start(0.0)
    exploring = exploring_in_contact = 0
    max_penetration = 0.0
    t_arrived = None
    k = 0
    while k * DT < t_max:
        t = k * DT
        f_sensor, _ = contact_force(plant, obstacle, q, dq)
        max_penetration = max(max_penetration, obstacle.penetration(plant.tip_position(q))[0])
        out = sm.update(t, nominal.tip_position(q), f_sensor, True)
        if out.exploring:
            exploring += 1
            exploring_in_contact += out.in_contact
        if t_arrived is None and sm.state == softarm.ContactState.ARRIVED:
            t_arrived = t
        if t_arrived is not None and t >= t_arrived + 1.0:
            break  # one second of holding at the target
        tau = ctl.compute(q, dq, out.x_d, out.n_par, out.exploring, DT)
        for _ in range(2):
            q, dq = plant_step(plant, obstacle, q, dq, tau, DT / 2)
        k += 1
    x = nominal.tip_position(q)
    tangent = surface.closest(x).tangent
    return dict(
        t_arrived=t_arrived,
        state=sm.state,
        transitions=[(tr.to_state, tr.reason) for tr in sm.transitions],
        contact_fraction=exploring_in_contact / max(exploring, 1),
        max_penetration=max_penetration,
        # Algorithm 1's arrival quantity at the end: with x_d = x_t − n⊥ δ and n∥, n⊥ both
        # read at the tip, n∥ᵀ(x − x_d) = n∥ᵀ(x − x_t).
        tangential_error=abs(tangent @ (x - np.asarray(x_t))),
        distance_to_target=np.linalg.norm(x - np.asarray(x_t)),
        exploring_ticks=exploring,
    )


def circle_case():
    obstacle = Circle([0.35, 0.25], 0.1)
    # From the lower right of the disc round its underside (x0 at -45 deg, x_t at -100 deg).
    return (softarm.Surface.circle(obstacle.c, obstacle.r), obstacle,
            obstacle.on_surface(-45.0), obstacle.on_surface(-100.0))


def line_case():
    # The obstacle above y = 0.12, the arm below it; slide from x = 0.44 to 0.36.
    return (softarm.Surface.line([1.0, 0.12], [0.0, 0.12]), Line(0.12),
            np.array([0.44, 0.12]), np.array([0.36, 0.12]))


@pytest.mark.parametrize("case", [circle_case, line_case], ids=["circle", "line"])
def test_closed_loop_surface_following_reaches_target(case):
    surface, obstacle, x0, x_t = case()
    r = run_surface_following(surface, obstacle, x0, x_t, t_max=10.0)
    S = softarm.ContactState
    assert r["t_arrived"] is not None, r
    assert r["t_arrived"] <= 8.0, r
    assert r["state"] == S.ARRIVED, r
    # Exactly the nominal path through Algorithm 1: no contact lost on the way.
    assert r["transitions"] == [
        (S.APPROACHING, "task started"),
        (S.EXPLORING, "contact detected"),
        (S.ARRIVED, "target reached"),
    ], r
    assert r["exploring_ticks"] > 100, r
    assert r["contact_fraction"] >= 0.9, r
    assert r["max_penetration"] <= 0.005, r
    assert r["tangential_error"] <= CONTACT["epsilon"], r
    # The tip ends on the surface next to x_t (tangential error plus the
    # pressing depth): within a centimetre.
    assert r["distance_to_target"] <= 0.01, r
