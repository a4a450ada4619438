"""softarm-mocap (docs/MOCAP.md, SPEC 11): the real bridge process against the real
`mock` backend of libmotioncapture and a recorded lcmlog, the real daemon fed by
the replay, and `softarm mocap-zero`, over real LCM in a private namespace.

References are independent of the bridge's code: rig poses written by hand,
their expected conversion written out (a Y-up rig in mm: (x, y, z) → (x, −z, y)
/ 1000, a rotation about the rig's y a rotation about our z), counts of the
frames the test itself received, and the daemon's own estimator (C++) for q.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, List

import numpy as np
import pytest
import yaml

import softarm
from softarm.mocap.config import MocapConfigError, load_config
from softarm.mocap.transforms import (AXIS_PRESETS, BodyTransform, matrix_to_quaternion, planar_angle,
                                      quaternion_to_matrix, rotation_about)
from softarm.mocap.zero import new_config_text, rewrite_zero_offsets
from softarm.mocap_bridge_status_t import mocap_bridge_status_t
from softarm.mocap_frame_t import mocap_frame_t

from daemon_support import CONTROLLER_CONFIG, Session, counters, mocap_frame
from lcm_netns import LCM_URL, Bus, Processes, netns  # noqa: F401 (fixture)

MOCAP, MOCAP_STATUS = "SOFTARM_MOCAP", "SOFTARM_MOCAP_STATUS"
BRIDGE = [sys.executable, "-m", "softarm.mocap.cli"]


def yaw_quaternion(angle: float, axis: int = 2) -> List[float]:
    q = [math.cos(angle / 2), 0.0, 0.0, 0.0]
    q[1 + axis] = math.sin(angle / 2)
    return q


def mock_bodies(bodies: Dict[str, tuple]) -> str:
    """libmotioncapture's mock option: "name(x,y,z,qw,qx,qy,qz);..." """
    return ";".join(f"{name}({','.join(repr(float(v)) for v in (*p, *q))})"
                    for name, (p, q) in bodies.items())


def write_config(path: Path, **document) -> Path:
    base = {"backend": "mock", "bodies": {"seg1": {"id": 1}}, "startup_timeout": 10.0,
            "report": {"period": 0.5, "gap": 0.5}, "lcm": {"url": LCM_URL}}
    base.update(document)
    path.write_text(json.dumps(base, indent=1) + "\n")  # JSON is YAML
    return path


def angle_of(orientation) -> float:
    return planar_angle(quaternion_to_matrix(orientation), "xy")


# ---- transforms against hand-computed poses -----------------------------------------------------
def transform(**kw) -> BodyTransform:
    args = dict(axes=np.eye(3), scale=1.0, marker_translation=np.zeros(3), marker_rotation=np.eye(3))
    args.update(kw)
    return BodyTransform(**args)


def test_axis_conversion_and_scale_y_up_rig_in_mm():
    t = transform(axes=AXIS_PRESETS["y_up_to_z_up"], scale=0.001)
    # A rotation of 0.3 rad about the rig's up axis (y) is one about our z.
    p, q = t.apply([100.0, 200.0, 300.0], yaw_quaternion(0.3, axis=1))
    np.testing.assert_allclose(p, [0.1, -0.3, 0.2], atol=1e-12)
    np.testing.assert_allclose(q, yaw_quaternion(0.3), atol=1e-12)


def test_marker_to_segment_and_zero_offset():
    beta = 0.2
    t = transform(marker_translation=np.array([0.1, 0.0, 0.0]),
                  marker_rotation=quaternion_to_matrix(yaw_quaternion(beta)))
    p, q = t.apply([1.0, 2.0, 0.0], yaw_quaternion(math.pi / 2))
    np.testing.assert_allclose(p, [1.0, 2.1, 0.0], atol=1e-12)  # the marker's x is our y
    assert angle_of(q) == pytest.approx(math.pi / 2 + beta, abs=1e-12)
    # A zero offset adds exactly δ to the in-plane angle, also for a tilted marker body.
    tilted = quaternion_to_matrix(yaw_quaternion(0.4))
    tilted = tilted @ rotation_about(0, 0.3) @ rotation_about(1, -0.2)
    raw = matrix_to_quaternion(tilted)
    plain = transform().apply([0, 0, 0], raw)[1]
    shifted = transform(zero_offset=-0.25).apply([0, 0, 0], raw)[1]
    assert angle_of(shifted) == pytest.approx(angle_of(plain) - 0.25, abs=1e-12)


def test_non_finite_or_non_unit_rig_pose_is_untracked():
    t = transform()
    assert t.apply([math.nan, 0, 0], [1, 0, 0, 0]) is None
    assert t.apply([0, 0, 0], [0, 0, 0, 0]) is None
    assert t.apply([0, 0, 0], [1, 0, 0, math.inf]) is None


def test_rewrite_zero_offsets_keeps_the_rest_of_the_file():
    text = "backend: mock  # rig\nzero_offsets:\n  a: 0.1\n  b: 0.2\n# about lcm\nlcm: {}\n"
    out = rewrite_zero_offsets(text, {"a": -0.5, "b": 0.25}, "now")
    assert out.splitlines()[0] == "backend: mock  # rig"
    assert out.splitlines()[-2:] == ["# about lcm", "lcm: {}"]
    assert yaml.safe_load(out)["zero_offsets"] == {"a": -0.5, "b": 0.25}
    appended = rewrite_zero_offsets("backend: mock\n", {"a": 1.0}, "now")
    assert yaml.safe_load(appended) == {"backend": "mock", "zero_offsets": {"a": 1.0}}
    # A file not in block style (JSON is YAML) is re-written whole, every key kept.
    flow = new_config_text('{"backend": "mock", "zero_offsets": {"a": 0.1}}', {"a": 2.0}, "now")
    assert yaml.safe_load(flow) == {"backend": "mock", "zero_offsets": {"a": 2.0}}


# ---- config errors name the key, exit 2 ------------------------------------------------------------
@pytest.mark.parametrize("edit, key", [
    ({"backend": "optitrack"}, "hostname"),                                    # no default address
    ({"backend": "phasespace"}, "backend"),
    ({"bodies": {"seg1": {"id": 1}, "seg2": {"id": 1}}}, "bodies.seg2.id"),
    ({"bodies": {"seg1": {"id": -3}}}, "bodies.seg1.id"),
    ({"bodies": {"seg1": {"id": 1, "marker_to_segment": {"rotation": [1, 1, 0, 0]}}}},
     "bodies.seg1.marker_to_segment.rotation"),
    ({"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}, "rotation"),            # a reflection
    ({"rotation": "x_up"}, "rotation"),
    ({"scale": 0}, "scale"),
    ({"zero_offsets": {"seg9": 0.1}}, "zero_offsets.seg9"),
    ({"options": {"hostname": "127.0.0.1"}}, "options.hostname"),
    ({"report": {"period": 1.0, "gapp": 1.0}}, "report.gapp"),
    ({"replay": {"log": "x.lcmlog"}}, "replay"),
    ({"reconnect": {"initial_delay": 2.0, "max_delay": 1.0}}, "reconnect.max_delay"),
])
def test_config_errors_name_the_key(tmp_path, edit, key):
    path = write_config(tmp_path / "mocap.yaml", **edit)
    with pytest.raises(MocapConfigError) as e:
        load_config(path)
    assert f"{path}: {key}: " in str(e.value)


def test_cli_config_error_is_one_line_exit_2(tmp_path):
    path = write_config(tmp_path / "mocap.yaml", backend="vicon")
    done = subprocess.run([*BRIDGE, "--config", str(path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{path}: hostname: is missing" in lines[0], done.stderr
    assert "Traceback" not in done.stderr


def test_shipped_config_loads_and_console_script_is_installed():
    config = load_config(Path(__file__).resolve().parents[2] / "config" / "mocap.yaml")
    assert config.backend == "optitrack" and config.hostname == "127.0.0.1"
    assert [b.id for b in config.bodies] == [1, 2, 3, 4, 5]
    script = Path(sys.executable).parent / "softarm-mocap"
    assert script.is_file(), f"{script}: pip install the package (pyproject [project.scripts])"


# ---- the bridge against the real mock backend ---------------------------------------------------
RIG = {  # a Y-up rig in mm
    "seg1": ((100.0, 50.0, -200.0), yaw_quaternion(0.3, axis=1)),
    "seg2": ((400.0, 50.0, -250.0), yaw_quaternion(-0.5, axis=1)),
    "seg3": ((math.nan, 0.0, 0.0), yaw_quaternion(0.0, axis=1)),   # the rig sends garbage
    "table": ((0.0, 0.0, 0.0), yaw_quaternion(0.0, axis=1)),       # not configured
}


def mock_config(tmp_path: Path, rig=RIG, **edit) -> Path:
    doc = dict(options={"rigid_bodies": mock_bodies(rig), "frequency": 100},
               rotation="y_up_to_z_up", scale=0.001,
               bodies={"seg1": {"id": 1},
                       "seg2": {"id": 2, "marker_to_segment": {"translation": [0.05, 0.0, 0.0]}},
                       "seg3": {"id": 7}})
    doc.update(edit)
    return write_config(tmp_path / "mocap.yaml", **doc)


def test_mock_backend_frames_status_and_sigterm(netns, tmp_path):
    procs = Processes(tmp_path)
    bus = Bus()
    frames = bus.collect(MOCAP, mocap_frame_t, with_time=True)
    statuses = bus.collect(MOCAP_STATUS, mocap_bridge_status_t, with_time=True)
    frames_at_status: List[int] = []
    bus.subscribe(MOCAP_STATUS, lambda _c, _d: frames_at_status.append(len(frames)))
    started_us = time.time_ns() // 1000
    bridge = procs.start("bridge", [*BRIDGE, "--config", str(mock_config(tmp_path))])
    try:
        assert bus.wait_until(lambda: len(statuses) >= 4, 60.0, alive=lambda: bridge.poll() is None), \
            procs.describe()
        # Receipt on this side (realtime), for the stamp check below.
        received_us = [(int((time.time() - (time.monotonic() - t)) * 1e6), f) for t, f in frames]
        procs.signal("bridge", signal.SIGTERM)
        assert procs.wait("bridge", 10.0) == 0, procs.describe()
    finally:
        procs.stop_all()
        bus.close()

    # Every frame: the configured bodies in the config's order, the unconfigured one left out.
    expected_p1 = np.array([0.1, 0.2, 0.05])
    expected_p2 = np.array([0.4, 0.25, 0.05]) + 0.05 * np.array([math.cos(-0.5), math.sin(-0.5), 0.0])
    previous = 0
    for receipt, f in received_us:
        assert [b.id for b in f.bodies] == [1, 2, 7] and f.num_bodies == 3
        b1, b2, b3 = f.bodies
        assert b1.tracked and b2.tracked and not b3.tracked
        np.testing.assert_allclose(b1.position, expected_p1, atol=1e-6)   # float32 in the rig
        np.testing.assert_allclose(b1.orientation, yaw_quaternion(0.3), atol=1e-6)
        np.testing.assert_allclose(b2.position, expected_p2, atol=1e-6)
        assert angle_of(b2.orientation) == pytest.approx(-0.5, abs=1e-6)
        # Stamped on receipt on the host clock: after the bridge started, before we got it,
        # and increasing.
        assert started_us < f.utime <= receipt + 2000 and f.utime > previous
        previous = f.utime

    # The rate report counts exactly the frames on the bus: between two statuses the test
    # received frames[k] - frames[k-1] frames, and frame_rate is that count over the period.
    s = [m for _, m in statuses]
    for k in range(1, len(s)):
        published = s[k].frames - s[k - 1].frames
        assert published == frames_at_status[k] - frames_at_status[k - 1]
        assert s[k].frame_rate * (s[k].utime - s[k - 1].utime) / 1e6 == pytest.approx(published, abs=1e-6)
        assert s[k].max_interval > 0
    last = s[-1]
    assert last.connection == mocap_bridge_status_t.CONNECTION_RUNNING and last.backend == "mock"
    assert list(last.body_names) == ["seg1", "seg2", "seg3"] and list(last.body_ids) == [1, 2, 7]
    assert last.body_age[2] == -1.0 and 0.0 <= last.body_age[0] < 5.0
    assert last.body_untracked[2] == last.frames and last.body_untracked[0] == 0
    out = procs.stdout("bridge")
    assert "Hz" in out and "seg3 never" in out and "stopped after" in out, out


def test_body_never_seen_is_one_error_listing_the_seen_names(netns, tmp_path):
    config = mock_config(tmp_path, startup_timeout=1.0,
                         bodies={"seg1": {"id": 1}, "segment_2": {"id": 2}, "tip": {"id": 3}})
    done = subprocess.run([*BRIDGE, "--config", str(config)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "never seen" in lines[0] and "segment_2, tip" in lines[0], lines[0]
    assert "bodies seen: seg1, seg2, seg3, table" in lines[0], lines[0]


def test_unreachable_server_is_retried_with_capped_back_off(netns, tmp_path):
    """A Qualisys server on 127.0.0.1 that is not there: libmotioncapture's connect fails at
    once, the bridge retries with the back-off doubling up to max_delay, and at
    startup_timeout stops with the error naming what it never saw and why."""
    import re

    config = write_config(tmp_path / "mocap.yaml", backend="qualisys", hostname="127.0.0.1",
                          startup_timeout=3.0, reconnect={"initial_delay": 0.1, "max_delay": 0.4})
    done = subprocess.run([*BRIDGE, "--config", str(config)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    delays = retry_delays(done.stderr)
    assert len(delays) >= 4 and delays[:4] == [0.1, 0.2, 0.4, 0.4] and max(delays) == 0.4, lines
    assert "never seen" in lines[-1] and "seg1" in lines[-1] and "bodies seen: none" in lines[-1]
    assert "Error connecting QTM" in lines[-1], lines[-1]


def retry_delays(stderr: str) -> List[float]:
    import re

    return [float(m.group(1)) for m in re.finditer(r"retrying in ([0-9.]+) s", stderr)]


def test_optitrack_server_lost_and_back_is_reconnected(netns, tmp_path):
    """A Motive server (tests/python/natnet_emulator.py, NatNet over UDP on lo) streams,
    goes silent, comes back: the bridge reads the libmotioncapture optitrack client's
    frames, declares the connection lost after frame_timeout, retries with capped
    back-off (attempts unanswered for connect_timeout), reconnects once the server
    answers, and counts one reconnect."""
    from natnet_emulator import NatNetEmulator

    half = 0.15  # a rotation of 0.3 rad about the rig's up (y): (qx, qy, qz, qw)
    rig = NatNetEmulator([(1, "seg1", (100.0, 50.0, -200.0), (0.0, math.sin(half), 0.0, math.cos(half)))])
    config = write_config(tmp_path / "mocap.yaml", backend="optitrack", hostname="127.0.0.1",
                          rotation="y_up_to_z_up", scale=0.001, frame_timeout=0.3, connect_timeout=0.5,
                          reconnect={"initial_delay": 0.1, "max_delay": 0.4},
                          report={"period": 0.2, "gap": 0.1})
    procs = Processes(tmp_path)
    bus = Bus()
    frames = bus.collect(MOCAP, mocap_frame_t)
    statuses = bus.collect(MOCAP_STATUS, mocap_bridge_status_t)
    bridge = procs.start("bridge", [*BRIDGE, "--config", str(config)])
    alive = lambda: bridge.poll() is None  # noqa: E731
    try:
        assert bus.wait_until(lambda: len(frames) >= 20, 60.0, alive=alive), procs.describe()
        f = frames[-1]
        np.testing.assert_allclose(f.bodies[0].position, [0.1, 0.2, 0.05], atol=1e-6)
        assert f.bodies[0].tracked and angle_of(f.bodies[0].orientation) == pytest.approx(0.3, abs=1e-6)

        rig.silence()
        assert bus.wait_until(lambda: len(retry_delays(procs.stderr("bridge"))) >= 4, 60.0, alive=alive), \
            procs.describe()
        assert statuses[-1].connection == mocap_bridge_status_t.CONNECTION_RECONNECTING
        before = len(frames)
        rig.resume()
        assert bus.wait_until(lambda: len(frames) >= before + 20 and statuses[-1].reconnects == 1
                              and statuses[-1].connection == mocap_bridge_status_t.CONNECTION_RUNNING,
                              60.0, alive=alive), procs.describe()
        procs.signal("bridge", signal.SIGTERM)
        assert procs.wait("bridge", 10.0) == 0, procs.describe()
    finally:
        procs.stop_all()
        bus.close()
        rig.close()
    delays = retry_delays(procs.stderr("bridge"))
    assert delays[:3] == [0.1, 0.2, 0.4] and max(delays) == 0.4, delays
    assert "no frame for 0.3 s" in procs.stderr("bridge")
    assert "connect_timeout" in procs.stderr("bridge")
    assert "reconnected" in procs.stdout("bridge")
    assert statuses[-1].gaps >= 1 and statuses[-1].last_error


# ---- replay: the real daemon fed by a recorded log, no plant ----------------------------------------
Q_A = [0.10, -0.05, 0.20, 0.00, -0.15]
Q_B = [-0.20, 0.10, 0.05, 0.15, 0.10]


def test_replay_drives_the_daemon_restamped(netns, tmp_path):
    import lcm

    # A recording from long ago: 0.8 s of posture A then 0.8 s of B at 250 Hz; one frame of A
    # has body 3 missing.
    log_path = tmp_path / "recorded.lcmlog"
    log = lcm.EventLog(str(log_path), "w", overwrite=True)
    t0 = 1_000_000_000_000  # µs: 2001
    recorded = []
    for k in range(400):
        f = mocap_frame(t0 + 4000 * k, Q_A if k < 200 else Q_B)
        if k == 100:
            f.bodies = [b for b in f.bodies if b.id != 3]
            f.num_bodies = len(f.bodies)
        recorded.append(f)
        log.write_event(f.utime, MOCAP, f.encode())
    log.close()
    config = write_config(tmp_path / "mocap.yaml", backend="replay",
                          replay={"log": str(log_path)},
                          bodies={f"segment{i}": {"id": i} for i in range(1, 6)})

    session = Session(tmp_path)
    try:
        frames = session.bus.collect(MOCAP, mocap_frame_t)
        session.start_daemon(CONTROLLER_CONFIG, clock_mode="wall")
        session.wait(lambda: bool(session.statuses), 30.0, "a first daemon status")
        start_us = time.time_ns() // 1000
        statuses_before = len(session.statuses)
        bridge = session.procs.start("bridge", [*BRIDGE, "--config", str(config)])
        # It exits at the end of the log; the bus is read meanwhile (the daemon's 1 kHz
        # valve commands would overflow the socket otherwise).
        session.wait(lambda: bridge.poll() is not None, 60.0, "the end of the replay")
        assert bridge.returncode == 0, session.procs.describe()
        end_us = time.time_ns() // 1000
        session.bus.handle(0.3)
        during = session.statuses[statuses_before:]
    finally:
        session.close()

    # Every recorded frame once, re-stamped on this host's clock at the recorded spacing
    # (never faster: the schedule is absolute from the first frame).
    assert len(frames) == 400, session.procs.describe()
    stamps = np.array([f.utime for f in frames])
    assert np.all(np.diff(stamps) > 0) and start_us < stamps[0] and stamps[-1] <= end_us
    # Never faster: one schedule start T0 (after the bridge was started) with frame k at
    # T0 + 4000 k µs or later. Not "stamps[-1] - stamps[0] >= 399 * 4000": on a loaded
    # machine the first frame itself can go out late, and the absolute schedule then
    # makes up that lateness on the later ones.
    assert np.min(stamps - 4000 * np.arange(400)) >= start_us
    assert abs(np.median(np.diff(stamps)) - 4000) <= 40, np.median(np.diff(stamps))
    missing = frames[100]
    assert [b.id for b in missing.bodies] == [1, 2, 3, 4, 5] and not missing.bodies[2].tracked
    assert all(b.tracked for f in frames[101:] for b in f.bodies)

    # The daemon took the re-stamped frames (the recorded stamps would be too old) and its
    # estimate tracked posture A, then B.
    mocap = [next(c for c in s.channels if c.name == "mocap") for s in during]
    assert mocap[-1].accepted - mocap[0].accepted > 100, counters(during[-1])
    near = lambda s, q: np.max(np.abs(np.asarray(s.q) - q)) < 2e-3  # noqa: E731
    first_a = next(i for i, s in enumerate(during) if near(s, Q_A))
    assert any(near(s, Q_B) for s in during[first_a:]), [list(s.q) for s in during[-3:]]


# ---- mocap-zero: a straight arm with known marker offsets reads q = 0 after zeroing ---------------
MARKER_ERROR = [0.05, -0.03, 0.02, 0.04, -0.06]  # [rad], how badly each marker is mounted
STRAIGHT = 0.2  # the straight arm's direction in the plane [rad]


def estimated_q(frames) -> np.ndarray:
    """q by the daemon's estimator (C++ core) from the bridge's frames: base untracked at
    angle STRAIGHT, bodies 1..5 = frames 1..5."""
    est = softarm.MocapEstimator(5, [-1, 1, 2, 3, 4, 5], base_pose=(0.0, 0.0, STRAIGHT))
    for f in frames:
        assert est.ingest(f.utime, np.array([b.id for b in f.bodies]),
                          np.array([b.position for b in f.bodies]),
                          np.array([b.orientation for b in f.bodies]))
    return np.asarray(est.measured_q)


def test_mocap_zero_makes_a_straight_arm_read_zero(netns, tmp_path):
    rig = {f"seg{i}": ((0.1 * i * math.cos(STRAIGHT), 0.1 * i * math.sin(STRAIGHT), 0.0),
                       yaw_quaternion(STRAIGHT + MARKER_ERROR[i - 1]))
           for i in range(1, 6)}
    config = write_config(tmp_path / "mocap.yaml",
                          options={"rigid_bodies": mock_bodies(rig), "frequency": 100},
                          bodies={f"seg{i}": {"id": i} for i in range(1, 6)},
                          reference_angle=STRAIGHT, zero_offsets={"seg2": 0.01})
    # As a lab writes it: block style with comments (which mocap-zero keeps).
    original = "# the lab's bridge\n" + yaml.safe_dump(yaml.safe_load(config.read_text()), sort_keys=False)
    config.write_text(original)

    def bridge_frames(count: int):
        procs = Processes(tmp_path)
        bus = Bus()
        frames = bus.collect(MOCAP, mocap_frame_t)
        statuses = bus.collect(MOCAP_STATUS, mocap_bridge_status_t)
        proc = procs.start("bridge", [*BRIDGE, "--config", str(config)])
        try:
            assert bus.wait_until(lambda: len(frames) >= count and statuses, 60.0,
                                  alive=lambda: proc.poll() is None), procs.describe()
            return list(frames), procs, bus
        except BaseException:
            procs.stop_all()
            bus.close()
            raise

    frames, procs, bus = bridge_frames(10)
    try:
        # Before: q reads the marker errors' differences (seg2 already carries 0.01).
        error = np.array(MARKER_ERROR) + np.array([0, 0.01, 0, 0, 0])
        np.testing.assert_allclose(estimated_q(frames[-3:]), np.diff(np.r_[0.0, error]), atol=1e-5)
        done = subprocess.run([sys.executable, "-m", "softarm.cli", "mocap-zero", "--config", str(config),
                               "--duration", "0.5", "--lcm-url", LCM_URL],
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr + procs.describe()
    finally:
        procs.stop_all()
        bus.close()
    written = load_config(config).zero_offsets
    np.testing.assert_allclose([written[f"seg{i}"] for i in range(1, 6)], -np.array(MARKER_ERROR), atol=1e-6)
    for name in written:
        assert name in done.stdout
    backups = list(tmp_path.glob("mocap.yaml.*.bak"))
    assert len(backups) == 1 and backups[0].read_text() == original
    # The rest of the file is as it was.
    strip = lambda text: {k: v for k, v in yaml.safe_load(text).items() if k != "zero_offsets"}  # noqa: E731
    assert strip(config.read_text()) == strip(original)
    assert config.read_text().startswith("# the lab's bridge\n")

    # After: the restarted bridge's frames read q = 0.
    frames, procs, bus = bridge_frames(10)
    procs.stop_all()
    bus.close()
    np.testing.assert_allclose(estimated_q(frames[-3:]), np.zeros(5), atol=1e-5)


def test_mocap_zero_without_a_bridge_exits_1(netns, tmp_path):
    config = mock_config(tmp_path, report={"period": 0.2, "gap": 0.5})
    done = subprocess.run([sys.executable, "-m", "softarm.cli", "mocap-zero", "--config", str(config),
                           "--lcm-url", LCM_URL], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and "is the bridge running?" in done.stderr, done.stderr
