"""The benchmark's numpy reference computes the same B, C, G, J as softarm.Model.

The comparison in docs/BENCHMARKS.md is only apples to apples if both sides
compute the same numbers. The reference itself is also checked against oracles
that share nothing with either implementation: a sympy derivation of SPEC 2's
definitions, high-precision derivatives of sin(x)/x, closed forms at q = 0.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
import sympy as sp

import softarm
from softarm.bench.numpy_reference import NumpyArm, sinc_derivatives

TOL = 1e-10


def random_arm(n: int, seed: int, gravity=(1.3, -9.81)):
    rng = np.random.default_rng(seed)
    params = dict(
        lengths=rng.uniform(0.05, 0.2, n),
        masses=rng.uniform(0.01, 0.1, n),
        stiffness=rng.uniform(0.1, 1.0, n),
        damping=rng.uniform(0.01, 0.1, n),
        gravity=gravity,
        inertias=rng.uniform(1e-5, 1e-3, n),
        base=(0.1, -0.2, 0.7),
    )
    return softarm.Model(**params), NumpyArm(**params), rng


def assert_terms_match(model, arm, q, dq):
    b, c, g, j = arm.all_terms(q, dq)
    b_ref, c_ref, g_ref, j_ref = model.inertia(q), model.coriolis(q, dq), model.gravity(q), model.jacobian(q)
    b_scale = np.abs(b_ref).max()
    # C vanishes at q = 0 (B is even in q), so its natural size is |B| |dq|, not |C|.
    c_scale = b_scale * max(np.abs(dq).max(), 1e-300)
    g_scale = max(np.abs(g_ref).max(), np.sum(arm.masses * arm.lengths) * np.linalg.norm(arm.gravity_vector))
    assert np.abs(b - b_ref).max() <= TOL * b_scale
    assert np.abs(c - c_ref).max() <= TOL * c_scale
    if g_scale > 0:
        assert np.abs(g - g_ref).max() <= TOL * g_scale
    else:
        assert np.array_equal(g, np.zeros(arm.n)) and np.array_equal(g_ref, np.zeros(arm.n))
    assert np.abs(j - j_ref).max() <= TOL * arm.lengths.sum()
    # The separate entry points give what all_terms gives.
    np.testing.assert_array_equal(arm.inertia(q), b)
    np.testing.assert_array_equal(arm.coriolis(q, dq), c)
    np.testing.assert_array_equal(arm.gravity(q), g)
    np.testing.assert_allclose(arm.jacobian(q), j, rtol=0, atol=1e-15 * arm.lengths.sum())


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 13])
def test_matches_model_at_random_states(n):
    model, arm, rng = random_arm(n, seed=n)
    for _ in range(5):
        q = rng.uniform(-2.5, 2.5, n)
        dq = rng.uniform(-2.0, 2.0, n)
        assert_terms_match(model, arm, q, dq)


@pytest.mark.parametrize("n", [1, 2, 5])
def test_matches_model_at_and_near_straight(n):
    model, arm, rng = random_arm(n, seed=100 + n)
    dq = rng.uniform(-2.0, 2.0, n)
    mixed = rng.uniform(-1.0, 1.0, n)
    mixed[::2] = 0.0
    for q in (np.zeros(n), np.full(n, 1e-9), np.full(n, -1e-9), mixed, np.full(n, 0.5), np.full(n, -0.5)):
        assert_terms_match(model, arm, q, dq)


def test_level_plane_gravity_is_zero():
    model, arm, rng = random_arm(4, seed=7, gravity=(0.0, 0.0))
    q = rng.uniform(-1, 1, 4)
    assert np.array_equal(arm.gravity(q), np.zeros(4))
    assert_terms_match(model, arm, q, rng.uniform(-1, 1, 4))


@pytest.mark.parametrize("n", [1, 3, 6])
def test_products_match_model(n):
    model, arm, rng = random_arm(n, seed=200 + n)
    q, dq, v, a, tau = rng.uniform(-1.5, 1.5, (5, n))
    f = rng.uniform(-1, 1, 2)
    scale = np.abs(model.inertia(q)).max()
    bias = arm.bias_product(q, dq, v, a)
    assert np.abs(bias - model.bias_product(q, dq, v, a)).max() <= TOL * max(scale, np.abs(bias).max())
    jtf = arm.jacobian_transpose_times(q, f)
    np.testing.assert_allclose(jtf, model.jacobian_transpose_times(q, f), rtol=0,
                               atol=TOL * arm.lengths.sum() * np.abs(f).max())
    ddq = arm.forward_dynamics(q, dq, tau, f_ext=f)
    ddq_ref = model.forward_dynamics(q, dq, tau, f_ext=f)
    # B is well conditioned at these states; the solve may amplify by cond(B).
    cond = np.linalg.cond(model.inertia(q))
    assert np.abs(ddq - ddq_ref).max() <= TOL * cond * np.abs(ddq_ref).max()


def symbolic_terms(lengths, masses, inertias, gravity, base):
    """B, C, G, J of SPEC 2 derived by sympy from the mass-point positions."""
    n = len(lengths)
    q = sp.symbols(f"q0:{n}")
    dq = sp.symbols(f"dq0:{n}")
    theta = [sp.Float(base[2])]
    p = [sp.Matrix([base[0], base[1]])]
    for i in range(n):
        # Tip of a constant-curvature segment in its base frame: L [sin q / q, (1 - cos q) / q].
        local = sp.Matrix([lengths[i] * sp.sin(q[i]) / q[i], lengths[i] * (1 - sp.cos(q[i])) / q[i]])
        rot = sp.Matrix([[sp.cos(theta[i]), -sp.sin(theta[i])], [sp.sin(theta[i]), sp.cos(theta[i])]])
        p.append(p[i] + rot * local)
        theta.append(theta[i] + q[i])
    qv = sp.Matrix(q)
    b = sp.zeros(n, n)
    potential = 0
    for i in range(n):
        c = (p[i] + p[i + 1]) / 2
        jc = c.jacobian(qv)
        link_angle = theta[i] + q[i] / 2
        jphi = sp.Matrix([[sp.diff(link_angle, qk) for qk in q]])
        b += masses[i] * jc.T * jc + inertias[i] * jphi.T * jphi
        potential += -masses[i] * (gravity[0] * c[0] + gravity[1] * c[1])
    cor = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            # SPEC 2: C_ij = sum_k 1/2 (dB_ij/dq_k + dB_ik/dq_j - dB_jk/dq_i) dq_k
            cor[i, j] = sum(
                (sp.diff(b[i, j], q[k]) + sp.diff(b[i, k], q[j]) - sp.diff(b[j, k], q[i])) * dq[k] / 2
                for k in range(n)
            )
    g = sp.Matrix([sp.diff(potential, qk) for qk in q])
    jac = p[n].jacobian(qv)
    return sp.lambdify([q, dq], [b, cor, g, jac], "mpmath")


@pytest.mark.parametrize("n", [1, 2, 3])
def test_reference_matches_symbolic_definition(n):
    rng = np.random.default_rng(300 + n)
    lengths = rng.uniform(0.05, 0.2, n)
    masses = rng.uniform(0.01, 0.1, n)
    inertias = rng.uniform(1e-5, 1e-3, n)
    gravity = (0.7, -9.81)
    base = (0.1, -0.2, 0.7)
    terms = symbolic_terms(lengths, masses, inertias, gravity, base)
    arm = NumpyArm(lengths, masses, np.ones(n), np.ones(n), gravity=gravity, inertias=inertias, base=base)
    mpmath.mp.dps = 30
    for _ in range(3):
        q = rng.uniform(-2.0, 2.0, n)  # away from 0, where the symbolic forms are 0/0
        dq = rng.uniform(-2.0, 2.0, n)
        expected = [np.array(mpmath.matrix(x).tolist(), dtype=float) for x in terms(q, dq)]
        b, c, g, j = arm.all_terms(q, dq)
        b_scale = np.abs(expected[0]).max()
        assert np.abs(b - expected[0]).max() <= TOL * b_scale
        assert np.abs(c - expected[1]).max() <= TOL * b_scale * np.abs(dq).max()
        assert np.abs(g - expected[2].ravel()).max() <= TOL * np.abs(expected[2]).max()
        assert np.abs(j - expected[3]).max() <= TOL * lengths.sum()


def test_single_segment_closed_form_when_straight():
    length, mass, inertia = 0.12, 0.07, 3e-4
    arm = NumpyArm([length], [mass], [0.4], [0.03], gravity=(0.0, -9.81), inertias=[inertia])
    b, c, g, j = arm.all_terms([0.0], [1.3])
    # Straight: the mass point moves by L/4 per radian across the arm, the link turns at 1/2.
    assert b[0, 0] == pytest.approx(mass * length**2 / 16 + inertia / 4, rel=1e-15)
    assert c[0, 0] == 0.0  # B is even in q, so dB/dq = 0 at q = 0
    assert g[0] == pytest.approx(mass * 9.81 * length / 4, rel=1e-15)
    np.testing.assert_allclose(j, [[0.0], [length / 2]], rtol=0, atol=1e-18)


def test_straight_is_the_limit_of_nearly_straight():
    _, arm, rng = random_arm(4, seed=11)
    dq = rng.uniform(-1, 1, 4)
    eps = 1e-9
    at_zero = arm.all_terms(np.zeros(4), dq)
    plus = arm.all_terms(np.full(4, eps), dq)
    minus = arm.all_terms(np.full(4, -eps), dq)
    b_scale = np.abs(at_zero[0]).max()
    scales = (b_scale, b_scale * np.abs(dq).max(), np.abs(at_zero[2]).max(), np.abs(at_zero[3]).max())
    for x0, xp, xm, scale in zip(at_zero, plus, minus, scales):
        assert np.all(np.isfinite(x0))
        # The odd (first-order) part cancels in the mean of +eps and -eps; what is
        # left is O(eps^2) plus rounding, so the value at exactly 0 must be the limit.
        assert np.abs(0.5 * (xp + xm) - x0).max() <= 1e-12 * scale
        # And it is continuous: the one-sided change is first order in eps.
        assert np.abs(xp - x0).max() <= 10 * eps * scale


def test_bdot_minus_2c_is_skew():
    _, arm, rng = random_arm(5, seed=21)
    q, dq = rng.uniform(-1.5, 1.5, (2, 5))
    h = 1e-6
    b_dot = (arm.inertia(q + h * dq) - arm.inertia(q - h * dq)) / (2 * h)
    n_mat = b_dot - 2 * arm.coriolis(q, dq)
    # Central differences leave O(h^2) error, far below the size of the entries.
    assert np.abs(n_mat + n_mat.T).max() <= 1e-8 * np.abs(b_dot).max()


@pytest.mark.parametrize(
    "x", [0.0, 1e-12, -1e-9, 3e-5, 0.2, -0.4999999, 0.5, 0.5000001, -0.9, 1.7, 3.0, -6.0])
def test_sinc_derivatives_high_precision(x):
    f, d1, d2 = (float(v) for v in sinc_derivatives(np.array(x)))
    mpmath.mp.dps = 50
    sinc = lambda t: mpmath.sin(t) / t if t != 0 else mpmath.mpf(1)  # noqa: E731
    # Around x = 0 the series of sin(t)/t gives the exact derivatives.
    xm = mpmath.mpf(x)
    if x == 0.0:
        expected = (1.0, 0.0, -1.0 / 3.0)
    else:
        expected = tuple(float(mpmath.diff(sinc, xm, k)) for k in range(3))
    assert f == pytest.approx(expected[0], rel=1e-15, abs=1e-300)
    assert d1 == pytest.approx(expected[1], rel=1e-14, abs=1e-300)
    assert d2 == pytest.approx(expected[2], rel=1e-14, abs=1e-300)
