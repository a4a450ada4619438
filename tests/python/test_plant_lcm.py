"""softarm-plant on real LCM, inside a private network namespace.

Each scenario runs `unshare -n sh -c '...'` (loopback up, multicast routed to
it), so nothing reaches or hears other LCM traffic. A scripted controller
written here in Python (PyPI `lcm` runtime, the generated softarm types)
answers the lockstep clock; Debian's `lcm-logger` records the channels. The
tests skip only when `unshare -n` is not permitted.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import lcm
import numpy as np
import pytest

from softarm.lcmtypes import (JAR, contact_sensor_t, mocap_frame_t, plant_state_t, sim_clock_t,
                              valve_command_t)

# A 4 MiB receive buffer (the host's rmem_max): on a loaded machine the
# default ~200 KiB overflows and a listener silently drops datagrams.
URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
N = 3


@pytest.fixture(scope="module")
def plant_binary(repo_root):
    path = Path(os.environ.get("SOFTARM_PLANT_BIN", repo_root / "build" / "softarm-plant"))
    if not path.exists():
        pytest.fail(f"{path} not found: build the C++ tree (scripts/setup.sh) or set SOFTARM_PLANT_BIN")
    return path


@pytest.fixture(scope="module")
def netns():
    probe = subprocess.run(["unshare", "-n", "sh", "-c",
                            "ip link set lo up && ip route add 224.0.0.0/4 dev lo"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"unshare -n is not permitted here: {probe.stderr.strip()}")


def write_config(path, **plant_overrides):
    plant = {
        "period": 0.001,
        "seed": 1,
        "integrator": {"rtol": 1e-6, "atol": 1e-6},
        "friction": {"viscous": 0.02, "coulomb": 0.005},
        "mocap": {"rate": 250.0, "latency": 0.004, "dropout": 0.05, "occlusion": 0.0},
        "contact_sensor": {"rate": 1000.0, "noise": 0.01},
        "sim": {"reply_timeout": 1.0, "startup_timeout": 10.0},
    }
    plant.update(plant_overrides)
    config = {
        "robot": {"segments": N, "lengths": 0.1, "masses": 0.055, "stiffness": 0.48,
                  "damping": 0.039, "actuator_gain": 0.0036},
        # A wall the bending arm reaches, so the contact channel carries forces.
        "surfaces": [{"name": "wall", "type": "line", "a": [1.0, 0.08], "b": [-1.0, 0.08]}],
        "plant": plant,
    }
    path.write_text(json.dumps(config))  # JSON is YAML
    return path


# The scripted controller: a proportional law on the curvatures measured from
# the mocap frames (so the loop is closed through the plant's noisy sensors),
# one valve command per SOFTARM_SIM_CLOCK with its seq; a repeated seq gets the
# same command again. Options: stop answering from seq `stop_after`, send a
# wrong number of chambers, or (wall) publish at its own 500 Hz.
CONTROLLER = textwrap.dedent(r"""
    import json, math, select, signal, sys, time
    import lcm
    from softarm.lcmtypes import (contact_sensor_t, mocap_frame_t, plant_state_t, sim_clock_t,
                                  valve_command_t)

    url, out_path, ready_path, n, chambers, stop_after, mode = sys.argv[1:8]
    n, chambers, stop_after = int(n), int(chambers), int(stop_after)
    lc = lcm.LCM(url)
    counts = {}
    q = [0.0] * n
    replies = {}
    stop = [False]
    signal.signal(signal.SIGINT, lambda *a: stop.__setitem__(0, True))
    signal.signal(signal.SIGTERM, lambda *a: stop.__setitem__(0, True))

    def angle(o):
        w, x, y, z = o
        return math.atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))

    def count(channel):
        counts[channel] = counts.get(channel, 0) + 1

    def on_mocap(channel, data):
        count(channel)
        frame = mocap_frame_t.decode(data)
        bodies = {b.id: b for b in frame.bodies}
        if all(i in bodies and bodies[i].tracked for i in range(1, n + 1)):
            theta = [0.0] + [angle(bodies[i].orientation) for i in range(1, n + 1)]
            for i in range(n):
                q[i] = theta[i + 1] - theta[i]

    def command(seq, utime):
        msg = valve_command_t()
        msg.utime, msg.seq, msg.mode = utime, seq, valve_command_t.MODE_CONTROL
        msg.num_chambers = chambers
        p = []
        for i in range(chambers // 2):
            dp = max(-45.0, min(45.0, 150.0 * (0.35 - q[i % n])))
            p += [50.0 + dp, 50.0 - dp]
        msg.pressures = p
        return msg.encode()

    def on_clock(channel, data):
        count(channel)
        clock = sim_clock_t.decode(data)
        if 0 <= stop_after <= clock.seq:
            return
        if clock.seq not in replies:
            replies[clock.seq] = command(clock.seq, clock.utime)
        lc.publish("SOFTARM_VALVE_CMD", replies[clock.seq])

    lc.subscribe("SOFTARM_MOCAP", on_mocap)
    lc.subscribe("SOFTARM_SIM_CLOCK", on_clock)
    lc.subscribe("SOFTARM_PLANT_STATE", lambda c, d: (count(c), plant_state_t.decode(d)))
    lc.subscribe("SOFTARM_CONTACT", lambda c, d: (count(c), contact_sensor_t.decode(d)))
    open(ready_path, "w").close()
    seq, next_send = 0, time.monotonic()
    while not stop[0]:
        # select() resumes after a signal (PEP 475); lcm's own wait would fail on EINTR.
        readable, _, _ = select.select([lc.fileno()], [], [], 0.001 if mode == "wall" else 0.02)
        if readable:
            lc.handle()
        if mode == "wall" and time.monotonic() >= next_send:
            lc.publish("SOFTARM_VALVE_CMD", command(seq, int(time.time() * 1e6)))
            seq, next_send = seq + 1, next_send + 0.002
    json.dump(counts, open(out_path, "w"))
""")


def run_scenario(tmp, plant_args, controller=None, timeout=60, recorder=None, ack=True, recorder_args=""):
    """Logger, optional controller, then the plant, in one private namespace.
    recorder: the softarm-recorder binary instead of Debian's lcm-logger; with
    ack, in the lockstep (give the plant --recorder). lcm-logger 1.3.1 drops
    what it lags behind on (seen here: 8 of 501 plant states of a 0.5 s wall
    run on a loaded machine); softarm-recorder keeps a deep subscription queue
    and, in the lockstep, cannot lag.

    Returns (plant return code, plant stderr, wall seconds the plant ran)."""
    tmp.mkdir(parents=True, exist_ok=True)
    (tmp / "controller.py").write_text(CONTROLLER)
    plant_cmd = " ".join(str(a) for a in plant_args)
    ctl = ""
    if controller is not None:
        chambers, stop_after, mode = controller
        ctl = (f"{sys.executable} {tmp}/controller.py '{URL}' {tmp}/controller.json {tmp}/ready "
               f"{N} {chambers} {stop_after} {mode} 2>{tmp}/controller.err & CTL=$!\n"
               f"for i in $(seq 200); do [ -f {tmp}/ready ] && break; sleep 0.05; done\n")
    logger = (f"$RT {recorder} {'--ack' if ack else ''} {recorder_args} --lcm-url='{URL}' "
              f"--output {tmp}/logger.lcmlog"
              if recorder is not None else f"$RT lcm-logger -q --lcm-url='{URL}' {tmp}/logger.lcmlog")
    script = textwrap.dedent(f"""\
        ip link set lo up && ip route add 224.0.0.0/4 dev lo || exit 90
        # lcm-logger keeps a short per-subscription queue and drops when it
        # lags the as-fast-as-possible lockstep; real-time priority keeps it
        # ahead on a loaded machine (root here; plain priority otherwise).
        RT=""; chrt -f 20 true 2>/dev/null && RT="chrt -f 20"
        {logger} >{tmp}/logger.out 2>&1 & LOGGER=$!
        for i in $(seq 200); do [ -f {tmp}/logger.lcmlog ] && break; sleep 0.05; done
        sleep 0.3
        {ctl}
        start=$(date +%s.%N)
        {plant_cmd} 2>{tmp}/plant.err
        echo $? >{tmp}/plant.rc
        end=$(date +%s.%N)
        echo "$start $end" >{tmp}/plant.time
        # Let the logger drain what it has queued: stop only once its file
        # has not grown for 0.3 s (at most 10 s; a loaded machine lags).
        last=-1; for i in $(seq 100); do
          size=$(stat -c %s {tmp}/logger.lcmlog); [ "$size" = "$last" ] && break
          last=$size; sleep 0.3; done
        [ -n "$CTL" ] && kill -INT $CTL && wait $CTL
        kill -INT $LOGGER; wait $LOGGER
        exit 0
        """)
    done = subprocess.run(["unshare", "-n", "sh", "-c", script], capture_output=True, text=True,
                          timeout=timeout)
    assert done.returncode == 0, done.stderr
    start, end = map(float, (tmp / "plant.time").read_text().split())
    return int((tmp / "plant.rc").read_text()), (tmp / "plant.err").read_text(), end - start


def read_log(path):
    """Events of a log, without LCM's own LCM_SELF_TEST messages (udpm start-up) and
    the recorder's acknowledgements."""
    return [(e.channel, e.data, e.timestamp) for e in lcm.EventLog(str(path), "r")
            if e.channel not in ("LCM_SELF_TEST", "SOFTARM_RECORDER_ACK")]


def lockstep(tmp, plant_binary, seed, duration=0.5):
    """A lockstep run with softarm-recorder in it: its log of the bus is complete
    (lcm-logger, outside the lockstep, drops what it lags behind on)."""
    tmp.mkdir(parents=True, exist_ok=True)
    config = write_config(tmp / "plant.yaml")
    recorder = plant_binary.parent / "softarm-recorder"
    rc, err, _ = run_scenario(tmp, [plant_binary, "--config", config, "--clock", "sim",
                                    "--lcm-url", f"'{URL}'", "--duration", duration, "--seed", seed,
                                    "--log", tmp / "plant.lcmlog", "--csv", tmp / "plant.csv", "--recorder"],
                              controller=(2 * N, -1, "sim"), recorder=recorder)
    assert rc == 0, err
    return tmp


def test_lockstep_protocol_over_real_lcm(tmp_path, plant_binary, netns):
    run = lockstep(tmp_path / "a", plant_binary, seed=7)
    ticks = 500
    log = read_log(run / "logger.lcmlog")
    by_channel = {}
    for channel, data, _ in log:
        by_channel.setdefault(channel, []).append(data)
    clocks = [sim_clock_t.decode(d) for d in by_channel["SOFTARM_SIM_CLOCK"]]
    commands = [valve_command_t.decode(d) for d in by_channel["SOFTARM_VALVE_CMD"]]
    states = [plant_state_t.decode(d) for d in by_channel["SOFTARM_PLANT_STATE"]]
    frames = [mocap_frame_t.decode(d) for d in by_channel["SOFTARM_MOCAP"]]
    contacts = [contact_sensor_t.decode(d) for d in by_channel["SOFTARM_CONTACT"]]
    # One clock per period (seq 0 may have been re-sent before the first reply).
    assert sorted(set(c.seq for c in clocks)) == list(range(ticks))
    assert all(c.utime == c.seq * 1000 for c in clocks)
    assert sorted(set(c.seq for c in commands)) == list(range(ticks))
    assert [s.seq for s in states] == list(range(ticks + 1))
    assert [s.utime for s in states] == [1000 * k for k in range(ticks + 1)]
    assert all(s.num_segments == N and len(s.pressures) == 2 * N for s in states)
    # Mocap: 250 Hz capture times (utime), about 5 % dropped, 3D poses of bodies 1..n.
    assert all(f.utime % 4000 == 0 for f in frames)
    assert 0.85 * 125 < len(frames) <= 126
    assert all([b.id for b in f.bodies] == [1, 2, 3] for f in frames)
    assert len(contacts) == ticks + 1  # 1 kHz, no latency: t = 0 .. 0.5 s
    # The loop was closed through the plant: the arm bent and touched the wall.
    assert states[-1].q[0] > 0.1
    assert any(s.in_contact for s in states) and any(c.in_contact for c in contacts)
    # Order: the sensor data due at t_k precede SIM_CLOCK k (one sender, one
    # socket: the recorder hears them in that order). The answer follows the
    # clock in the plant's own log (it logs each command it applies); on the bus
    # two senders' messages may interleave either way at a receiver.
    position = {}
    for i, (channel, data, _) in enumerate(log):
        if channel == "SOFTARM_SIM_CLOCK":
            position.setdefault(("clock", sim_clock_t.decode(data).seq), i)
        elif channel == "SOFTARM_PLANT_STATE":
            position[("state", plant_state_t.decode(data).seq)] = i
    for k in range(ticks):
        assert position[("state", k)] < position[("clock", k)]
    own_order = {}
    for i, (channel, data, _) in enumerate(read_log(run / "plant.lcmlog")):
        if channel == "SOFTARM_SIM_CLOCK":
            own_order.setdefault(("clock", sim_clock_t.decode(data).seq), i)
        elif channel == "SOFTARM_VALVE_CMD":
            own_order.setdefault(("cmd", valve_command_t.decode(data).seq), i)
    for k in range(ticks):
        assert own_order[("clock", k)] < own_order[("cmd", k)]
    # What the logger recorded is what the plant logged itself, byte for byte.
    own = dedupe_clocks([(c, d) for c, d, _ in read_log(run / "plant.lcmlog")])
    heard = dedupe_clocks([(c, d) for c, d, _ in log])
    assert per_channel(own) == per_channel(heard)
    # The controller decoded every message the plant published.
    counts = json.loads((run / "controller.json").read_text())
    assert counts["SOFTARM_PLANT_STATE"] == ticks + 1
    assert counts["SOFTARM_MOCAP"] == len(frames)
    assert counts["SOFTARM_CONTACT"] == len(contacts)


def dedupe_clocks(events):
    """Drops re-sent copies of a SIM_CLOCK (sent only while no reply had come) and
    the scripted controller's repeated answers to them."""
    out, seen = [], set()
    for channel, data in events:
        if channel in ("SOFTARM_SIM_CLOCK", "SOFTARM_VALVE_CMD"):
            key = (channel, (sim_clock_t if channel == "SOFTARM_SIM_CLOCK" else valve_command_t).decode(data).seq)
            if key in seen:
                continue
            seen.add(key)
        out.append((channel, data))
    return out


def per_channel(events):
    """Each channel's payloads in order (what one sender sent is in order at a
    receiver; how two senders interleave is not determined)."""
    out = {}
    for channel, data in events:
        out.setdefault(channel, []).append(data)
    return out


def test_a_recorder_window_paces_the_lockstep_and_keeps_the_log_complete(tmp_path, plant_binary, netns):
    """--recorder-window W: clock k goes out only once the recorder acknowledged
    clock k - W (it acks every 4th, re-sent ones and the last): the bus log is
    still complete, and the acks are a fraction of the clocks."""
    tmp = tmp_path / "w"
    tmp.mkdir()
    config = write_config(tmp / "plant.yaml")
    window, every, ticks = 8, 4, 500
    rc, err, _ = run_scenario(tmp, [plant_binary, "--config", config, "--clock", "sim", "--lcm-url", f"'{URL}'",
                                    "--duration", 0.5, "--seed", 7, "--log", tmp / "plant.lcmlog", "--recorder",
                                    "--recorder-window", window],
                              controller=(2 * N, -1, "sim"), recorder=plant_binary.parent / "softarm-recorder",
                              recorder_args=f"--ack-every {every}")
    assert rc == 0, err
    log = [(e.channel, e.data) for e in lcm.EventLog(str(tmp / "logger.lcmlog"), "r")]
    own = dedupe_clocks([(c, d) for c, d, _ in read_log(tmp / "plant.lcmlog")])
    heard = dedupe_clocks([(c, d) for c, d in log if c not in ("LCM_SELF_TEST", "SOFTARM_RECORDER_ACK")])
    assert per_channel(own) == per_channel(heard)
    assert sorted({sim_clock_t.decode(d).seq for c, d in heard if c == "SOFTARM_SIM_CLOCK"}) == list(range(ticks))
    # The recorder hears its own acks where it sent them: before every clock k
    # there is an ack of k - W or later (the plant waited for it).
    from softarm.recorder_ack_t import recorder_ack_t

    acked, acks, sent = -1, set(), set()
    for channel, data in log:
        if channel == "SOFTARM_RECORDER_ACK":
            seq = recorder_ack_t.decode(data).seq
            acks.add(seq)
            acked = max(acked, seq)
        elif channel == "SOFTARM_SIM_CLOCK":
            k = sim_clock_t.decode(data).seq
            if k not in sent:  # a re-send goes out while the answer (maybe the ack) is missing
                sent.add(k)
                assert acked >= k - window, (k, acked)
    assert acked == ticks - 1  # the last clock too: the plant ends once it is recorded
    # Every 4th clock is acknowledged; others only when the bus went quiet for
    # 1 ms after them (this scripted controller is slow) or were re-sent.
    assert set(range(0, ticks, every)) <= acks


def test_a_windowed_plant_without_a_recorder_says_so(tmp_path, plant_binary, netns):
    config = write_config(tmp_path / "plant.yaml", sim={"reply_timeout": 0.3, "startup_timeout": 0.5})
    rc, err, seconds = run_scenario(tmp_path / "r", [plant_binary, "--config", config, "--clock", "sim",
                                                     "--lcm-url", f"'{URL}'", "--recorder", "--recorder-window", 8],
                                    controller=(2 * N, -1, "sim"))
    assert rc == 3
    # Ticks 0..7 need no ack yet; tick 8 needs the ack of clock 0, which never comes.
    assert "no SOFTARM_RECORDER_ACK for seq 0 within 0.3 s" in err and "softarm-recorder" in err
    assert seconds < 3.0


def test_lockstep_runs_are_bit_identical(tmp_path, plant_binary, netns):
    a = lockstep(tmp_path / "a", plant_binary, seed=7)
    b = lockstep(tmp_path / "b", plant_binary, seed=7)
    c = lockstep(tmp_path / "c", plant_binary, seed=8)
    assert (a / "plant.csv").read_bytes() == (b / "plant.csv").read_bytes()
    assert (a / "plant.lcmlog").read_bytes() == (b / "plant.lcmlog").read_bytes()
    heard_a = dedupe_clocks([(ch, d) for ch, d, _ in read_log(a / "logger.lcmlog")])
    heard_b = dedupe_clocks([(ch, d) for ch, d, _ in read_log(b / "logger.lcmlog")])
    assert per_channel(heard_a) == per_channel(heard_b)
    # Another seed: other sensor noise, hence (closed loop) another trajectory.
    assert (a / "plant.csv").read_bytes() != (c / "plant.csv").read_bytes()


def test_missing_reply_is_a_clear_error_not_a_hang(tmp_path, plant_binary, netns):
    config = write_config(tmp_path / "plant.yaml", sim={"reply_timeout": 0.3, "startup_timeout": 0.5})
    args = [plant_binary, "--config", config, "--clock", "sim", "--lcm-url", f"'{URL}'"]
    # Nobody answers at all.
    rc, err, seconds = run_scenario(tmp_path / "none", args)
    assert rc == 3
    assert "no SOFTARM_VALVE_CMD with seq 0 within 0.5 s" in err and "--clock sim" in err
    assert seconds < 3.0
    # The controller stops answering at seq 40.
    rc, err, seconds = run_scenario(tmp_path / "late", args, controller=(2 * N, 40, "sim"))
    assert rc == 3
    assert "no SOFTARM_VALVE_CMD with seq 40 within 0.3 s" in err
    assert seconds < 3.0


def test_segment_count_mismatch_is_a_clear_error(tmp_path, plant_binary, netns):
    config = write_config(tmp_path / "plant.yaml")
    # At start-up, against the controller's segment count.
    done = subprocess.run([str(plant_binary), "--config", str(config), "--clock", "sim",
                           "--expect-segments", "4"], capture_output=True, text=True, timeout=10)
    assert done.returncode == 2
    assert "robot.segments: is 3 but the controller's config has 4 segments" in done.stderr
    assert done.stderr.count("\n") == 1
    # At run time, from a controller configured for 2 segments (4 chambers).
    rc, err, _ = run_scenario(tmp_path / "run", [plant_binary, "--config", config, "--clock", "sim",
                                                 "--lcm-url", f"'{URL}'"],
                              controller=(2 * (N - 1), -1, "sim"))
    assert rc == 2
    assert "carries 4 chambers but the plant has 3 segments (6 chambers)" in err
    assert "disagree on the number of segments" in err


def test_config_errors_name_the_key_and_exit_2(tmp_path, plant_binary):
    bad = json.loads(write_config(tmp_path / "ok.yaml").read_text())
    bad["plant"]["mocap"]["dropout"] = 1.5
    (tmp_path / "bad.yaml").write_text(json.dumps(bad))
    done = subprocess.run([str(plant_binary), "--config", str(tmp_path / "bad.yaml"), "--clock",
                           "sim"], capture_output=True, text=True, timeout=10)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1
    assert "plant.mocap.dropout: must be in [0, 1], got 1.5" in done.stderr
    done = subprocess.run([str(plant_binary), "--config", str(tmp_path / "ok.yaml"), "--clock",
                           "offline", "--csv", str(tmp_path / "x.csv")], capture_output=True, text=True)
    assert done.returncode == 2 and "--pressures" in done.stderr


def test_wall_clock_and_sigterm(tmp_path, plant_binary, netns):
    config = write_config(tmp_path / "plant.yaml")
    begin = time.time()
    rc, err, seconds = run_scenario(
        tmp_path / "wall",
        [plant_binary, "--config", config, "--clock", "wall", "--lcm-url", f"'{URL}'",
         "--duration", 0.5, "--csv", tmp_path / "wall.csv"],
        controller=(2 * N, -1, "wall"), recorder=plant_binary.parent / "softarm-recorder", ack=False)
    assert rc == 0, err
    assert 0.45 < seconds < 2.0  # it ran in real time
    states = [plant_state_t.decode(d) for c, d, _ in read_log(tmp_path / "wall" / "logger.lcmlog")
              if c == "SOFTARM_PLANT_STATE"]
    assert len(states) == 501
    assert abs(states[0].utime / 1e6 - begin) < 30.0  # the wall clock, µs since the epoch
    assert all(b.utime - a.utime == 1000 for a, b in zip(states, states[1:]))
    table = np.loadtxt(tmp_path / "wall.csv", delimiter=",", skiprows=1)
    commands = table[:, -2 * N:]
    assert np.any(commands != 50.0)  # the controller's commands were applied

    # SIGTERM: a clean stop, exit 0, the CSV complete up to the stop.
    script = textwrap.dedent(f"""\
        ip link set lo up && ip route add 224.0.0.0/4 dev lo || exit 90
        {plant_binary} --config {config} --clock wall --lcm-url '{URL}' --csv {tmp_path}/term.csv \
            2>{tmp_path}/term.err &
        PLANT=$!
        sleep 0.5
        kill -TERM $PLANT
        start=$(date +%s.%N); wait $PLANT; echo $? >{tmp_path}/term.rc; end=$(date +%s.%N)
        echo "$start $end" >{tmp_path}/term.time
        """)
    subprocess.run(["unshare", "-n", "sh", "-c", script], check=True, timeout=30)
    assert (tmp_path / "term.rc").read_text().strip() == "0"
    start, end = map(float, (tmp_path / "term.time").read_text().split())
    assert end - start < 1.0
    rows = (tmp_path / "term.csv").read_text().splitlines()
    assert len(rows) > 100 and rows[-1].count(",") == rows[0].count(",")


def test_offline_log_is_read_by_python_and_java(tmp_path, plant_binary):
    config = write_config(tmp_path / "plant.yaml")
    t = np.arange(0.0, 1.0, 0.001)
    dp = 30.0 * np.sin(2 * np.pi * t)
    rows = np.column_stack([t] + [50 + dp, 50 - dp] * N)
    np.savetxt(tmp_path / "p.csv", rows, delimiter=",", header="time," + ",".join(
        f"p{i}{c}" for i in range(1, N + 1) for c in "ab"))
    done = subprocess.run([str(plant_binary), "--config", str(config), "--clock", "offline",
                           "--pressures", str(tmp_path / "p.csv"), "--log", str(tmp_path / "o.lcmlog"),
                           "--csv", str(tmp_path / "o.csv")], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    log = read_log(tmp_path / "o.lcmlog")
    stamps = [ts for _, _, ts in log]
    assert stamps == sorted(stamps)  # written in publish-time order
    channels = {c for c, _, _ in log}
    assert channels == {"SOFTARM_MOCAP", "SOFTARM_CONTACT", "SOFTARM_PLANT_STATE", "SOFTARM_VALVE_CMD"}
    states = [plant_state_t.decode(d) for c, d, _ in log if c == "SOFTARM_PLANT_STATE"]
    table = np.loadtxt(tmp_path / "o.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(np.array([s.q for s in states]), table[:, 1:1 + N])
    assert [valve_command_t.decode(d).seq for c, d, _ in log if c == "SOFTARM_VALVE_CMD"] == list(range(1000))

    # lcm-spy's side: the Java types in the jar decode the same log.
    javac, java = shutil.which("javac"), shutil.which("java")
    assert javac and java and JAR.exists(), "the JDK and the types jar are part of the build"
    (tmp_path / "ReadLog.java").write_text(textwrap.dedent("""\
        import lcm.logging.Log;
        public class ReadLog {
          public static void main(String[] args) throws Exception {
            Log log = new Log(args[0], "r");
            int frames = 0, states = 0;
            double lastQ = 0;
            try {
              while (true) {
                Log.Event e = log.readNext();
                if (e.channel.equals("SOFTARM_MOCAP")) { new softarm.mocap_frame_t(e.data); frames++; }
                if (e.channel.equals("SOFTARM_PLANT_STATE")) {
                  softarm.plant_state_t s = new softarm.plant_state_t(e.data);
                  lastQ = s.q[0];
                  states++;
                }
              }
            } catch (java.io.EOFException end) { }
            System.out.println(frames + " " + states + " " + lastQ);
          }
        }
        """))
    classpath = f"/usr/share/java/lcm.jar:{JAR}"
    subprocess.run([javac, "-cp", classpath, "-d", str(tmp_path), str(tmp_path / "ReadLog.java")],
                   check=True, timeout=120)
    out = subprocess.run([java, "-cp", f"{classpath}:{tmp_path}", "ReadLog", str(tmp_path / "o.lcmlog")],
                         capture_output=True, text=True, check=True, timeout=60).stdout.split()
    frames = sum(1 for c, _, _ in log if c == "SOFTARM_MOCAP")
    assert int(out[0]) == frames and int(out[1]) == len(states)
    assert float(out[2]) == states[-1].q[0]


def test_wall_clock_drift_moves_the_grid_not_the_stamps_scale(tmp_path, plant_binary, netns):
    """--clock-drift: the plant's clock runs fast against the host's, as a mocap
    rig's crystal does: its periods come that much sooner on the host's clock,
    and its stamps (the host's clock) show it: 500 periods of 1 ms at +1000 ppm
    span 500 ms / 1.001 of utime, where the plain wall clock spans exactly 500 ms."""
    config = write_config(tmp_path / "plant.yaml")
    rc, err, _ = run_scenario(
        tmp_path / "drift",
        [plant_binary, "--config", config, "--clock", "wall", "--lcm-url", f"'{URL}'",
         "--duration", 0.5, "--clock-drift", 1000],
        controller=(2 * N, -1, "wall"), recorder=plant_binary.parent / "softarm-recorder", ack=False)
    assert rc == 0, err
    states = [plant_state_t.decode(d) for c, d, _ in read_log(tmp_path / "drift" / "logger.lcmlog")
              if c == "SOFTARM_PLANT_STATE"]
    assert len(states) == 501
    span = states[-1].utime - states[0].utime
    assert abs(span - 500_000 / 1.001) <= 2, span
    assert all(abs((b.utime - a.utime) - 1000 / 1.001) <= 1 for a, b in zip(states, states[1:]))


@pytest.mark.parametrize("args, named", [(["--clock", "sim", "--clock-drift", "100"], "--clock-drift"),
                                         (["--clock", "wall", "--clock-drift", "5000"], "--clock-drift")])
def test_clock_drift_is_for_the_wall_clock_within_1000_ppm(tmp_path, plant_binary, args, named):
    config = write_config(tmp_path / "plant.yaml")
    done = subprocess.run([str(plant_binary), "--config", str(config), *args], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2, done.stderr
    assert named in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
