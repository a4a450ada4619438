"""softarm.MocapEstimator through the bindings (SPEC 3).

Mocap frames are synthesised from a known curvature trajectory through the
model's forward kinematics (softarm.Model.forward_kinematics), lifted to 3D
poses on the robot plane with scipy's rotations (plus a random pitch and roll
of each body about its own axes and a random quaternion sign, none of which
change the projected angle). References are the trajectory itself and the
Kalman equations re-evaluated in numpy.

Python frame format: ingest(utime, ids (k,), positions (k, 3),
orientations (k, 4) as w, x, y, z, tracked (k,) = all True).
"""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import softarm
from softarm import MocapEstimator, MocapRejection

PERIOD = 4000  # 250 Hz mocap [µs]

# Columns: the plane's first axis, second axis and normal.
PLANE_AXES = {
    "xy": np.eye(3)[:, [0, 1, 2]],
    "yz": np.eye(3)[:, [1, 2, 0]],
    "zx": np.eye(3)[:, [2, 0, 1]],
}


class Rig:
    """An arm whose frames 0..n carry mocap bodies ids[0..n] (ids[0] = -1: base untracked)."""

    def __init__(self, n, plane="xy", base_tracked=False, base=(0.2, -0.1, 0.7), seed=1):
        self.n = n
        self.plane = plane
        self.base = np.asarray(base, dtype=float)
        self.model = softarm.Model(
            np.linspace(0.08, 0.12, n), np.full(n, 0.05), np.full(n, 0.4), np.full(n, 0.03),
            base=self.base,
        )
        self.ids = [40 if base_tracked else -1] + [10 + 3 * i for i in range(1, n + 1)]
        self.rng = np.random.default_rng(seed)

    def estimator(self, **kwargs):
        return MocapEstimator(self.n, self.ids, base_pose=self.base, plane=self.plane, **kwargs)

    def frame(self, q):
        """(ids, positions, orientations) of the bodies at curvature q, in reverse order."""
        poses = self.model.forward_kinematics(np.asarray(q, dtype=float))
        A = PLANE_AXES[self.plane]
        frames = [i for i in range(self.n, -1, -1) if self.ids[i] >= 0]
        th = poses[frames, 2]
        k = len(frames)
        Rz = np.zeros((k, 3, 3))
        Rz[:, 0, 0] = np.cos(th)
        Rz[:, 0, 1] = -np.sin(th)
        Rz[:, 1, 0] = np.sin(th)
        Rz[:, 1, 1] = np.cos(th)
        Rz[:, 2, 2] = 1.0
        # Pitch about the body's y, then roll about its (pitched) x axis.
        tilt = Rotation.from_euler("YX", self.rng.uniform(-0.6, 0.6, (k, 2)))
        R = A @ Rz @ tilt.as_matrix()
        xyzw = Rotation.from_matrix(R).as_quat()
        wxyz = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
        wxyz *= self.rng.choice([-1.0, 1.0], size=(k, 1))
        planar = np.column_stack([poses[frames, 0], poses[frames, 1], self.rng.uniform(-0.05, 0.05, k)])
        positions = planar @ A.T
        return np.array([self.ids[i] for i in frames]), positions, wxyz

    def ingest(self, est, q, utime):
        return est.ingest(utime, *self.frame(q))


def paper_q(n, t):
    i = np.arange(n)
    return math.pi / 20 - math.pi / 24 * np.cos(2 * math.pi * t / 3 + 0.9 * i)


def paper_dq(n, t):
    i = np.arange(n)
    return math.pi / 24 * (2 * math.pi / 3) * np.sin(2 * math.pi * t / 3 + 0.9 * i)


def transition(dt):
    return np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])


def kalman_steady_state(dt, sigma_m, sigma_j):
    """(posterior P, steady gain K) of the constant-acceleration filter, textbook form."""
    F = transition(dt)
    Q = sigma_j**2 * np.array([
        [dt**5 / 20, dt**4 / 8, dt**3 / 6],
        [dt**4 / 8, dt**3 / 3, dt**2 / 2],
        [dt**3 / 6, dt**2 / 2, dt],
    ])
    P = np.eye(3)
    for _ in range(5000):
        Pp = F @ P @ F.T + Q
        K = Pp[:, 0] / (Pp[0, 0] + sigma_m**2)
        P = Pp - np.outer(K, Pp[0])
    return P, K


def noise_only_error_covariance(dt, sigma_m, sigma_j):
    """Σ = A F Σ Fᵀ Aᵀ + σ_m² K Kᵀ: the error the steady filter makes of measurement noise alone."""
    _, K = kalman_steady_state(dt, sigma_m, sigma_j)
    M = (np.eye(3) - np.outer(K, [1.0, 0.0, 0.0])) @ transition(dt)
    S = np.zeros((3, 3))
    for _ in range(5000):
        S = M @ S @ M.T + sigma_m**2 * np.outer(K, K)
    return S


@pytest.mark.parametrize("plane", ["xy", "yz", "zx"])
@pytest.mark.parametrize("base_tracked", [False, True])
def test_exact_curvature_without_noise(plane, base_tracked):
    rig = Rig(5, plane, base_tracked)
    rng = np.random.default_rng(2)
    for _ in range(10):
        est = rig.estimator()
        q = rng.uniform(-3.1, 3.1, 5)
        assert rig.ingest(est, q, 1000)
        np.testing.assert_allclose(est.q, q, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(est.dq, np.zeros(5))
    est = rig.estimator()
    for t in range(0, 2_000_001, PERIOD):
        q = paper_q(5, t * 1e-6)
        assert rig.ingest(est, q, t)
        np.testing.assert_allclose(est.measured_q, q, rtol=0, atol=1e-12)
    # Constant-acceleration filter on a smooth trajectory: only the lag to its jerk remains.
    np.testing.assert_allclose(est.q, q, rtol=0, atol=1e-5)
    np.testing.assert_allclose(est.dq, paper_dq(5, 2.0), rtol=0, atol=2e-3)
    assert est.accepted == 501 and est.rejected_total == 0


def test_convergence_under_angle_noise_matches_the_kalman_equations():
    sigma, sigma_j, dt = 0.01, 10.0, PERIOD * 1e-6
    rig = Rig(5)
    est = rig.estimator(measurement_noise=sigma, process_noise=sigma_j)
    rng = np.random.default_rng(3)
    eq, edq, eraw = [], [], []
    for t in range(0, 20_000_001, PERIOD):
        q = paper_q(5, t * 1e-6)
        assert rig.ingest(est, q + rng.normal(0.0, sigma, 5), t)
        if t >= 1_000_000:
            eq.append(est.q - q)
            edq.append(est.dq - paper_dq(5, t * 1e-6))
            eraw.append(est.measured_q - q)
    rms = lambda e: float(np.sqrt(np.mean(np.square(e))))  # noqa: E731
    S = noise_only_error_covariance(dt, sigma, sigma_j)
    P, _ = kalman_steady_state(dt, sigma, sigma_j)
    assert rms(eraw) == pytest.approx(sigma, rel=0.05)  # the injected noise
    assert rms(eq) < 0.5 * sigma
    assert 0.85 < rms(eq) / math.sqrt(S[0, 0]) < 1.15
    assert 0.85 < rms(edq) / math.sqrt(S[1, 1]) < 1.15
    for i in range(5):
        np.testing.assert_allclose(est.filter_covariance(i), P, rtol=1e-6, atol=1e-12)


def test_rides_through_a_100ms_dropout():
    sigma, sigma_j, dt = 0.01, 10.0, PERIOD * 1e-6
    rig = Rig(5)
    est = rig.estimator(measurement_noise=sigma, process_noise=sigma_j)
    rng = np.random.default_rng(11)
    S = noise_only_error_covariance(dt, sigma, sigma_j)
    jerk = math.pi / 24 * (2 * math.pi / 3) ** 3
    gap = (2_000_000, 2_100_000)
    worst_gap_ratio, worst_after = 0.0, 0.0
    for t in range(0, 3_000_001, 1000):  # 1 kHz controller ticks
        if t % PERIOD == 0 and not gap[0] < t < gap[1]:
            assert rig.ingest(est, paper_q(5, t * 1e-6) + rng.normal(0.0, sigma, 5), t)
        est.estimate(t)
        err = np.abs(est.q - paper_q(5, t * 1e-6))
        assert np.all(np.isfinite(err))
        if gap[0] < t < gap[1]:
            assert est.last_frame_utime == gap[0]
            tau = (t - gap[0]) * 1e-6
            F = transition(tau)
            bound = 5 * math.sqrt((F @ S @ F.T)[0, 0]) + jerk * tau**3 / 6
            worst_gap_ratio = max(worst_gap_ratio, err.max() / bound)
        elif t >= gap[1] + 100_000:
            worst_after = max(worst_after, err.max())
    assert 0.0 < worst_gap_ratio < 1.0
    assert worst_after < 5 * math.sqrt(S[0, 0])


def test_estimate_between_frames_is_the_prediction():
    rig = Rig(3, "zx", True)
    est, twin = rig.estimator(), rig.estimator()
    rng = np.random.default_rng(5)
    for t in range(0, 400_001, PERIOD):
        frame = rig.frame(paper_q(3, t * 1e-6) + rng.normal(0.0, 0.002, 3))
        assert est.ingest(t, *frame) and twin.ingest(t, *frame)
        q0, dq0 = est.q, est.dq
        qs, dqs = [q0], [dq0]
        for k in (1, 2, 3):
            est.estimate(t + 1000 * k)
            qs.append(est.q)
            dqs.append(est.dq)
        # Constant acceleration: q quadratic with derivative dq, dq linear.
        for k in range(3):
            np.testing.assert_allclose(qs[k + 1] - qs[k], 0.0005 * (dqs[k] + dqs[k + 1]), atol=1e-12)
        np.testing.assert_allclose(dqs[2] - 2 * dqs[1] + dqs[0], 0.0, atol=1e-9)
        est.estimate(t - 2500)  # before the last frame: the frame's state
        np.testing.assert_array_equal(est.q, q0)
        np.testing.assert_array_equal(est.dq, dq0)
    # The filter state extrapolates as q + dq τ + ddq τ²/2, and estimate() never changed it.
    est.estimate(est.last_frame_utime + 3000)
    for i in range(3):
        x = est.filter_state(i)
        np.testing.assert_array_equal(x, twin.filter_state(i))
        np.testing.assert_array_equal(est.filter_covariance(i), twin.filter_covariance(i))
        assert est.q[i] == pytest.approx(x[0] + 0.003 * x[1] + 0.003**2 / 2 * x[2], abs=1e-14)
        assert est.dq[i] == pytest.approx(x[1] + 0.003 * x[2], abs=1e-12)


@pytest.mark.parametrize("plane", ["xy", "yz", "zx"])
def test_curvature_beyond_pi_stays_continuous(plane):
    rig = Rig(3, plane)
    est = rig.estimator()
    previous = None
    for t in range(0, 2_000_001, PERIOD):
        s = t * 1e-6
        q = np.array([2.5 + 2 * math.pi * s, -2.8 - 3.0 * s, math.pi - 0.05 + 0.1 * math.sin(math.pi * s)])
        assert rig.ingest(est, q, t)
        np.testing.assert_allclose(est.measured_q, q, rtol=0, atol=1e-9)
        if previous is not None:
            assert np.max(np.abs(est.q - previous)) < 0.1  # no 2π jumps
        previous = est.q
    assert est.q[0] == pytest.approx(2.5 + 4 * math.pi, abs=1e-6)
    assert est.dq[0] == pytest.approx(2 * math.pi, abs=1e-4)


def test_base_pose_from_config_or_tracked():
    q = np.array([0.3, -0.5, 1.1, 0.05])
    rig = Rig(4, "xy", False, base=(0.3, 0.1, -2.0))
    est = rig.estimator()
    assert rig.ingest(est, q, 10)
    np.testing.assert_allclose(est.q, q, atol=1e-12)
    wrong = MocapEstimator(4, rig.ids, base_pose=(0.3, 0.1, -2.25))
    assert rig.ingest(wrong, q, 10)
    np.testing.assert_allclose(wrong.q, q + [0.25, 0, 0, 0], atol=1e-12)

    rig = Rig(4, "yz", True, base=(0.3, 0.1, 2.8))
    est = MocapEstimator(4, rig.ids, base_pose=(5.0, 5.0, -1.0), plane="yz")  # pose ignored
    ids, _, _ = rig.frame(q)
    assert len(ids) == 5
    assert rig.ingest(est, q, 10)
    np.testing.assert_allclose(est.q, q, atol=1e-12)


@pytest.fixture
def warm():
    rig = Rig(4, "xy", True)
    est = rig.estimator()
    for t in range(0, 200_001, PERIOD):
        assert rig.ingest(est, paper_q(4, t * 1e-6), t)
    return rig, est


def snapshot(est):
    est.estimate(est.last_frame_utime + 2000)
    return (est.last_frame_utime, est.q, est.dq, est.measured_q,
            [est.filter_state(i) for i in range(est.n)], [est.filter_covariance(i) for i in range(est.n)])


def assert_same(a, b):
    assert a[0] == b[0]
    for x, y in zip(a[1:4], b[1:4]):
        np.testing.assert_array_equal(x, y)
    for xs, ys in zip(a[4:], b[4:]):
        for x, y in zip(xs, ys):
            np.testing.assert_array_equal(x, y)


def body_index(rig, ids, frame):
    return int(np.flatnonzero(ids == rig.ids[frame])[0])


def test_each_rejection_reason_counted_exactly_and_state_untouched(warm):
    rig, est = warm
    calls = est.accepted

    def next_frame():
        t = est.last_frame_utime + PERIOD
        ids, pos, quat = rig.frame(paper_q(4, t * 1e-6))
        return t, ids, pos, quat, np.ones(len(ids), dtype=bool)

    def expect(reason, t, ids, pos, quat, tracked):
        nonlocal calls
        before = snapshot(est)
        counts = est.rejection_counts()
        assert not est.ingest(t, ids, pos, quat, tracked)
        calls += 1
        counts[reason.label] += 1
        assert est.rejection_counts() == counts
        assert_same(snapshot(est), before)

    t, ids, pos, quat, tracked = next_frame()
    tracked[body_index(rig, ids, 2)] = False
    expect(MocapRejection.UNTRACKED_BODY, t, ids, pos, quat, tracked)
    t, ids, pos, quat, tracked = next_frame()
    pos[body_index(rig, ids, 3), 1] = np.nan
    expect(MocapRejection.NON_FINITE, t, ids, pos, quat, tracked)
    t, ids, pos, quat, tracked = next_frame()
    quat[body_index(rig, ids, 0), 2] = np.nan
    expect(MocapRejection.NON_FINITE, t, ids, pos, quat, tracked)
    t, ids, pos, quat, tracked = next_frame()
    quat[body_index(rig, ids, 4)] *= 1.01
    expect(MocapRejection.NON_UNIT_QUATERNION, t, ids, pos, quat, tracked)
    t, ids, pos, quat, tracked = next_frame()
    expect(MocapRejection.TIME_BACKWARDS, est.last_frame_utime - 1, ids, pos, quat, tracked)
    expect(MocapRejection.TIME_BACKWARDS, est.last_frame_utime, ids, pos, quat, tracked)  # duplicate
    t, ids, pos, quat, tracked = next_frame()
    keep = np.arange(len(ids)) != body_index(rig, ids, 1)
    expect(MocapRejection.MISSING_BODY, t, ids[keep], pos[keep], quat[keep], tracked[keep])
    # Several problems: counted once, under the first reason in enum order.
    t, ids, pos, quat, tracked = next_frame()
    quat[body_index(rig, ids, 4)] *= 2.0
    tracked[body_index(rig, ids, 0)] = False
    expect(MocapRejection.UNTRACKED_BODY, est.last_frame_utime, ids, pos, quat, tracked)

    assert est.rejection_counts() == {
        "untracked_body": 2, "non_finite": 2, "non_unit_quaternion": 1, "time_backwards": 2,
        "missing_body": 1, "unknown_body": 0,
    }
    assert est.rejected(MocapRejection.TIME_BACKWARDS) == 2
    assert est.accepted + est.rejected_total == calls

    # Within the tolerance: accepted and normalised, so the angles are exact.
    t, ids, pos, quat, tracked = next_frame()
    quat[body_index(rig, ids, 2)] *= 1.0009
    assert est.ingest(t, ids, pos, quat, tracked)
    np.testing.assert_allclose(est.measured_q, paper_q(4, t * 1e-6), atol=1e-12)


def test_unknown_bodies_are_counted_and_the_frame_accepted(warm):
    rig, est = warm
    t = est.last_frame_utime + PERIOD
    ids, pos, quat = rig.frame(paper_q(4, t * 1e-6))
    ids = np.append(ids, [99, -1])
    pos = np.vstack([pos, [[np.nan, 0, 0], [0, 0, 0]]])
    quat = np.vstack([quat, [[1, 0, 0, 0], [3, 0, 0, 0]]])
    tracked = np.append(np.ones(len(ids) - 2, dtype=bool), [False, True])
    accepted = est.accepted
    assert est.ingest(t, ids, pos, quat, tracked)
    assert est.accepted == accepted + 1
    assert est.rejected(MocapRejection.UNKNOWN_BODY) == 2
    assert est.rejected_total == 0
    np.testing.assert_allclose(est.measured_q, paper_q(4, t * 1e-6), atol=1e-12)


def test_reset_forgets_the_state_and_keeps_the_counters(warm):
    rig, est = warm
    ids, pos, quat = rig.frame(paper_q(4, 0.3))
    assert not est.ingest(0, ids, pos, quat)  # backwards
    est.reset()
    assert not est.initialized
    assert est.rejected(MocapRejection.TIME_BACKWARDS) == 1
    q = np.array([1.0, -1.0, 2.0, 0.0])
    assert rig.ingest(est, q, 5)
    assert est.initialized and est.last_frame_utime == 5
    np.testing.assert_allclose(est.q, q, atol=1e-12)


def test_bad_arguments_name_the_argument():
    est = MocapEstimator(2, [-1, 1, 2])
    ids, pos, quat = np.array([1, 2]), np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1))
    assert est.ingest(1, ids, pos, quat)
    with pytest.raises(ValueError, match="positions"):
        est.ingest(2, ids, np.zeros((2, 2)), quat)
    with pytest.raises(ValueError, match="orientations"):
        est.ingest(2, ids, pos, np.zeros((3, 4)))
    with pytest.raises(ValueError, match="tracked"):
        est.ingest(2, ids, pos, quat, [True])
    with pytest.raises(ValueError, match="ids"):
        est.ingest(2, [1.5, 2.0], pos, quat)
    # An empty frame is a frame with every body missing.
    assert not est.ingest(2, [], np.zeros((0, 3)), np.zeros((0, 4)))
    assert est.rejected(MocapRejection.MISSING_BODY) == 1


def test_bad_config_is_rejected_naming_the_key(tmp_path):
    with pytest.raises(ValueError, match="body_ids"):
        MocapEstimator(3, [-1, 1, 2])
    with pytest.raises(ValueError, match=r"body_ids\[3\]"):
        MocapEstimator(3, [-1, 1, 2, 1])
    with pytest.raises(ValueError, match="measurement_noise"):
        MocapEstimator(2, [-1, 1, 2], measurement_noise=-1e-3)
    with pytest.raises(ValueError, match="process_noise"):
        MocapEstimator(2, [-1, 1, 2], process_noise=-1.0)
    with pytest.raises(ValueError, match="plane"):
        MocapEstimator(2, [-1, 1, 2], plane="xz")

    def load(text, n=2):
        path = tmp_path / "controller.yaml"
        path.write_text("controller:\n  estimator:\n" + text)
        return MocapEstimator.from_config(str(path), n)

    est = load("    body_ids: [-1, 7, 8]\n    plane: yz\n    measurement_noise: 0.004\n")
    assert est.n == 2
    for text, key in [
        ("    body_ids: [-1, 7]\n", "controller.estimator.body_ids"),
        ("    body_ids: [-1, 7, 7]\n", r"controller.estimator.body_ids\[2\]"),
        ("    body_ids: [-1, 7, 8]\n    measurement_noise: -0.1\n", "controller.estimator.measurement_noise"),
        ("    body_ids: [-1, 7, 8]\n    process_noise: -2\n", "controller.estimator.process_noise"),
        ("    body_ids: [-1, 7, 8]\n    plane: xz\n", "controller.estimator.plane"),
        ("    body_ids: [-1, 7, 8]\n    colour: red\n", "controller.estimator.colour"),
    ]:
        with pytest.raises(softarm.ConfigError, match=key):
            load(text)
