"""Sensor emulation of the plant over long offline runs: mocap rate, latency,
noise, dropouts and occlusions, pose conventions; the force sensor; seeds.

The true frame poses come from the bindings' forward kinematics at the true q
(sampled at the capture instants), not from the plant's own emulation code.
"""

import numpy as np
import pytest

import softarm

ARM = {"segments": 3, "lengths": [0.1, 0.12, 0.08], "masses": 0.05, "stiffness": 0.4,
       "damping": 0.03, "actuator_gain": 0.004}
RATE, LATENCY, SIGMA_P, SIGMA_A, DROPOUT, OCCLUSION = 200.0, 0.0073, 1e-3, 5e-3, 0.1, 0.05
SENSOR_RATE, SENSOR_SIGMA, THRESHOLD = 500.0, 0.02, 0.03
IDS = [10, 11, 12, 13]


def config(plane="xy", offset=0.0, noise=True):
    return {
        "robot": ARM,
        "plant": {
            "period": 0.001,
            "seed": 21,
            "mocap": {"rate": RATE, "latency": LATENCY,
                      "position_noise": SIGMA_P if noise else 0.0,
                      "angle_noise": SIGMA_A if noise else 0.0,
                      "dropout": DROPOUT if noise else 0.0, "occlusion": OCCLUSION if noise else 0.0,
                      "body_ids": IDS, "plane": plane, "plane_offset": offset},
            "contact_sensor": {"rate": SENSOR_RATE, "latency": 0.002, "noise": SENSOR_SIGMA,
                               "threshold": THRESHOLD},
        },
    }


# Slow pressure waves so the arm moves through a range of poses.
def commands(duration):
    t = np.arange(0.0, duration, 0.01)
    dp = 20.0 * np.sin(2 * np.pi * 0.3 * t)
    rows = np.column_stack([t, 50 + dp, 50 - dp, 50 - dp, 50 + dp, 50 + 0.5 * dp, 50 - 0.5 * dp])
    return rows


@pytest.fixture(scope="module")
def long_run():
    duration = 60.0
    return duration, softarm.simulate(config(), commands(duration), duration)


def planar_angle(quaternions):
    """Direction of the body's local x axis in the XY plane (the estimator's reading)."""
    w, x, y, z = (quaternions[..., k] for k in range(4))
    return np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def truth_at(sim, times):
    index = np.rint(times / sim.period).astype(int)
    assert np.allclose(sim.time[index], times, atol=1e-12)
    return index


def test_mocap_rate_latency_and_dropouts(long_run):
    duration, sim = long_run
    captured = int(np.floor(duration * RATE + 1e-9)) + 1  # t = 0 included
    # Frames reach the output once published: captured by duration - latency.
    window = int(np.floor((duration - LATENCY) * RATE + 1e-9)) + 1
    ticks = np.rint(sim.mocap_capture_time * RATE)
    np.testing.assert_allclose(sim.mocap_capture_time, ticks / RATE, atol=1e-12)  # on the rate grid
    assert np.all(np.diff(ticks) >= 1) and ticks[-1] < window
    np.testing.assert_allclose(sim.mocap_publish_time - sim.mocap_capture_time, LATENCY, atol=1e-9)
    assert sim.stats["mocap_captured"] == captured
    received = len(sim.mocap_capture_time)
    pending = captured - sim.stats["mocap_dropped"] - received
    assert 0 <= pending <= captured - window
    # Dropped fraction within 4 binomial standard deviations of the setting.
    fraction = 1.0 - received / window
    assert abs(fraction - DROPOUT) < 4 * np.sqrt(DROPOUT * (1 - DROPOUT) / window)
    # Whole frames drop: gaps of more than one period exist, and every body is in every frame.
    assert np.max(np.diff(ticks)) >= 2
    assert list(sim.mocap_body_ids) == IDS
    assert sim.mocap_position.shape == (received, 4, 3)


def test_mocap_occlusions(long_run):
    _, sim = long_run
    tracked = sim.mocap_tracked
    fraction = 1.0 - tracked.mean()
    assert abs(fraction - OCCLUSION) < 4 * np.sqrt(OCCLUSION * (1 - OCCLUSION) / tracked.size)
    assert sim.stats["mocap_occluded"] == int((~tracked).sum())
    # An occluded body carries no pose.
    assert np.all(sim.mocap_position[~tracked] == 0.0)
    np.testing.assert_array_equal(sim.mocap_orientation[~tracked], [[1.0, 0.0, 0.0, 0.0]] * int((~tracked).sum()))


def test_mocap_noise_statistics(long_run):
    _, sim = long_run
    model = softarm.Model(ARM["lengths"], [0.05] * 3, [0.4] * 3, [0.03] * 3)
    index = truth_at(sim, sim.mocap_capture_time)
    frames = np.array([model.forward_kinematics(q) for q in sim.q[index]])  # (M, 4, 3)
    tracked = sim.mocap_tracked
    position_error = sim.mocap_position[..., :2] - frames[..., :2]
    z = sim.mocap_position[..., 2]
    angle_error = wrap(planar_angle(sim.mocap_orientation) - frames[..., 2])
    for values in (position_error[tracked].ravel(), z[tracked].ravel()):
        n = values.size
        assert n > 40000
        assert abs(values.mean()) < 4 * SIGMA_P / np.sqrt(n)
        assert abs(values.std() / SIGMA_P - 1.0) < 4 / np.sqrt(2 * n)
    a = angle_error[tracked]
    assert abs(a.mean()) < 4 * SIGMA_A / np.sqrt(a.size)
    assert abs(a.std() / SIGMA_A - 1.0) < 4 / np.sqrt(2 * a.size)
    # The rotation is about the plane normal only, with a unit quaternion.
    quat = sim.mocap_orientation[tracked]
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-12)
    assert np.all(quat[:, 1:3] == 0.0)
    # The arm really moved: the poses span a range well beyond the noise.
    assert np.ptp(frames[..., 2][:, -1]) > 0.2


def test_contact_sensor_rate_noise_and_flag(long_run):
    duration, sim = long_run
    times = sim.sensor_time
    assert len(times) == int(np.floor((duration - 0.002) * SENSOR_RATE + 1e-9)) + 1
    np.testing.assert_allclose(times, np.arange(len(times)) / SENSOR_RATE, atol=1e-12)
    np.testing.assert_allclose(sim.sensor_publish_time - times, 0.002, atol=1e-9)
    f = sim.sensor_force.ravel()  # no obstacle: pure noise
    assert abs(f.mean()) < 4 * SENSOR_SIGMA / np.sqrt(f.size)
    assert abs(f.std() / SENSOR_SIGMA - 1.0) < 4 / np.sqrt(2 * f.size)
    # |noise| of a 2-D Gaussian is Rayleigh: P(|f| > c) = exp(-c^2 / (2 sigma^2)).
    p = np.exp(-THRESHOLD**2 / (2 * SENSOR_SIGMA**2))
    flagged = sim.sensor_in_contact.mean()
    assert abs(flagged - p) < 4 * np.sqrt(p * (1 - p) / len(times))
    np.testing.assert_array_equal(sim.sensor_in_contact,
                                  np.linalg.norm(sim.sensor_force, axis=1) > THRESHOLD)


@pytest.mark.parametrize("plane,axes", [("xy", (0, 1, 2)), ("yz", (1, 2, 0)), ("zx", (2, 0, 1))])
def test_pose_conventions_of_the_planes(plane, axes):
    sim = softarm.simulate(config(plane, offset=0.25, noise=False), commands(2.0), 2.0)
    model = softarm.Model(ARM["lengths"], [0.05] * 3, [0.4] * 3, [0.03] * 3)
    index = truth_at(sim, sim.mocap_capture_time)
    frames = np.array([model.forward_kinematics(q) for q in sim.q[index]])
    e1, e2, e3 = axes
    np.testing.assert_allclose(sim.mocap_position[..., e1], frames[..., 0], atol=1e-15)
    np.testing.assert_allclose(sim.mocap_position[..., e2], frames[..., 1], atol=1e-15)
    np.testing.assert_allclose(sim.mocap_position[..., e3], 0.25, atol=1e-15)
    # The body's local x axis (first column of R) lies at theta in the plane.
    w, x, y, z = (sim.mocap_orientation[..., k] for k in range(4))
    local_x = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], axis=-1)
    np.testing.assert_allclose(local_x[..., e1], np.cos(frames[..., 2]), atol=1e-12)
    np.testing.assert_allclose(local_x[..., e2], np.sin(frames[..., 2]), atol=1e-12)
    np.testing.assert_allclose(local_x[..., e3], 0.0, atol=1e-12)


def test_same_seed_same_run_other_seed_other_noise():
    rows = commands(3.0)
    a = softarm.simulate(config(), rows, 3.0, seed=5)
    b = softarm.simulate(config(), rows, 3.0, seed=5)
    c = softarm.simulate(config(), rows, 3.0, seed=6)
    for name in ("q", "dq", "pressures", "mocap_capture_time", "mocap_position", "mocap_orientation",
                 "mocap_tracked", "sensor_force"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_array_equal(a.q, c.q)  # the noise never acts on the arm
    assert not np.array_equal(a.sensor_force, c.sensor_force)
    assert len(a.mocap_capture_time) != len(c.mocap_capture_time) or not np.array_equal(
        a.mocap_position, c.mocap_position)
