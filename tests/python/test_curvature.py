"""Curvature control and the actuation chain through the bindings (SPEC 3).

References are independent of the code under test: the control law of notes
Fig. 7 re-evaluated in numpy from the bindings' B, C, G, K, D; closed forms of
the reference generators; the analytic second-order step response and
scipy.signal.cont2discrete(method='zoh') for the filter; hand-derived
pressures for the mapping. The closed-loop tests integrate a "true" plant
Model whose parameters differ from the controller's nominal ones, so the
integral term has a model error to remove.
"""

import math

import numpy as np
import pytest
from scipy import signal

import softarm
from closed_loop_support import SemiImplicitArm

# ---------------------------------------------------------------------------
# helpers


def random_model(rng, n, gravity=True):
    return softarm.Model(
        rng.uniform(0.05, 0.2, n),
        rng.uniform(0.02, 0.1, n),
        rng.uniform(0.1, 1.0, n),
        rng.uniform(0.01, 0.1, n),
        gravity=tuple(rng.uniform(-9.81, 9.81, 2)) if gravity else (0.0, 0.0),
        inertias=rng.uniform(1e-5, 1e-4, n),
        base=(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3)),
    )


def curvature_law(m, q, dq, q_ref, dq_ref, ddq_ref, gain, integral):
    """τ = K q̄ + D q̄̇ + C(q, q̇) q̄̇ + B(q) q̄̈ + G(q) + I_q w (notes Fig. 7)."""
    return (
        m.stiffness() @ q_ref
        + m.damping() @ dq_ref
        + m.coriolis(q, dq) @ dq_ref
        + m.inertia(q) @ ddq_ref
        + m.gravity(q)
        + gain * integral
    )


# ---------------------------------------------------------------------------
# control law


@pytest.mark.parametrize("n", [1, 3, 5, 8])
def test_torque_matches_the_equation_for_random_states(n):
    rng = np.random.default_rng(100 + n)
    m = random_model(rng, n)
    gain = rng.uniform(0.0, 2.0, n)
    limit = rng.uniform(0.2, 1.0, n)
    ctrl = softarm.CurvatureController(m, gain, limit)
    dt = 0.002
    for _ in range(20):
        q, q_ref = rng.uniform(-1.5, 1.5, (2, n))
        dq, dq_ref = rng.uniform(-3.0, 3.0, (2, n))
        ddq_ref = rng.uniform(-10.0, 10.0, n)
        w = rng.uniform(-1.2, 1.2, n) * limit  # some at the clamp
        w0 = np.clip(w, -limit, limit)
        ctrl.set_integral(w)
        np.testing.assert_array_equal(ctrl.integral, w0)
        integrate = bool(rng.integers(0, 2))
        tau = ctrl.compute(q, dq, q_ref, dq_ref, ddq_ref, integrate, dt)
        w1 = np.clip(w0 + (q_ref - q) * dt, -limit, limit) if integrate else w0
        np.testing.assert_allclose(ctrl.integral, w1, rtol=0, atol=1e-15)
        expected = curvature_law(m, q, dq, q_ref, dq_ref, ddq_ref, gain, w1)
        np.testing.assert_allclose(tau, expected, rtol=1e-10, atol=1e-12)


def test_integral_accumulates_and_clamps_per_segment():
    m = softarm.Model([0.1] * 3, [0.05] * 3, [0.4] * 3, [0.03] * 3)
    limit = np.array([0.01, 0.05, 10.0])
    ctrl = softarm.CurvatureController(m, 1.5, limit)
    q = np.array([0.1, 0.1, 0.1])
    q_ref = np.array([0.6, -0.4, 0.3])  # errors 0.5, -0.5, 0.2
    z = np.zeros(3)
    dt = 0.001
    for k in range(1, 201):
        ctrl.compute(q, z, q_ref, z, z, True, dt)
        expected = np.clip(k * dt * (q_ref - q), -limit, limit)
        np.testing.assert_allclose(ctrl.integral, expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ctrl.integral, [0.01, -0.05, 0.04], atol=1e-14)
    # Frozen, then reset.
    ctrl.compute(q, z, q_ref, z, z, False, dt)
    np.testing.assert_allclose(ctrl.integral, [0.01, -0.05, 0.04], atol=1e-14)
    ctrl.reset_integral()
    np.testing.assert_array_equal(ctrl.integral, z)


def test_controller_rejects_bad_arguments():
    m = softarm.Model([0.1] * 3, [0.05] * 3, [0.4] * 3, [0.03] * 3)
    with pytest.raises(ValueError, match="integral_gain"):
        softarm.CurvatureController(m, [1.0, -1.0, 1.0], 0.1)
    with pytest.raises(ValueError, match="integral_limit"):
        softarm.CurvatureController(m, 1.0, [0.1, 0.1])
    with pytest.raises(TypeError, match="model"):
        softarm.CurvatureController("arm", 1.0, 0.1)
    ctrl = softarm.CurvatureController(m, 1.0, 0.1)
    with pytest.raises(ValueError, match="q_ref"):
        ctrl.compute(np.zeros(3), np.zeros(3), np.zeros(4), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="dt"):
        ctrl.compute(*(np.zeros(3),) * 5, True, -1.0)


# ---------------------------------------------------------------------------
# reference generators


def test_paper_cosine_reference_and_its_derivatives():
    ref = softarm.CurvatureReference.cosine(5)
    assert ref.n == 5 and ref.kind == "cosine"
    w = 2 * math.pi / 3
    for t in [0.0, 0.4, 1.5, 2.9, 10.25]:
        q, dq, ddq = ref.evaluate(t)
        np.testing.assert_allclose(q, math.pi / 20 - math.pi / 24 * math.cos(w * t), atol=1e-15)
        np.testing.assert_allclose(dq, math.pi / 24 * w * math.sin(w * t), atol=1e-15)
        np.testing.assert_allclose(ddq, math.pi / 24 * w * w * math.cos(w * t), atol=1e-15)
    custom = softarm.CurvatureReference.cosine([0.1, -0.2], amplitude=[0.3, 0.05], period=2.0)
    q, dq, _ = custom.evaluate(0.5)  # a quarter period: cos = 0, sin = 1
    np.testing.assert_allclose(q, [0.1, -0.2], atol=1e-15)
    np.testing.assert_allclose(dq, [0.3 * math.pi, 0.05 * math.pi], atol=1e-15)


def test_sampled_reference_interpolates_and_holds_the_ends():
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.01, 0.3, 40)) - 0.5
    values = rng.uniform(-1, 1, (40, 3))
    ref = softarm.CurvatureReference.sampled(times, values)
    assert ref.n == 3 and ref.start_time == times[0] and ref.end_time == times[-1]
    for t in np.linspace(times[0] - 1.0, times[-1] + 1.0, 501):
        q, dq, ddq = ref.evaluate(t)
        for i in range(3):
            assert q[i] == pytest.approx(np.interp(t, times, values[:, i]), abs=1e-13)
        k = np.searchsorted(times, t, side="right") - 1
        if 0 <= k < len(times) - 1:
            slope = (values[k + 1] - values[k]) / (times[k + 1] - times[k])
        else:
            slope = np.zeros(3)
        np.testing.assert_allclose(dq, slope, rtol=1e-12, atol=1e-13)
        np.testing.assert_array_equal(ddq, np.zeros(3))
    q, dq, _ = ref.evaluate(times[0] - 5.0)
    np.testing.assert_array_equal(q, values[0])
    np.testing.assert_array_equal(dq, np.zeros(3))
    q, dq, _ = ref.evaluate(times[-1])
    np.testing.assert_array_equal(q, values[-1])
    np.testing.assert_array_equal(dq, np.zeros(3))


def test_sampled_reference_rejects_bad_times():
    v = np.zeros((3, 2))
    with pytest.raises(ValueError, match=r"times\[2\]"):
        softarm.CurvatureReference.sampled([0.0, 1.0, 1.0], v)
    with pytest.raises(ValueError, match=r"times\[1\]"):
        softarm.CurvatureReference.sampled([0.0, -1.0, 2.0], v)
    with pytest.raises(ValueError, match="times"):
        softarm.CurvatureReference.sampled([0.0, float("nan"), 2.0], v)
    with pytest.raises(ValueError, match="values"):
        softarm.CurvatureReference.sampled([0.0, 1.0], v)
    with pytest.raises(ValueError, match="values"):
        softarm.CurvatureReference.sampled([0.0, 1.0, 2.0], np.zeros(3))


def test_constant_reference():
    ref = softarm.CurvatureReference.constant([0.2, -0.3])
    q, dq, ddq = ref.evaluate(12.0)
    np.testing.assert_array_equal(q, [0.2, -0.3])
    np.testing.assert_array_equal(dq, [0.0, 0.0])
    np.testing.assert_array_equal(ddq, [0.0, 0.0])


# ---------------------------------------------------------------------------
# torque filter


def analytic_step(w, zeta, t):
    """Unit-step response of ÿ + 2ζωẏ + ω²y = ω²u from rest."""
    t = np.asarray(t)
    if zeta < 1.0:
        wd = w * math.sqrt(1 - zeta**2)
        return 1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))
    if zeta == 1.0:
        return 1 - np.exp(-w * t) * (1 + w * t)
    r = w * math.sqrt(zeta**2 - 1)
    s1, s2 = -zeta * w + r, -zeta * w - r
    return 1 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2)


def test_filter_step_response_is_the_analytic_one_at_the_samples():
    dt = 0.001
    omega = np.array([2 * math.pi * 10] * 3 + [2 * math.pi * 2])
    zeta = np.array([0.3, 1.0, 2.5, 0.7])  # under, critical, over, default
    f = softarm.TorqueFilter(omega, zeta, dt)
    ys = np.array([f.step(np.ones(4)) for _ in range(1500)])
    t = dt * np.arange(1, 1501)
    for i in range(4):
        np.testing.assert_allclose(ys[:, i], analytic_step(omega[i], zeta[i], t), rtol=0, atol=1e-12)


def zoh_matrices(w, zeta, dt):
    a = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    b = np.array([[0.0], [w * w]])
    ad, bd, *_ = signal.cont2discrete((a, b, np.array([[1.0, 0.0]]), np.zeros((1, 1))), dt, "zoh")
    return ad, bd[:, 0]


def test_filter_matches_scipy_zoh_for_ramp_and_sine_inputs():
    dt = 0.001
    omega = np.array([62.8, 62.8, 20.0, 300.0])
    zeta = np.array([0.7, 1.0, 0.2, 1.8])
    f = softarm.TorqueFilter(omega, zeta, dt)
    mats = [zoh_matrices(omega[i], zeta[i], dt) for i in range(4)]
    for i, (ad, bd) in enumerate(mats):
        np.testing.assert_allclose(f.discrete_a(i), ad, rtol=1e-12, atol=1e-12 * np.abs(ad).max())
        np.testing.assert_allclose(f.discrete_b(i), bd, rtol=1e-12, atol=1e-12 * np.abs(bd).max())
    x = np.zeros((4, 2))
    worst = 0.0
    for k in range(3000):
        t = k * dt
        u = 0.3 * t + 0.1 * np.sin(2 * math.pi * 3 * t + np.arange(4))
        y = f.step(u)
        for i, (ad, bd) in enumerate(mats):
            x[i] = ad @ x[i] + bd * u[i]
        worst = max(worst, np.abs(y - x[:, 0]).max())
    assert worst < 1e-11


def test_filter_reset_and_arguments():
    f = softarm.TorqueFilter(62.8, 0.7, 0.001, n=3)
    assert f.n == 3
    f.reset([0.1, -0.2, 0.3])
    for _ in range(100):
        y = f.step([0.1, -0.2, 0.3])
    np.testing.assert_array_equal(y, [0.1, -0.2, 0.3])
    np.testing.assert_array_equal(f.output_rate, np.zeros(3))
    with pytest.raises(ValueError, match="omega_n"):
        softarm.TorqueFilter([10.0, 0.0], 0.7, 0.001)
    with pytest.raises(ValueError, match="zeta"):
        softarm.TorqueFilter(10.0, [0.7, -0.1], 0.001)
    with pytest.raises(ValueError, match="dt"):
        softarm.TorqueFilter(10.0, 0.7, 0.0, n=2)


# ---------------------------------------------------------------------------
# torque -> pressures


def test_mapping_round_trips_torque_inside_the_limits():
    rng = np.random.default_rng(9)
    alpha = np.array([0.004, 0.002, 0.01, 0.005, 0.004])
    pm = softarm.PressureMapping(alpha, 0.001)
    for _ in range(200):
        tau = rng.uniform(-0.999, 0.999, 5) * alpha * 150.0
        p = pm.map(tau)
        assert not pm.any_saturated
        assert p.min() >= 0.0 and p.max() <= 150.0
        np.testing.assert_allclose(alpha * (p[0::2] - p[1::2]), tau, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(pm.torque_from_pressures(p), tau, rtol=1e-12, atol=1e-15)
        # Centred on the bias whenever both chambers fit.
        centred = np.abs(tau / alpha) <= 100.0  # 50 ± Δp/2 within [0, 150]
        np.testing.assert_allclose(
            (p[0::2] + p[1::2])[centred] / 2, 50.0, rtol=0, atol=1e-12
        )


def test_mapping_shift_keeps_the_differential_and_saturation_clamps_it():
    pm = softarm.PressureMapping([0.004] * 3, 0.001)
    p = pm.map([0.5, -0.48, 0.8])  # Δp = 125, -120, 200 kPa
    np.testing.assert_allclose(p[:4], [125.0, 0.0, 0.0, 120.0], atol=1e-12)
    np.testing.assert_allclose(p[4:], [150.0, 0.0], atol=1e-12)
    np.testing.assert_array_equal(pm.saturated, [False, False, True])
    tau = pm.torque_from_pressures(p)
    np.testing.assert_allclose(tau[:2], [0.5, -0.48], rtol=1e-12)
    assert tau[2] == pytest.approx(0.004 * (150.0 - 0.0), rel=1e-14)  # α (p_max − p_min)
    assert pm.max_torque(2) == pytest.approx(0.6, rel=1e-15)


def test_mapping_slew_limit():
    pm = softarm.PressureMapping([0.004], 0.001, slew_rate=5000.0)  # 5 kPa per tick
    target_dp = 47.0  # 73.5 / 26.5 kPa
    for k in range(1, 5):
        p = pm.map([0.004 * target_dp])
        np.testing.assert_allclose(p, [50 + 5 * k, 50 - 5 * k], atol=1e-12)
        assert pm.any_saturated
    p = pm.map([0.004 * target_dp])
    np.testing.assert_allclose(p, [73.5, 26.5], atol=1e-12)
    assert not pm.any_saturated
    pm.reset([10.0, 10.0])
    p = pm.map([0.0])
    np.testing.assert_allclose(p, [15.0, 15.0], atol=1e-12)


def test_mapping_pass_through_and_bad_limits():
    pm = softarm.PressureMapping([0.004, 0.004], 0.001, p_bias=40.0, p_min=10.0, p_max=120.0)
    p = pm.pass_through([5.0, 50.0, 130.0, 60.0])
    np.testing.assert_array_equal(p, [10.0, 50.0, 120.0, 60.0])
    np.testing.assert_array_equal(pm.saturated, [True, True])
    with pytest.raises(ValueError, match="p_max"):
        softarm.PressureMapping([0.004], 0.001, p_min=100.0, p_max=50.0, p_bias=75.0)
    with pytest.raises(ValueError, match="p_bias"):
        softarm.PressureMapping([0.004], 0.001, p_bias=200.0)
    with pytest.raises(ValueError, match=r"alpha\[1\]"):
        softarm.PressureMapping([0.004, -0.004], 0.001)


# ---------------------------------------------------------------------------
# closed loop, in process: nominal arm of SPEC 8 controlled, a mismatched plant
# integrated (stiffness +20 %, damping +30 %, mass +10 %).

N = 5
DT = 1e-3
NOMINAL = dict(lengths=[0.1] * N, masses=np.full(N, 0.05), stiffness=np.full(N, 0.4),
               damping=np.full(N, 0.03))
ALPHA = np.full(N, 0.004)
OMEGA_N = 2 * math.pi * 10
ZETA = 0.7
# Defaults for config/controller.yaml. The closed loop K e + D ė + I∫e on the
# arm is stable only for I_q < d ω_1² (Routh–Hurwitz on the slowest mode;
# d ω_1² ≈ 0.5 N·m/(rad·s) for the nominal arm, ≈ 0.7 for this plant): 0.2
# keeps a factor ≥ 2.5 of margin, with the filter's lag on top.
INTEGRAL_GAIN = 0.2  # N·m/(rad·s)
INTEGRAL_LIMIT = 0.5  # rad·s, i.e. at most 0.1 N·m of integral torque


def plant_model():
    return softarm.Model(
        NOMINAL["lengths"], NOMINAL["masses"] * 1.1, NOMINAL["stiffness"] * 1.2,
        NOMINAL["damping"] * 1.3,
    )


def closed_loop(reference, integral_gain, duration, substeps=2):
    """q(t), q̄(t) at 1 kHz: controller → filter → pressures → plant (the
    linearly implicit integration of closed_loop_support.SemiImplicitArm)."""
    nominal = softarm.Model(**NOMINAL)
    plant = SemiImplicitArm(plant_model(), DT, substeps)
    ctrl = softarm.CurvatureController(nominal, integral_gain, INTEGRAL_LIMIT)
    filt = softarm.TorqueFilter(OMEGA_N, ZETA, DT, n=N)
    mapping = softarm.PressureMapping(ALPHA, DT)
    steps = int(round(duration / DT))
    qs, refs = np.empty((steps, N)), np.empty((steps, N))
    saturated = 0
    for s in range(steps):
        q_ref, dq_ref, ddq_ref = reference.evaluate(s * DT)
        tau = ctrl.compute(plant.q, plant.dq, q_ref, dq_ref, ddq_ref, True, DT)
        pressures = mapping.map(filt.step(tau))
        saturated += mapping.any_saturated
        plant.step(mapping.torque_from_pressures(pressures))  # held over the period
        qs[s], refs[s] = plant.q, q_ref
    assert saturated == 0
    return qs, refs


def tracking_error(qs, refs, window):
    e = (refs - qs)[-window:]
    rms = np.sqrt(np.mean(e**2, axis=0))
    return rms, math.sqrt(np.sum(rms**2))


def test_constant_reference_integral_removes_the_stiffness_offset():
    q_bar = np.array([0.3, -0.2, 0.25, 0.1, -0.3])
    ref = softarm.CurvatureReference.constant(q_bar)
    # Without the integral the arm settles where K_plant q = K_nominal q̄.
    predicted = q_bar * (1 - 0.4 / (0.4 * 1.2))
    qs, refs = closed_loop(ref, 0.0, 15.0)
    np.testing.assert_allclose(refs[-1] - qs[-1], predicted, rtol=1e-3, atol=0)
    assert np.abs((refs - qs)[-1000:] - predicted).max() < 1e-3 * np.abs(predicted).min()
    # With it the error goes to (nearly) zero.
    qs, refs = closed_loop(ref, INTEGRAL_GAIN, 15.0)
    err = np.abs((refs - qs)[-1000:]).max(axis=0)
    assert np.all(err <= 0.02 * np.abs(predicted)), err / np.abs(predicted)


def test_paper_cosine_is_tracked_better_with_the_integral():
    ref = softarm.CurvatureReference.cosine(N)
    window = int(round(2 * 3.0 / DT))  # the last two periods of four
    rms0, e0 = tracking_error(*closed_loop(ref, 0.0, 12.0), window)
    rms1, e1 = tracking_error(*closed_loop(ref, INTEGRAL_GAIN, 12.0), window)
    print(f"E without integral {e0:.4f} rad, with I_q = {INTEGRAL_GAIN}: {e1:.4f} rad")
    # Both track (the reference swings by 2·π/24 ≈ 0.26 rad) ...
    assert e0 < 0.1 and e1 < 0.1
    # ... and the integral removes the offset the stiffness error causes.
    assert e1 < 0.7 * e0
    assert np.all(rms1 < rms0)
