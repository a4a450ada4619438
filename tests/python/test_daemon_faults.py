"""Fault injection from outside the daemon (issue 5, items 3, 4 and 7).

The real softarm-controller over real LCM in a private network namespace. Where
exact counting or timing matters, the test itself is the lockstep clock source
(ClockDriver: SIM_CLOCK, synthetic mocap of a known posture, one reply awaited
per tick), so every injected message lands in a known tick; the stale-mocap test
starts on the real plant and takes its clock over when the plant is killed.
"""

from __future__ import annotations

import math
import os
import random
import signal
import struct

import numpy as np
import pytest

from daemon_support import (CONTACT, MOCAP, N, SIM_CLOCK, TASK, ClockDriver, S, Session, T, V, clock,
                            constant_curvature, contact_reading, counters, edited_controller_config,
                            effective_config, mocap_frame, task)
from lcm_netns import netns  # noqa: F401 (fixture)
from softarm.sim_clock_t import sim_clock_t

Q0 = [0.0] * N
CONFIG = effective_config()
P_BIAS = CONFIG["controller.actuation.p_bias"]
TIMEOUT_US = round(CONFIG["controller.safety.mocap_timeout"] * 1e6)
PERIOD_US = round(1e6 / CONFIG["controller.rate"])


@pytest.fixture
def session(netns, tmp_path):  # noqa: F811
    s = Session(tmp_path)
    yield s
    s.close()


def transitions(status):
    return [(t.utime, t.from_state, t.to_state, t.reason) for t in status.transitions]


# ---- stale mocap -------------------------------------------------------------------------------
def test_stale_mocap_faults_vents_and_recovers_automatically(session):
    assert CONFIG["controller.safety.action"] == "vent"
    assert CONFIG["controller.safety.recovery"] == "automatic"
    clocks = session.bus.collect(SIM_CLOCK, sim_clock_t)
    session.start_daemon()
    session.start_plant()
    session.wait_status(lambda s: s.utime >= 100_000, 20.0, "ticks on the plant's clock")
    session.send(TASK, constant_curvature([-0.1] * N, True, utime=1))
    session.wait_status(lambda s: s.state == S.STATE_TRACKING and s.utime >= 1_000_000, 20.0,
                        "one second of tracking")

    # The plant dies: its mocap stops. The test carries its clock on from where it ended.
    session.procs.procs["plant"].kill()
    session.procs.procs["plant"].wait(5.0)
    session.bus.handle(0.2)
    last = max(clocks, key=lambda c: c.seq)
    driver = ClockDriver(session, seq=last.seq + 1, utime=last.utime + PERIOD_US)
    before = driver.command(last.seq)
    assert before.mode == V.MODE_CONTROL and before.mocap_utime > 0

    commands = [driver.step() for _ in range(TIMEOUT_US // PERIOD_US + 20)]
    faulted = [c for c in commands if c.mode != V.MODE_CONTROL]
    assert faulted, "no FAULT within mocap_timeout + 20 periods"
    fault = faulted[0]
    previous = driver.by_seq[fault.seq - 1]
    frame = fault.mocap_utime  # the last frame the estimate used
    assert frame == previous.mocap_utime > 0
    # FAULT on the first tick at the timeout, measured from the receipt of
    # that frame (the first tick whose command it is behind): within
    # mocap_timeout + one period (SPEC 3 "Time": no stamp can stretch it).
    receipt = min(c.utime for c in driver.by_seq.values() if c.mocap_utime == frame)
    assert previous.mode == V.MODE_CONTROL
    assert previous.utime - receipt < TIMEOUT_US <= fault.utime - receipt < TIMEOUT_US + PERIOD_US
    # The safe action (vent): p_bias on every chamber, on every tick from then on.
    for c in commands[commands.index(fault):]:
        assert c.mode == V.MODE_VENT and list(c.pressures) == [P_BIAS] * (2 * N), (c.seq, c.mode, c.pressures)

    status = driver.fresh_status()
    assert status.state == S.STATE_FAULT and status.fault_reason == "stale mocap"
    assert counters(status)["faults"] == 1
    assert (fault.utime, S.STATE_TRACKING, S.STATE_FAULT, "stale mocap") in transitions(status)
    assert status.mocap_age > CONFIG["controller.safety.mocap_timeout"]

    # Fresh mocap: automatic recovery on the tick that receives it, to IDLE.
    recovered = driver.step(mocap_q=[-0.1] * N)
    assert recovered.mode == V.MODE_IDLE and list(recovered.pressures) == [P_BIAS] * (2 * N)
    status = driver.fresh_status(mocap_q=[-0.1] * N)
    assert status.state == S.STATE_IDLE and status.fault_reason == ""
    assert transitions(status)[-1] == (recovered.utime, S.STATE_FAULT, S.STATE_IDLE, "fault reset")


def test_hold_action_and_reset_policy(session, tmp_path):
    config = edited_controller_config(tmp_path, "hold_reset", {
        "controller.safety.action": "hold", "controller.safety.recovery": "reset"})
    session.start_daemon(config)
    driver = ClockDriver(session)
    driver.run(20, mocap_q=Q0)
    session.send(TASK, constant_curvature([0.1] * N, True, utime=1000))
    driver.run(300, mocap_q=Q0)
    last_control = driver.step()
    assert last_control.mode == V.MODE_CONTROL
    assert max(abs(p - P_BIAS) for p in last_control.pressures) > 1.0, "the law is pushing"

    commands = [driver.step() for _ in range(TIMEOUT_US // PERIOD_US + 5)]
    held = [c for c in commands if c.mode != V.MODE_CONTROL]
    assert held and all(c.mode == V.MODE_HOLD for c in held)
    # HOLD: the last pressures commanded before the fault, exactly.
    last_before = driver.by_seq[held[0].seq - 1]
    assert all(c.pressures == last_before.pressures for c in held)

    # RESET_FAULT while the mocap is still stale is refused; a new task too.
    session.send(TASK, task(T.MODE_RESET_FAULT, utime=2000))
    session.send(TASK, constant_curvature([0.1] * N, True, utime=3000))
    status = driver.fresh_status()
    k = counters(status)
    assert k["task.reset_fault_refused"] == 1 and k["task.rejected"] == 1, k
    assert status.state == S.STATE_FAULT
    # Fresh mocap does not clear it under the reset policy.
    driver.run(40, mocap_q=Q0)
    status = driver.fresh_status(mocap_q=Q0)
    assert status.state == S.STATE_FAULT
    assert driver.step(mocap_q=Q0).mode == V.MODE_HOLD
    # The operator's RESET_FAULT does.
    reset = driver.step(mocap_q=Q0, before=[(TASK, task(T.MODE_RESET_FAULT, utime=4000))])
    assert reset.mode == V.MODE_IDLE
    status = driver.fresh_status(mocap_q=Q0)
    assert status.state == S.STATE_IDLE and counters(status)["task.reset_fault"] == 1
    assert transitions(status)[-1][1:] == (S.STATE_FAULT, S.STATE_IDLE, "fault reset")


# ---- malformed input on every channel ------------------------------------------------------------
def patched(data: bytes, offset: int, fmt: str, value) -> bytes:
    return data[:offset] + struct.pack(fmt, value) + data[offset + struct.calcsize(fmt):]


def garbage(rng: random.Random, size: int) -> bytes:
    return bytes(rng.getrandbits(8) for _ in range(size))


# Counters that move in normal operation.
NORMAL = {"mocap.accepted", "contact.accepted", "sim_clock.accepted", "task.accepted",
          "mocap.superseded", "contact.superseded"}


def injections():
    """(name, channel, make(now, seq) -> payload, the counter that must rise by one), for every
    channel: layout faults, wrong sizes, non-finite values, time going backwards. `now` and `seq`
    are the tick the payload lands in."""
    rng = random.Random(5)

    def frame(now, q=Q0, edit=None):
        f = mocap_frame(now, q)
        if edit:
            edit(f)
        return f.encode()

    def nan_position(f):
        f.bodies[2].position[1] = math.nan

    def untrack(f):
        f.bodies[0].tracked = False

    def drop_bodies(f):
        f.bodies = f.bodies[:3]
        f.num_bodies = 3

    def curvature(q=(0.05,) * N, utime=1000):
        return constant_curvature(list(q), True, utime=utime).encode()

    # Offsets in an encoded task_command_t: fingerprint 8, utime 8, id 8, mode 1, reference 1,
    # num_segments at 26; the surface's int32 length after q_constant, the cosine's three
    # doubles, num_samples (0) and use_integral.
    num_segments_at = 26
    string_at = 30 + 8 * N + 24 + 4 + 1
    sampled = task(T.MODE_CURVATURE, 1000, reference=T.REFERENCE_SAMPLED, q_constant=[0.0] * N, num_samples=2,
                   sample_times=[1.0, 0.5], sample_values=[[0.1] * N, [0.2] * N]).encode()
    return [
        ("mocap garbage", MOCAP, lambda now, seq: garbage(rng, 64), "mocap.bad_fingerprint"),
        ("mocap truncated", MOCAP, lambda now, seq: frame(now)[:-10], "mocap.truncated"),
        ("mocap trailing bytes", MOCAP, lambda now, seq: frame(now) + b"\0\0\0", "mocap.trailing_bytes"),
        ("mocap negative count", MOCAP, lambda now, seq: patched(frame(now), 16, ">i", -1), "mocap.bad_count"),
        ("mocap huge count", MOCAP, lambda now, seq: patched(frame(now), 16, ">i", 2**31 - 1),
         "mocap.too_many_bodies"),
        ("mocap count beyond the data", MOCAP, lambda now, seq: patched(frame(now), 16, ">i", N + 1),
         "mocap.truncated"),
        ("mocap bodies missing", MOCAP, lambda now, seq: frame(now, edit=drop_bodies), "mocap.missing_body"),
        ("mocap NaN", MOCAP, lambda now, seq: frame(now, edit=nan_position), "mocap.non_finite"),
        ("mocap untracked", MOCAP, lambda now, seq: frame(now, edit=untrack), "mocap.untracked_body"),
        # 40 ms before now: within mocap_timeout, but older than the regular frame
        # accepted a few ticks ago.
        ("mocap back in time", MOCAP, lambda now, seq: frame(now - 40_000), "mocap.time_backwards"),
        # The daemon's clock judges every stamp (SPEC 3 "Time").
        ("mocap from the future", MOCAP, lambda now, seq: frame(now + 20_000), "mocap.future"),
        ("mocap far in the future", MOCAP, lambda now, seq: frame(now + 10**12), "mocap.future"),
        ("mocap older than its timeout", MOCAP, lambda now, seq: frame(now - TIMEOUT_US - 1000),
         "mocap.too_old"),
        ("contact garbage", CONTACT, lambda now, seq: garbage(rng, 33), "contact.bad_fingerprint"),
        ("contact truncated", CONTACT, lambda now, seq: contact_reading(now).encode()[:-1], "contact.truncated"),
        ("contact trailing bytes", CONTACT, lambda now, seq: contact_reading(now).encode() + b"\x01",
         "contact.trailing_bytes"),
        ("contact NaN", CONTACT, lambda now, seq: contact_reading(now, (math.nan, 0.0)).encode(),
         "contact.non_finite"),
        ("contact accepted", CONTACT, lambda now, seq: contact_reading(now, (0.01, 0.0)).encode(),
         "contact.accepted"),
        ("contact back in time", CONTACT, lambda now, seq: contact_reading(now - 50_000).encode(),
         "contact.time_backwards"),
        ("contact from the future", CONTACT, lambda now, seq: contact_reading(now + 20_000).encode(),
         "contact.future"),
        ("contact older than its timeout", CONTACT, lambda now, seq: contact_reading(now - 200_000).encode(),
         "contact.too_old"),
        ("task garbage", TASK, lambda now, seq: garbage(rng, 200), "task.bad_fingerprint"),
        ("task truncated", TASK, lambda now, seq: curvature()[:-7], "task.truncated"),
        ("task trailing bytes", TASK, lambda now, seq: curvature() + b"\0", "task.trailing_bytes"),
        ("task negative count", TASK, lambda now, seq: patched(curvature(), num_segments_at, ">i", -5),
         "task.bad_count"),
        ("task string length 0", TASK, lambda now, seq: patched(curvature(), string_at, ">i", 0),
         "task.bad_count"),
        ("task huge count", TASK, lambda now, seq: patched(curvature(), num_segments_at, ">i", 2**30),
         "task.truncated"),
        ("task wrong n", TASK, lambda now, seq: curvature((0.05,) * 3), "task.wrong_size"),
        ("task wrong chambers", TASK, lambda now, seq: task(T.MODE_PRESSURE, 1000, pressures=[50.0] * 4).encode(),
         "task.wrong_size"),
        ("task NaN", TASK, lambda now, seq: curvature((0.05, math.nan, 0.05, 0.05, 0.05)), "task.non_finite"),
        ("task NaN in an unused field", TASK,
         lambda now, seq: task(T.MODE_HOLD, 1000, cosine_period=math.nan).encode(), "task.non_finite"),
        ("task unknown mode", TASK, lambda now, seq: task(9, 1000).encode(), "task.unknown_mode"),
        ("task unknown reference", TASK, lambda now, seq: task(T.MODE_CURVATURE, 1000, reference=7).encode(),
         "task.unknown_reference"),
        ("task sample times not increasing", TASK, lambda now, seq: sampled, "task.invalid"),
        ("task beyond the curvature limit", TASK, lambda now, seq: curvature((4.0,) * N), "task.rejected"),
        ("task back in time", TASK, lambda now, seq: curvature(utime=10), "task.time_backwards"),
        ("task from the future", TASK, lambda now, seq: curvature(utime=now + 20_000), "task.future"),
        ("task older than its timeout", TASK, lambda now, seq: curvature(utime=now - 2_000_000), "task.too_old"),
        ("sim clock garbage", SIM_CLOCK, lambda now, seq: garbage(rng, 24), "sim_clock.bad_fingerprint"),
        ("sim clock truncated", SIM_CLOCK, lambda now, seq: clock(seq, now).encode()[:-4], "sim_clock.truncated"),
        ("sim clock trailing bytes", SIM_CLOCK, lambda now, seq: clock(seq, now).encode() + b"\0",
         "sim_clock.trailing_bytes"),
        ("sim clock stale seq", SIM_CLOCK, lambda now, seq: clock(seq - 10, now - 10_000).encode(),
         "sim_clock.stale"),
        ("sim clock off its period", SIM_CLOCK, lambda now, seq: clock(seq, now - 5000).encode(),
         "sim_clock.period_mismatch"),
        ("sim clock skipped ahead", SIM_CLOCK, lambda now, seq: clock(seq + 5, now + 5 * PERIOD_US).encode(),
         "sim_clock.skipped_ahead"),
        ("sim clock far in the future", SIM_CLOCK, lambda now, seq: clock(seq + 10**9, 10**15).encode(),
         "sim_clock.skipped_ahead"),
        ("sim clock repeated", SIM_CLOCK, lambda now, seq: clock(seq - 1, now - PERIOD_US).encode(),
         "sim_clock.repeated"),
    ]


def test_bad_input_on_every_channel_is_rejected_and_counted(session):
    session.start_daemon()
    driver = ClockDriver(session)
    driver.run(20, mocap_q=Q0)
    session.send(TASK, constant_curvature([0.05] * N, True, utime=1000))
    driver.run(100, mocap_q=Q0)
    status = driver.fresh_status(mocap_q=Q0)
    assert status.state == S.STATE_TRACKING
    seen = counters(status)
    assert seen["task.accepted"] == 1

    names = set()
    for name, channel, make, expected in injections():
        names.add(channel)
        # Into a tick without a regular frame, so the newest-frame rule does not interfere.
        while (driver.utime // PERIOD_US) % 4 == 0:
            driver.run(1, mocap_q=Q0)
        at = driver.utime
        driver.step(before=[(channel, make(driver.utime, driver.seq))])
        status = driver.fresh_status(mocap_q=Q0)
        now = counters(status)
        changed = {k: now[k] - seen.get(k, 0) for k in now if now[k] != seen.get(k, 0) and k not in NORMAL}
        if expected in NORMAL:
            assert now[expected] == seen[expected] + 1, (name, now[expected], seen[expected])
        assert changed == ({} if expected in NORMAL else {expected: 1}), name
        if expected not in NORMAL and expected != "sim_clock.repeated":  # a re-send is answered, not rejected
            assert status.last_rejection, name
            # Its own channel's report holds it, at the time of its tick (a wire
            # rejection, before the tick's clock is handled: the tick before).
            report = {c.name: c for c in status.channels}[expected.split(".")[0]]
            assert report.last_rejection, name
            assert at - PERIOD_US <= report.last_rejection_utime <= at, (name, report.last_rejection_utime, at)
        assert status.state == S.STATE_TRACKING and status.fault_reason == "", (name, status.fault_reason)
        seen = now
    assert names == {MOCAP, CONTACT, TASK, SIM_CLOCK}
    assert session.daemon_alive()
    assert counters(status)["faults"] == 0
    assert driver.step(mocap_q=Q0).mode == V.MODE_CONTROL


def test_garbage_flood_while_the_plant_runs(session):
    session.start_daemon()
    session.start_plant()
    session.wait_status(lambda s: s.utime >= 100_000, 20.0, "ticks on the plant's clock")
    session.send(TASK, constant_curvature([-0.1] * N, True, utime=1))
    start = session.wait_status(lambda s: s.state == S.STATE_TRACKING, 5.0, "TRACKING")
    rng = random.Random(7)
    template = mocap_frame(0, Q0).encode()
    sent = 0
    for i in range(3000):
        channel = (MOCAP, CONTACT, TASK, SIM_CLOCK)[i % 4]
        kind = i % 3
        if kind == 0:
            payload = garbage(rng, rng.randint(0, 300))
        elif kind == 1:
            payload = template[: rng.randint(0, len(template) - 1)]
        else:
            payload = patched(template, 16, ">i", rng.randint(-2**31, 2**31 - 1))
        session.send(channel, payload)
        sent += 1
        if i % 10 == 9:
            # Paced at a few thousand per second: a burst that overflows the
            # receive queues can drop one of the plant's clocks, and the lockstep
            # plant then gives up after its reply timeout (the daemon stays up).
            session.bus.handle(0.004)
    session.wait_status(lambda s: s.utime >= start.utime + 1_000_000, 30.0, "one more simulated second")
    final = session.statuses[-1]
    assert session.daemon_alive()
    assert final.state == S.STATE_TRACKING and counters(final)["faults"] == 0
    rejected = sum(v for k, v in counters(final).items()
                   if k.rsplit(".", 1)[-1] in {"bad_fingerprint", "truncated", "trailing_bytes", "bad_count",
                                          "too_many_bodies"})
    # LCM may drop part of a burst before the daemon sees it; most must arrive and be rejected.
    assert rejected >= sent // 2, (rejected, sent)
    assert session.procs.procs["plant"].poll() is None, session.procs.describe()


# ---- SIGTERM / SIGINT ------------------------------------------------------------------------------
def test_sigterm_in_sim_mode_commands_the_safe_action_and_exits_0(session):
    session.start_daemon()
    session.start_plant()
    session.wait_status(lambda s: s.utime >= 100_000, 20.0, "ticks on the plant's clock")
    session.send(TASK, constant_curvature([-0.1] * N, True, utime=1))
    session.wait_status(lambda s: s.state == S.STATE_TRACKING and s.utime >= 500_000, 20.0, "tracking")
    session.procs.signal("daemon", signal.SIGTERM)
    assert session.procs.wait("daemon", 5.0) == 0, session.procs.describe()
    session.bus.handle(0.3)
    last = session.commands[-1]
    regular = [c for c in session.commands if c.mode == V.MODE_CONTROL]
    assert last.mode == V.MODE_VENT and list(last.pressures) == [P_BIAS] * (2 * N)
    # For the seq the plant publishes next, so the lockstep plant applies it.
    assert last.seq == max(c.seq for c in regular) + 1
    assert session.statuses[-1].utime >= regular[-1].utime  # a last status after the last tick
    assert "stopped after" in session.procs.stderr("daemon")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_in_wall_mode_commands_the_safe_action_and_exits_0(session, tmp_path, sig):
    config = edited_controller_config(tmp_path, "hold", {"controller.safety.action": "hold"})
    session.start_daemon(config, "wall")
    session.wait(lambda: len(session.commands) > 200, 10.0, "wall-clock ticks")
    session.procs.signal("daemon", sig)
    assert session.procs.wait("daemon", 5.0) == 0, session.procs.describe()
    session.bus.handle(0.3)
    last, before = session.commands[-1], session.commands[-2]
    assert last.mode == V.MODE_HOLD and last.pressures == before.pressures  # idle: p_bias held
    assert last.seq == before.seq + 1
