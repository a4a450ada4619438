"""The model bindings against an independent SymPy Euler-Lagrange derivation.

The reference is built here from SPEC section 2's geometry only: frame poses
from the product of the T matrices, mass points reached through the RPPR chain
(rotate q_i/2, translate d_i = L_i sin(q_i/2)/q_i), rotational inertia about the
mass point at the absolute angle theta0 + sum_{j<i} q_j + q_i/2, and
V = -sum mu_i g.p_i + q^T K q / 2. B is the Hessian of the kinetic energy in
dq, C its Christoffel-symbol matrix, G the gradient of the gravity potential.

The 0/0 forms sin(q)/q, (1-cos q)/q and sin(q/2)/q enter the derivation as
undefined functions, so every derived expression is regular at q = 0 and only
contains their values and first two derivatives. Those are evaluated from
their closed forms in high-precision arithmetic (mpmath, enough digits to
absorb the cancellation at tiny q) and from the symbolic limit at q = 0
exactly, never from a series written for the code under test.
"""

import functools
import math

import mpmath
import numpy as np
import pytest
import sympy as sp

import softarm

RTOL = 1e-10

_X = sp.Symbol("x", real=True)
# The three 0/0 forms of the geometry, by the name of the undefined function
# standing for each in the derivation.
_CLOSED_FORMS = {
    "Sinc": sp.sin(_X) / _X,  # tip of T, x: L sin(q)/q
    "Versc": (1 - sp.cos(_X)) / _X,  # tip of T, y: L (1 - cos q)/q
    "Half": sp.sin(_X / 2) / _X,  # RPPR prismatic length: d = L sin(q/2)/q
}
_ORDERS = 3  # value, first and second derivative (C needs dB/dq: 2nd of positions)


@functools.lru_cache(maxsize=None)
def _closed_form_derivatives(name):
    exprs = [sp.diff(_CLOSED_FORMS[name], _X, k) for k in range(_ORDERS)]
    at_zero = [float(sp.limit(e, _X, 0)) for e in exprs]
    funcs = [sp.lambdify(_X, e, modules="mpmath") for e in exprs]
    return funcs, at_zero


def scalar_derivatives(name, x):
    """[f(x), f'(x), f''(x)] of one 0/0 form, correct to double rounding."""
    funcs, at_zero = _closed_form_derivatives(name)
    if x == 0.0:
        return at_zero
    # The k-th derivative's closed form cancels about k+1 powers of 1/x:
    # carry that many extra digits on top of a comfortable margin.
    digits = 40 + int(3 * max(0.0, -math.log10(abs(x))))
    with mpmath.workdps(digits):
        xm = mpmath.mpf(float(x))
        return [float(f(xm)) for f in funcs]


def _compose(pose, local):
    """SE(2) product of poses (x, y, theta): what the 3x3 matrix product does."""
    x, y, th = pose
    dx, dy, dth = local
    return (x + sp.cos(th) * dx - sp.sin(th) * dy, y + sp.sin(th) * dx + sp.cos(th) * dy, th + dth)


class Reference:
    """Symbolic model of an n-segment arm, lambdified once."""

    def __init__(self, n):
        self.n = n
        q = sp.symbols(f"q1:{n + 1}", real=True)
        dq = sp.symbols(f"dq1:{n + 1}", real=True)
        L = sp.symbols(f"L1:{n + 1}", positive=True)
        mu = sp.symbols(f"mu1:{n + 1}", positive=True)
        inertia = sp.symbols(f"I1:{n + 1}", nonnegative=True)
        gx, gy, x0, y0, th0 = sp.symbols("gx gy x0 y0 th0", real=True)
        fn = {name: sp.Function(name) for name in _CLOSED_FORMS}
        qv, dqv = sp.Matrix(q), sp.Matrix(dq)

        def rot(a):
            return sp.Matrix([[sp.cos(a), -sp.sin(a)], [sp.sin(a), sp.cos(a)]])

        # SPEC 2's T matrices, literally.
        t_mats = [
            sp.Matrix(
                [
                    [sp.cos(q[i]), -sp.sin(q[i]), L[i] * fn["Sinc"](q[i])],
                    [sp.sin(q[i]), sp.cos(q[i]), L[i] * fn["Versc"](q[i])],
                    [0, 0, 1],
                ]
            )
            for i in range(n)
        ]
        base_mat = sp.Matrix(
            [[sp.cos(th0), -sp.sin(th0), x0], [sp.sin(th0), sp.cos(th0), y0], [0, 0, 1]]
        )
        # The plain matrix product (kept only to validate the compact form below).
        products = [base_mat]
        for t in t_mats:
            products.append(products[-1] * t)
        # The same product with the rotation angles kept summed: every T_i is
        # a rotation by q_i (asserted) and a translation by its last column.
        frames = [(x0, y0, th0)]
        for i, t in enumerate(t_mats):
            assert t[:2, :2] == rot(q[i])
            frames.append(_compose(frames[-1], (t[0, 2], t[1, 2], q[i])))

        # RPPR chain of segment i from frame i-1: revolute q_i/2, prismatic d_i
        # (the mass point), prismatic d_i, revolute q_i/2 (should be frame i).
        mass_points, rppr_ends, mass_angles = [], [], []
        for i in range(n):
            d = L[i] * fn["Half"](q[i])
            after_revolute = _compose(frames[i], (0, 0, q[i] / 2))
            at_mass = _compose(after_revolute, (d, 0, 0))
            end = _compose(_compose(at_mass, (d, 0, 0)), (0, 0, q[i] / 2))
            mass_points.append(sp.Matrix(at_mass[:2]))
            mass_angles.append(at_mass[2])
            rppr_ends.append(sp.Matrix(end))

        kinetic = 0
        for i in range(n):
            v = mass_points[i].jacobian(qv) * dqv
            omega = sp.Matrix([mass_angles[i]]).jacobian(qv) * dqv
            kinetic += (mu[i] * v.dot(v) + inertia[i] * omega[0] ** 2) / 2
        B = sp.hessian(kinetic, dq)
        dB = [B.diff(qk) for qk in q]
        C = sp.zeros(n, n)
        for i in range(n):
            for j in range(n):
                C[i, j] = sum(
                    (dB[k][i, j] + dB[j][i, k] - dB[i][j, k]) * dq[k] / 2 for k in range(n)
                )
        # Euler-Lagrange velocity terms straight from T (with ddq = 0):
        # d/dt dT/d(dq) - dT/dq, to validate C dq of the Christoffel form.
        dT_ddq = sp.Matrix([kinetic.diff(v) for v in dq])
        el_velocity = dT_ddq.jacobian(qv) * dqv - sp.Matrix([kinetic.diff(v) for v in q])

        gravity_potential = -sum(
            mu[i] * (gx * mass_points[i][0] + gy * mass_points[i][1]) for i in range(n)
        )
        G = sp.Matrix([gravity_potential.diff(qk) for qk in q])

        tip = sp.Matrix(frames[n][:2])
        J = tip.jacobian(qv)
        J_dot = sum((J.diff(q[k]) * dq[k] for k in range(n)), sp.zeros(2, n))
        xi = sp.Matrix(
            [e for i in range(n) for e in (q[i] / 2, L[i] * fn["Half"](q[i]),
                                           L[i] * fn["Half"](q[i]), q[i] / 2)]
        )
        J_m = xi.jacobian(qv)
        J_m_dot = sum((J_m.diff(q[k]) * dq[k] for k in range(n)), sp.zeros(4 * n, n))

        outputs = {
            "frames": sp.Matrix([[f[0], f[1], f[2]] for f in frames]),
            "products": sp.Matrix([[p[0, 2], p[1, 2], p[0, 0], p[1, 0]] for p in products]),
            "rppr_ends": sp.Matrix([list(e) for e in rppr_ends]),
            "mass_points": sp.Matrix([[p[0], p[1]] for p in mass_points]),
            "tip": tip,
            "J": J,
            "J_dot_dq": J_dot * dqv,
            "xi": xi,
            "J_m": J_m,
            "J_m_dot": J_m_dot,
            "B": B,
            "C": C,
            "el_velocity": el_velocity,
            "G": G,
            "kinetic": kinetic,
            "gravity_potential": gravity_potential,
        }
        # Undefined functions and their derivatives -> plain symbols, filled
        # with scalar_derivatives() at evaluation time.
        self._fsyms, replace = [], {}
        for i in range(n):
            for name in _CLOSED_FORMS:
                f = fn[name](q[i])
                for k in range(_ORDERS):
                    s = sp.Symbol(f"{name}_{i}_{k}")
                    self._fsyms.append((name, i, k, s))
                    replace[f.diff(q[i], k) if k else f] = s
        self._names = list(outputs)
        exprs = [outputs[k].xreplace(replace) for k in self._names]
        for name, e in zip(self._names, exprs):
            assert not e.has(sp.Derivative, *fn.values()), name
        params = [*L, *mu, *inertia, gx, gy, x0, y0, th0]
        self._eval = sp.lambdify(
            [q, dq, params, [s for *_, s in self._fsyms]], exprs, modules="numpy", cse=True
        )

    def evaluate(self, p, q, dq):
        q = np.asarray(q, dtype=float)
        values = {}
        for i in range(self.n):
            for name in _CLOSED_FORMS:
                values[(name, i)] = scalar_derivatives(name, q[i])
        fvals = [values[(name, i)][k] for name, i, k, _ in self._fsyms]
        params = [*p["lengths"], *p["masses"], *p["inertias"], *p["gravity"], *p["base"]]
        out = self._eval(q, np.asarray(dq, dtype=float), params, fvals)
        r = {k: np.array(v, dtype=float) for k, v in zip(self._names, out)}
        for k in ("tip", "G", "xi", "J_dot_dq", "el_velocity"):
            r[k] = r[k].reshape(-1)
        r["kinetic"] = float(r["kinetic"])
        r["gravity_potential"] = float(r["gravity_potential"])
        return r


def _parameters(n):
    # Everything non-trivial at once: unequal segments, rotational inertia of
    # the order of mu L^2 (about a tenth of B), gravity with both components,
    # a base away from the origin and turned.
    return {
        "lengths": [0.11, 0.09, 0.13][:n],
        "masses": [0.05, 0.07, 0.04][:n],
        "inertias": [2.0e-4, 1.5e-4, 3.0e-4][:n],
        "stiffness": [0.4, 0.55, 0.3][:n],
        "damping": [0.03, 0.02, 0.045][:n],
        "gravity": (1.7, -9.81),
        "base": (0.12, -0.05, 0.7),
    }


def _model(p):
    return softarm.Model(
        p["lengths"], p["masses"], p["stiffness"], p["damping"],
        gravity=p["gravity"], inertias=p["inertias"], base=p["base"],
    )


@functools.lru_cache(maxsize=None)
def _reference(n):
    return Reference(n)


@pytest.fixture(scope="module", params=[1, 2, 3], ids=lambda n: f"n{n}")
def case(request):
    """(reference, parameters, model) for one n; the derivation runs once per n."""
    n = request.param
    p = _parameters(n)
    return _reference(n), p, _model(p)


REGIMES = ["random", "large", "tiny", "zero", "mixed"]


def _points(n, regime, count=4):
    """(q, dq) samples: |q| ~ 1, ~ 3, ~ 1e-7, exactly 0, or all kinds mixed."""
    rng = np.random.default_rng(100 * n + REGIMES.index(regime))
    samples = []
    for _ in range(count):
        sign = rng.choice([-1.0, 1.0], size=n)
        if regime == "random":
            q = rng.uniform(-1.5, 1.5, n)
        elif regime == "large":
            q = sign * rng.uniform(2.5, 3.5, n)
        elif regime == "tiny":
            q = sign * rng.uniform(0.5e-7, 2e-7, n)
        elif regime == "zero":
            q = np.zeros(n)
        else:
            q = np.array([[0.0, 3e-8, -1e-9, 1.2, -3.1][k] for k in rng.integers(0, 5, n)])
        samples.append((q, rng.uniform(-2.0, 2.0, n)))
    return samples


def assert_rel(actual, expected, what, scale=None, floor=0.0, rtol=RTOL):
    """max |actual - expected| <= rtol * scale.

    The default scale is max |expected|, raised to `floor`: the natural size of
    the quantity where the reference may legitimately vanish (e.g. C at q = 0
    for one segment, where B is even in q).
    """
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    if scale is None:
        scale = max(float(np.max(np.abs(expected))), floor)
    assert scale > 0.0, f"{what}: zero reference, the comparison would be vacuous"
    err = float(np.max(np.abs(actual - expected)))
    assert err <= rtol * scale, (
        f"{what}: max error {err:.3e} > {rtol:.0e} * {scale:.3e}\n"
        f"actual=\n{actual}\nexpected=\n{expected}"
    )


def test_reference_is_self_consistent(case):
    """The oracle itself: T product, RPPR chain and Euler-Lagrange agree."""
    ref, p, _ = case
    for q, dq in _points(ref.n, "random") + _points(ref.n, "zero", 1):
        r = ref.evaluate(p, q, dq)
        frames = r["frames"]
        # Compact composition == literal 3x3 product of the T matrices.
        assert_rel(r["products"][:, :2], frames[:, :2], "T product position")
        assert_rel(r["products"][:, 2], np.cos(frames[:, 2]), "T product cos", scale=1.0)
        assert_rel(r["products"][:, 3], np.sin(frames[:, 2]), "T product sin", scale=1.0)
        # The end of each RPPR chain is frame i, in position and orientation.
        assert_rel(r["rppr_ends"], frames[1:], "RPPR end vs frame")
        # Mass point = chord midpoint.
        assert_rel(r["mass_points"], (frames[:-1, :2] + frames[1:, :2]) / 2, "chord midpoint")
        # Christoffel C dq == Euler-Lagrange velocity terms; B symmetric > 0.
        c_scale = np.max(np.abs(r["B"])) * np.max(np.abs(dq)) ** 2
        assert_rel(r["C"] @ dq, r["el_velocity"], "C dq vs Euler-Lagrange", floor=c_scale)
        assert_rel(r["B"], r["B"].T, "B symmetry")
        assert np.all(np.linalg.eigvalsh(r["B"]) > 0.0)
        assert_rel(2 * r["kinetic"], dq @ r["B"] @ dq, "T = dq^T B dq / 2")


@pytest.mark.parametrize("regime", REGIMES)
def test_kinematics(case, regime):
    ref, p, m = case
    for q, dq in _points(ref.n, regime):
        r = ref.evaluate(p, q, dq)
        fk = m.forward_kinematics(q)
        assert_rel(fk[:, :2], r["frames"][:, :2], "frame positions")
        assert_rel(fk[:, 2], r["frames"][:, 2], "frame angles")
        assert_rel(m.tip_position(q), r["tip"], "tip position")
        assert_rel(m.mass_points(q), r["mass_points"], "mass points")
        assert_rel(m.jacobian(q), r["J"], "J")
        assert_rel(m.jacobian_dot_times_velocity(q, dq), r["J_dot_dq"], "dJ/dt dq")
        assert_rel(m.augmented_map(q), r["xi"], "xi = m(q)")
        assert_rel(m.augmented_jacobian(q), r["J_m"], "J_m")
        assert_rel(m.augmented_jacobian_dot(q, dq), r["J_m_dot"], "dJ_m/dt")


@pytest.mark.parametrize("regime", REGIMES)
def test_dynamics_terms(case, regime):
    ref, p, m = case
    rng = np.random.default_rng(7)
    for q, dq in _points(ref.n, regime):
        r = ref.evaluate(p, q, dq)
        assert_rel(m.inertia(q), r["B"], "B")
        # dB/dq has the size of B: B |dq| is C's natural scale.
        c_scale = np.max(np.abs(r["B"])) * np.max(np.abs(dq))
        assert_rel(m.coriolis(q, dq), r["C"], "C", floor=c_scale)
        assert_rel(m.gravity(q), r["G"], "G")
        v, a = rng.uniform(-1, 1, ref.n), rng.uniform(-1, 1, ref.n)
        expected = r["C"] @ v + r["B"] @ a + r["G"]
        scale = np.max(np.abs(r["C"]) @ np.abs(v) + np.abs(r["B"]) @ np.abs(a) + np.abs(r["G"]))
        assert_rel(m.bias_product(q, dq, v, a), expected, "C v + B a + G", scale=scale)
        f = rng.uniform(-2, 2, 2)
        assert_rel(m.jacobian_transpose_times(q, f), r["J"].T @ f, "J^T f",
                   scale=np.max(np.abs(r["J"].T) @ np.abs(f)))
        assert_rel(m.stiffness(), np.diag(p["stiffness"]), "K")
        assert_rel(m.damping(), np.diag(p["damping"]), "D")


@pytest.mark.parametrize("regime", REGIMES)
def test_energy(case, regime):
    ref, p, m = case
    k = np.asarray(p["stiffness"])
    for q, dq in _points(ref.n, regime):
        r = ref.evaluate(p, q, dq)
        kinetic, potential = m.energy(q, dq)
        assert_rel(kinetic, r["kinetic"], "kinetic energy")
        elastic = 0.5 * np.sum(k * q**2)
        # Scale of the potential: its terms' magnitudes (it may cross zero).
        scale = np.sum(
            np.asarray(p["masses"]) * np.linalg.norm(p["gravity"])
            * np.linalg.norm(r["mass_points"], axis=1)
        ) + elastic
        assert_rel(potential, r["gravity_potential"] + elastic, "potential energy", scale=scale)


@pytest.mark.parametrize("regime", REGIMES)
def test_forward_and_inverse_dynamics(case, regime):
    ref, p, m = case
    rng = np.random.default_rng(11)
    K, D = np.diag(p["stiffness"]), np.diag(p["damping"])
    for q, dq in _points(ref.n, regime):
        r = ref.evaluate(p, q, dq)
        tau = rng.uniform(-0.05, 0.05, ref.n)
        f_ext = rng.uniform(-0.5, 0.5, 2)
        # B ddq + (C + D) dq + G + K q = tau + J^T f_ext, solved here.
        rhs = tau + r["J"].T @ f_ext - (r["C"] + D) @ dq - r["G"] - K @ q
        ddq = np.linalg.solve(r["B"], rhs)
        assert_rel(m.forward_dynamics(q, dq, tau, f_ext), ddq, "forward dynamics")
        assert_rel(m.forward_dynamics(q, dq, tau), np.linalg.solve(r["B"], rhs - r["J"].T @ f_ext),
                   "forward dynamics, f_ext omitted")
        ddq_in = rng.uniform(-3, 3, ref.n)
        tau_ref = r["B"] @ ddq_in + (r["C"] + D) @ dq + r["G"] + K @ q - r["J"].T @ f_ext
        scale = np.max(
            np.abs(r["B"]) @ np.abs(ddq_in) + np.abs(r["C"] + D) @ np.abs(dq) + np.abs(r["G"])
            + np.abs(K @ q) + np.abs(r["J"].T) @ np.abs(f_ext)
        )
        tau_out = m.inverse_dynamics(q, dq, ddq_in, f_ext)
        assert_rel(tau_out, tau_ref, "inverse dynamics", scale=scale)
        assert_rel(m.forward_dynamics(q, dq, tau_out, f_ext), ddq_in, "forward(inverse(ddq))")


def test_sweep_through_all_curvatures(case):
    """Dense line through q = 0 out to |q| = 3.6: every branch of the series/closed forms."""
    ref, p, m = case
    rng = np.random.default_rng(3)
    direction = rng.uniform(0.5, 1.0, ref.n) * rng.choice([-1.0, 1.0], ref.n)
    direction[0] = 1.0  # segment 1 passes exactly through |q| = 1, 2, 3 on the grid
    dq = rng.uniform(-2, 2, ref.n)
    for t in np.concatenate([np.linspace(-3.6, 3.6, 73), [1 - 1e-13, 1 + 1e-13, -2 + 1e-13]]):
        q = t * direction
        r = ref.evaluate(p, q, dq)
        assert_rel(m.inertia(q), r["B"], f"B at t={t}")
        c_scale = np.max(np.abs(r["B"])) * np.max(np.abs(dq))
        assert_rel(m.coriolis(q, dq), r["C"], f"C at t={t}", floor=c_scale)
        assert_rel(m.gravity(q), r["G"], f"G at t={t}")
        assert_rel(m.jacobian(q), r["J"], f"J at t={t}")
        assert_rel(m.augmented_jacobian_dot(q, dq), r["J_m_dot"], f"dJ_m/dt at t={t}")
