"""Numeric checks of softarm.Model: numpy re-evaluation and finite differences.

References are independent of the code under test: the product of SPEC 2's T
matrices written here in numpy (sin(q)/q through np.sinc, which is exact at
0), chord midpoints, and high-order finite differences of the bindings' own
outputs (a derivative that disagrees with the finite difference of the
function it claims to differentiate is wrong whichever of the two is).
"""

import math
import re
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest

import softarm

# ---------------------------------------------------------------------------
# numpy reference geometry (SPEC 2)


def sinc(x):
    """sin(x)/x, exact through 0."""
    return np.sinc(np.asarray(x) / np.pi)


def versc(x):
    """(1 - cos x)/x = sin(x/2) * sin(x/2)/(x/2), free of cancellation near 0."""
    x = np.asarray(x)
    return np.sin(x / 2) * np.sinc(x / (2 * np.pi))


def t_matrix(q_i, length):
    c, s = math.cos(q_i), math.sin(q_i)
    return np.array(
        [[c, -s, length * sinc(q_i)], [s, c, length * versc(q_i)], [0.0, 0.0, 1.0]]
    )


def frames_np(q, lengths, base):
    """(n+1, 3) frame poses [x, y, theta] from the product of the T matrices."""
    x0, y0, th0 = base
    h = np.array([[math.cos(th0), -math.sin(th0), x0], [math.sin(th0), math.cos(th0), y0],
                  [0.0, 0.0, 1.0]])
    poses = [(x0, y0, th0)]
    theta = th0
    for q_i, length in zip(q, lengths):
        h = h @ t_matrix(q_i, length)
        theta += q_i
        # The rotation block of the product must be R(theta0 + sum q).
        np.testing.assert_allclose(h[:2, :2], [[math.cos(theta), -math.sin(theta)],
                                               [math.sin(theta), math.cos(theta)]], atol=1e-14)
        poses.append((h[0, 2], h[1, 2], theta))
    return np.array(poses)


def mass_points_np(q, lengths, base):
    f = frames_np(q, lengths, base)
    return (f[:-1, :2] + f[1:, :2]) / 2


# ---------------------------------------------------------------------------
# finite differences


def fd_weights(offsets, order):
    """Exact weights w with sum_k w_k f(x + o_k h) = h^order f^(order)(x) + O(h^len)."""
    size = len(offsets)
    a = [[Fraction(o) ** p for o in offsets] for p in range(size)]
    b = [Fraction(math.factorial(order) if p == order else 0) for p in range(size)]
    # Gauss-Jordan in rationals: the weights are exact, no conditioning worry.
    m = [row[:] + [rhs] for row, rhs in zip(a, b)]
    for col in range(size):
        piv = next(r for r in range(col, size) if m[r][col] != 0)
        m[col], m[piv] = m[piv], m[col]
        m[col] = [v / m[col][col] for v in m[col]]
        for r in range(size):
            if r != col and m[r][col] != 0:
                m[r] = [vr - m[r][col] * vc for vr, vc in zip(m[r], m[col])]
    return [float(row[-1]) for row in m]


CENTRAL = {1: (range(-2, 3), fd_weights(range(-2, 3), 1)),
           2: (range(-3, 4), fd_weights(range(-3, 4), 2))}
FORWARD = {1: (range(0, 6), fd_weights(range(0, 6), 1)),
           2: (range(0, 7), fd_weights(range(0, 7), 2))}


def derivative(fun, x, direction, h, order=1, stencil="central"):
    """d^order/dt^order fun(x + t direction) at t = 0 (6th or 5th order accurate).

    stencil "forward" samples only t >= 0, "backward" only t <= 0.
    """
    offsets, weights = (CENTRAL if stencil == "central" else FORWARD)[order]
    if stencil == "backward":
        h = -h
    x, direction = np.asarray(x, dtype=float), np.asarray(direction, dtype=float)
    total = sum(w * np.asarray(fun(x + o * h * direction)) for o, w in zip(offsets, weights))
    return total / h**order


def jacobian_fd(fun, x, h=1e-3):
    """Stack of partial derivatives along the last axis."""
    n = len(x)
    cols = [derivative(fun, x, np.eye(n)[k], h) for k in range(n)]
    return np.stack(cols, axis=-1)


def assert_rel(actual, expected, what, rtol, scale=None):
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    if scale is None:
        scale = float(np.max(np.abs(expected)))
    assert scale > 0.0, f"{what}: zero reference, the comparison would be vacuous"
    err = float(np.max(np.abs(actual - expected)))
    assert err <= rtol * scale, f"{what}: max error {err:.3e} > {rtol:.0e} * {scale:.3e}"


# ---------------------------------------------------------------------------
# models


def params(n, seed=0):
    rng = np.random.default_rng(seed)
    return {
        "lengths": rng.uniform(0.05, 0.15, n),
        "masses": rng.uniform(0.02, 0.08, n),
        "stiffness": rng.uniform(0.2, 0.6, n),
        "damping": rng.uniform(0.01, 0.05, n),
        "inertias": rng.uniform(0.5e-4, 3e-4, n),
        "gravity": np.array([1.3, -9.81]),
        "base": np.array([0.2, -0.1, -0.6]),
    }


def model(p):
    return softarm.Model(p["lengths"], p["masses"], p["stiffness"], p["damping"],
                         gravity=p["gravity"], inertias=p["inertias"], base=p["base"])


def random_q(rng, n, scale=2.0):
    q = rng.uniform(-scale, scale, n)
    q[rng.random(n) < 0.2] = 0.0  # straight segments mixed in
    return q


N_VALUES = [1, 2, 3, 5]


@pytest.fixture(params=N_VALUES, ids=lambda n: f"n{n}")
def arm(request):
    p = params(request.param, seed=request.param)
    return p, model(p), np.random.default_rng(100 + request.param)


# ---------------------------------------------------------------------------
# kinematics


def test_forward_kinematics_is_product_of_t_matrices(arm):
    p, m, rng = arm
    scale = np.sum(p["lengths"]) + np.linalg.norm(p["base"][:2])
    for _ in range(5):
        q = random_q(rng, m.n, 3.5)
        ref = frames_np(q, p["lengths"], p["base"])
        fk = m.forward_kinematics(q)
        assert fk.shape == (m.n + 1, 3)
        assert_rel(fk[:, :2], ref[:, :2], "frame positions", 1e-13, scale)
        assert_rel(fk[:, 2], ref[:, 2], "frame angles", 1e-13, scale=1.0 + np.sum(np.abs(q)))
        assert_rel(m.tip_position(q), ref[-1, :2], "tip", 1e-13, scale)
        assert_rel(m.mass_points(q), mass_points_np(q, p["lengths"], p["base"]),
                   "mass points = chord midpoints", 1e-13, scale)


def test_straight_arm_lies_along_base_x_axis():
    p = params(3)
    m = model(p)
    fk = m.forward_kinematics(np.zeros(3))
    th0 = p["base"][2]
    along = np.concatenate([[0.0], np.cumsum(p["lengths"])])
    expected = p["base"][:2] + np.outer(along, [math.cos(th0), math.sin(th0)])
    assert_rel(fk[:, :2], expected, "straight arm", 1e-14, scale=1.0)
    assert_rel(fk[:, 2], np.full(4, th0), "straight arm angles", 1e-15, scale=1.0)


def test_jacobians_are_derivatives(arm):
    p, m, rng = arm
    for _ in range(4):
        q = random_q(rng, m.n)
        dq = rng.uniform(-2, 2, m.n)
        J = m.jacobian(q)
        assert J.shape == (2, m.n)
        assert_rel(J, jacobian_fd(m.tip_position, q), "J vs FD of tip_position", 1e-9)
        Jm = m.augmented_jacobian(q)
        assert Jm.shape == (4 * m.n, m.n)
        assert_rel(Jm, jacobian_fd(m.augmented_map, q), "J_m vs FD of augmented_map", 1e-9)
        # dJ_m/dt = directional derivative of J_m along dq.
        assert_rel(m.augmented_jacobian_dot(q, dq), derivative(m.augmented_jacobian, q, dq, 1e-3),
                   "dJ_m/dt vs FD of J_m", 1e-9)
        # dJ/dt dq = d^2/dt^2 x(q + t dq): the tip acceleration at ddq = 0.
        jd = m.jacobian_dot_times_velocity(q, dq)
        assert_rel(jd, derivative(m.jacobian, q, dq, 1e-3) @ dq, "dJ/dt dq vs FD of J", 1e-9)
        assert_rel(jd, derivative(m.tip_position, q, dq, 1e-2, order=2),
                   "dJ/dt dq vs 2nd FD of tip", 1e-8)


def test_augmented_map_is_rppr_of_spec():
    p = params(4)
    m = model(p)
    q = np.array([0.0, 1e-9, -1.3, 2.9])
    d = p["lengths"] * np.sin(q / 2) / np.where(q == 0, 1.0, q)
    d[q == 0] = p["lengths"][q == 0] / 2
    expected = np.column_stack([q / 2, d, d, q / 2]).reshape(-1)
    assert_rel(m.augmented_map(q), expected, "xi", 1e-14)


# ---------------------------------------------------------------------------
# dynamics terms


def inertia_np(q, p):
    """B = sum mu_i Jp_i^T Jp_i + I_i a_i a_i^T from the numpy mass points."""
    n = len(q)
    Jp = jacobian_fd(lambda x: mass_points_np(x, p["lengths"], p["base"]), q)  # (n, 2, n)
    B = np.zeros((n, n))
    for i in range(n):
        a = np.concatenate([np.ones(i), [0.5], np.zeros(n - i - 1)])  # d(theta_i + q_i/2)/dq
        B += p["masses"][i] * Jp[i].T @ Jp[i] + p["inertias"][i] * np.outer(a, a)
    return B


def test_inertia_matches_mass_points_and_rotational_inertia(arm):
    p, m, rng = arm
    for _ in range(4):
        q = random_q(rng, m.n, 3.0)
        B = m.inertia(q)
        assert_rel(B, inertia_np(q, p), "B vs numpy mass points", 1e-9)
        assert_rel(B, B.T, "B symmetric", 1e-14)
        assert np.all(np.linalg.eigvalsh(B) > 0)


def christoffel_fd(m, q, dq):
    """C_ij = sum_k (dB_ij/dq_k + dB_ik/dq_j - dB_jk/dq_i) dq_k / 2, dB by FD of B."""
    n = len(q)
    dB = [derivative(m.inertia, q, np.eye(n)[k], 1e-3) for k in range(n)]
    C = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            C[i, j] = 0.5 * sum((dB[k][i, j] + dB[j][i, k] - dB[i][j, k]) * dq[k]
                                for k in range(n))
    return C


def test_coriolis_is_christoffel_of_inertia(arm):
    p, m, rng = arm
    for _ in range(4):
        q = random_q(rng, m.n)
        dq = rng.uniform(-2, 2, m.n)
        C = m.coriolis(q, dq)
        scale = np.max(np.abs(m.inertia(q))) * np.max(np.abs(dq))
        assert_rel(C, christoffel_fd(m, q, dq), "C vs Christoffel of FD dB/dq", 1e-9, scale)
        # Bdot - 2C skew-symmetric, Bdot from the FD of B along dq.
        b_dot = derivative(m.inertia, q, dq, 1e-3)
        N = b_dot - 2 * C
        assert_rel(N + N.T, np.zeros_like(N), "Bdot - 2C skew", 1e-9,
                   scale=max(np.max(np.abs(b_dot)), np.max(np.abs(C))))
        # C is linear in dq.
        assert_rel(m.coriolis(q, 2.5 * dq), 2.5 * C, "C linear in dq", 1e-13, scale)


def gravity_potential(m, p, q):
    _, potential = m.energy(q, np.zeros(len(q)))
    return potential - 0.5 * np.sum(p["stiffness"] * np.asarray(q) ** 2)


def test_energy_terms(arm):
    p, m, rng = arm
    for _ in range(4):
        q = random_q(rng, m.n)
        dq = rng.uniform(-2, 2, m.n)
        pts = mass_points_np(q, p["lengths"], p["base"])
        vg = -np.sum(p["masses"] * (pts @ p["gravity"]))
        vg_scale = np.sum(p["masses"] * np.linalg.norm(pts, axis=1)) * np.linalg.norm(p["gravity"])
        kinetic, potential = m.energy(q, dq)
        elastic = 0.5 * np.sum(p["stiffness"] * q**2)
        assert_rel(potential, vg + elastic, "V = -sum mu g.p + q^T K q/2", 1e-13,
                   vg_scale + elastic)
        assert_rel(kinetic, 0.5 * dq @ inertia_np(q, p) @ dq, "T vs numpy B", 1e-9)
        # G is the gradient of the gravity potential.
        g_fd = jacobian_fd(lambda x: gravity_potential(m, p, x), q)
        assert_rel(m.gravity(q), g_fd, "G vs FD of V_g", 1e-9)


@pytest.mark.parametrize("n", [1, 2, 5, 17, 64])
def test_products_equal_matrices(n):
    p = params(n, seed=n)
    m = model(p)
    rng = np.random.default_rng(n)
    for _ in range(3):
        q = random_q(rng, n)
        dq, v, a = (rng.uniform(-2, 2, n) for _ in range(3))
        f = rng.uniform(-1, 1, 2)
        B, C, G, J = m.inertia(q), m.coriolis(q, dq), m.gravity(q), m.jacobian(q)
        scale = np.max(np.abs(C) @ np.abs(v) + np.abs(B) @ np.abs(a) + np.abs(G))
        assert_rel(m.bias_product(q, dq, v, a), C @ v + B @ a + G, "bias_product", 1e-10, scale)
        assert_rel(m.jacobian_transpose_times(q, f), J.T @ f, "J^T f", 1e-12,
                   np.max(np.abs(J.T) @ np.abs(f)))
        # The equation of motion, re-evaluated from the bindings' matrices.
        K, D = np.diag(p["stiffness"]), np.diag(p["damping"])
        tau = rng.uniform(-0.1, 0.1, n)
        ddq = m.forward_dynamics(q, dq, tau, f)
        lhs = B @ ddq + (C + D) @ dq + G + K @ q
        rhs = tau + J.T @ f
        res_scale = np.max(np.abs(B) @ np.abs(ddq) + np.abs(C + D) @ np.abs(dq) + np.abs(G)
                           + np.abs(K @ q) + np.abs(tau) + np.abs(J.T) @ np.abs(f))
        assert_rel(lhs, rhs, "equation of motion residual", 1e-10, res_scale)
        ddq_aba = m.articulated_body_forward_dynamics(q, dq, tau, f)
        assert_rel(B @ ddq_aba + (C + D) @ dq + G + K @ q, rhs,
                   "articulated-body equation of motion residual", 1e-10, res_scale)
        tau_id = m.inverse_dynamics(q, dq, a, f)
        assert_rel(tau_id, B @ a + (C + D) @ dq + G + K @ q - J.T @ f, "inverse dynamics",
                   1e-10, res_scale)
        assert_rel(m.stiffness(), K, "K", 0.0, 1.0)
        assert_rel(m.damping(), D, "D", 0.0, 1.0)


# ---------------------------------------------------------------------------
# smoothness through q_i = 0


def _terms(m, dq):
    return {
        "B": m.inertia,
        "G": m.gravity,
        "J": m.jacobian,
        "C": lambda x: m.coriolis(x, dq),
        "tip": m.tip_position,
        "xi": m.augmented_map,
        "J_m": m.augmented_jacobian,
        "energy": lambda x: np.array(m.energy(x, dq)),
    }


@pytest.mark.parametrize("segment", [0, 1, 2])
def test_values_continuous_at_zero(segment):
    """f(q_i = +-1e-9) = f(0) +- 1e-9 f'(0) to ~1e-12 relative (first-order Taylor)."""
    p = params(3, seed=21)
    m = model(p)
    rng = np.random.default_rng(segment)
    q0 = rng.uniform(-1.5, 1.5, 3)
    q0[segment] = 0.0
    e = np.eye(3)[segment]
    for name, fun in _terms(m, rng.uniform(-2, 2, 3)).items():
        f0 = np.asarray(fun(q0))
        d1 = derivative(fun, q0, e, 1e-3)
        scale = max(np.max(np.abs(f0)), np.max(np.abs(d1)))
        for h in (1e-9, -1e-9):
            assert_rel(fun(q0 + h * e), f0 + h * d1, f"{name} at q_{segment} = {h}", 1e-12,
                       scale)


@pytest.mark.parametrize("at", [0.0, 1e-9, -1e-9, 1e-4, -1e-4, 1e-2, -1e-2])
def test_derivatives_continuous_around_zero(at):
    """First and second derivatives from one side and from the other agree."""
    p = params(3, seed=22)
    m = model(p)
    rng = np.random.default_rng(5)
    q0 = rng.uniform(-1.5, 1.5, 3)
    for segment in range(3):
        q = q0.copy()
        q[segment] = at
        e = np.eye(3)[segment]
        for name, fun in _terms(m, rng.uniform(-2, 2, 3)).items():
            f = np.asarray(fun(q))
            for order, h, rtol in ((1, 1e-3, 1e-9), (2, 4e-3, 1e-7)):
                central = derivative(fun, q, e, h, order)
                scale = max(np.max(np.abs(f)), np.max(np.abs(central)))
                for side in ("forward", "backward"):
                    one_sided = derivative(fun, q, e, h, order, stencil=side)
                    assert_rel(one_sided, central,
                               f"{name}: d^{order}/dq_{segment}^{order} {side} at {at}", rtol,
                               scale)


# ---------------------------------------------------------------------------
# bad input


def _calls(m):
    """(method name, its array arguments) with valid values, for n = m.n."""
    n = m.n
    z, f2 = np.full(n, 0.3), np.array([0.1, -0.2])
    return [
        ("forward_kinematics", {"q": z}), ("tip_position", {"q": z}), ("jacobian", {"q": z}),
        ("mass_points", {"q": z}), ("augmented_map", {"q": z}),
        ("augmented_jacobian", {"q": z}), ("inertia", {"q": z}), ("gravity", {"q": z}),
        ("coriolis", {"q": z, "dq": z}), ("jacobian_dot_times_velocity", {"q": z, "dq": z}),
        ("augmented_jacobian_dot", {"q": z, "dq": z}), ("energy", {"q": z, "dq": z}),
        ("bias_product", {"q": z, "dq": z, "v": z, "a": z}),
        ("jacobian_transpose_times", {"q": z, "f": f2}),
        ("forward_dynamics", {"q": z, "dq": z, "tau": z, "f_ext": f2}),
        ("articulated_body_forward_dynamics", {"q": z, "dq": z, "tau": z, "f_ext": f2}),
        ("inverse_dynamics", {"q": z, "dq": z, "ddq": z, "f_ext": f2}),
    ]


def _bad_argument_cases():
    m = model(params(3))
    cases = []
    for method, args in _calls(m):
        for arg, good in args.items():
            size = len(good)
            for label, bad in (
                ("short", np.zeros(size - 1)),
                ("long", np.zeros(size + 1)),
                ("2d", np.zeros((size, 1))),
                ("nan", np.where(np.arange(size) == size - 1, np.nan, good)),
                ("inf", np.where(np.arange(size) == 0, np.inf, good)),
                ("-inf", np.where(np.arange(size) == 0, -np.inf, good)),
            ):
                cases.append(pytest.param(method, args, arg, bad, id=f"{method}-{arg}-{label}"))
    return cases


@pytest.mark.parametrize("method,args,arg,bad", _bad_argument_cases())
def test_bad_argument_raises_value_error_naming_it(method, args, arg, bad):
    m = model(params(3))
    getattr(m, method)(**args)  # the valid call works
    kwargs = dict(args, **{arg: bad})
    with pytest.raises(ValueError, match=rf"\b{arg}\b"):
        getattr(m, method)(**kwargs)


@pytest.mark.parametrize("value", ['"abc"', '[0.1, "x", 0.2]', "object()", "{'a': 1}"])
def test_non_numeric_argument_raises_value_error(value):
    # In a subprocess: a binding that crashes on such input must fail this
    # test, not take the whole pytest run down with it.
    code = (
        "import softarm\n"
        "m = softarm.Model([0.1] * 3, [0.05] * 3, [0.4] * 3, [0.03] * 3)\n"
        "try:\n"
        f"    m.inertia({value})\n"
        "except ValueError as e:\n"
        "    print('ValueError:', e)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, f"crashed (rc {run.returncode}): {run.stderr[-2000:]}"
    assert re.search(r"^ValueError: q\b", run.stdout, re.M), run.stdout + run.stderr


def _good_kwargs(n=3):
    p = params(n)
    return {k: p[k] for k in ("lengths", "masses", "stiffness", "damping", "gravity",
                              "inertias", "base")}


def _bad_parameter_cases():
    cases = []
    for name, bad in [
        ("lengths", [0.1, 0.0, 0.1]), ("lengths", [0.1, -0.1, 0.1]), ("lengths", []),
        ("lengths", [0.1, np.nan, 0.1]), ("lengths", [[0.1, 0.1, 0.1]]),
        ("masses", [0.05, 0.05, 0.0]), ("masses", [-0.05, 0.05, 0.05]), ("masses", [0.05] * 2),
        ("masses", [0.05, np.inf, 0.05]),
        ("stiffness", [0.4, -1e-3, 0.4]), ("stiffness", [0.4] * 4),
        ("stiffness", [np.nan, 0.4, 0.4]),
        ("damping", [0.03, 0.03, -0.03]), ("damping", [0.03] * 2),
        ("damping", [0.03, 0.03, np.inf]),
        ("inertias", [0.0, -1e-6, 0.0]), ("inertias", [0.0] * 4),
        ("inertias", [np.nan, 0.0, 0.0]),
        ("gravity", [0.0, -9.81, 0.0]), ("gravity", [np.nan, -9.81]),
        ("base", [0.0, 0.0]), ("base", [0.0, np.inf, 0.0]),
    ]:
        cases.append(pytest.param(name, bad, id=f"{name}-{bad}"))
    return cases


@pytest.mark.parametrize("name,bad", _bad_parameter_cases())
def test_bad_parameter_raises_value_error_naming_it(name, bad):
    kwargs = _good_kwargs()
    softarm.Model(**kwargs)
    kwargs[name] = bad
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        softarm.Model(**kwargs)


def test_boundary_parameters_are_accepted():
    # Zero stiffness, damping and inertia are physical (a free, lossless arm).
    m = softarm.Model([0.1, 0.2], [0.05, 0.05], [0.0, 0.0], [0.0, 0.0], inertias=[0.0, 0.0])
    assert m.n == 2
    assert np.all(m.stiffness() == 0) and np.all(m.damping() == 0)
    assert np.all(np.isfinite(m.forward_dynamics([0.0, 0.0], [1.0, -1.0], [0.0, 0.0])))


# ---------------------------------------------------------------------------
# config


def test_from_config_is_nominal_arm(repo_root):
    m = softarm.Model.from_config(str(repo_root / "config" / "robot.yaml"))
    # SPEC 8: n = 5, L = 0.1, mu = 0.05, I = 0, k = 0.4, d = 0.03, level plane.
    assert m.n == 5
    np.testing.assert_array_equal(m.lengths, np.full(5, 0.1))
    np.testing.assert_array_equal(m.masses, np.full(5, 0.05))
    np.testing.assert_array_equal(m.inertias, np.zeros(5))
    np.testing.assert_array_equal(m.stiffness(), np.diag(np.full(5, 0.4)))
    np.testing.assert_array_equal(m.damping(), np.diag(np.full(5, 0.03)))
    np.testing.assert_array_equal(m.gravity_vector, np.zeros(2))
    np.testing.assert_array_equal(m.base, np.zeros(3))
    nominal = softarm.Model([0.1] * 5, [0.05] * 5, [0.4] * 5, [0.03] * 5)
    q, dq = np.linspace(-0.8, 1.1, 5), np.linspace(0.5, -0.3, 5)
    np.testing.assert_array_equal(m.inertia(q), nominal.inertia(q))
    np.testing.assert_array_equal(m.coriolis(q, dq), nominal.coriolis(q, dq))
    np.testing.assert_array_equal(m.forward_kinematics(q), nominal.forward_kinematics(q))
    assert np.all(m.gravity(q) == 0.0)


@pytest.mark.parametrize("edit,key", [
    (lambda s: s.replace("  damping:", "  dampnig:"), "robot.dampnig"),
    (lambda s: s + "  colour: red\n", "robot.colour"),
    (lambda s: "\n".join(line for line in s.splitlines() if "masses" not in line) + "\n",
     "robot.masses"),
    (lambda s: re.sub(r"lengths: \[[^\]]*\]", "lengths: [0.1, 0.1]", s), "robot.lengths"),
    (lambda s: re.sub(r"masses: \[0\.05, 0\.05", "masses: [0.05, -0.05", s), "robot.masses"),
    (lambda s: re.sub(r"gravity: \[[^\]]*\]", "gravity: [0.0, 0.0, 9.81]", s), "robot.gravity"),
    (lambda s: re.sub(r"segments: 5", "segments: five", s), "robot.segments"),
], ids=["unknown-key", "unknown-key-appended", "missing-key", "wrong-size", "out-of-range",
        "wrong-gravity-size", "not-a-number"])
def test_bad_config_raises_config_error_naming_key(repo_root, tmp_path, edit, key):
    source = (repo_root / "config" / "robot.yaml").read_text()
    bad = edit(source)
    assert bad != source
    path = tmp_path / "robot.yaml"
    path.write_text(bad)
    with pytest.raises(softarm.ConfigError, match=re.escape(key)) as info:
        softarm.Model.from_config(str(path))
    assert isinstance(info.value, ValueError)
