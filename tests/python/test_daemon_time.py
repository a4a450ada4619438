"""Time, faults and determinism at the daemon's edge (SPEC 3 "Time", issue 11).

The real softarm-controller over real LCM in a private network namespace; the
test is the lockstep clock (ClockDriver), so every injected message lands in a
known tick and every verdict is the daemon's reading of simulated time — none
depends on this machine's speed.
"""

from __future__ import annotations

import pytest

from daemon_support import (CONTACT, MOCAP, N, SIM_CLOCK, TASK, ClockDriver, S, T, V, clock,
                            constant_curvature, contact_reading, counters, effective_config, mocap_frame,
                            session_fixture, task)
from lcm_netns import netns  # noqa: F401 (fixture)

Q0 = [0.0] * N
CONFIG = effective_config()
SKEW_US = round(CONFIG["controller.safety.max_clock_skew"] * 1e6)
TIMEOUT_US = round(CONFIG["controller.safety.mocap_timeout"] * 1e6)
PERIOD_US = round(1e6 / CONFIG["controller.rate"])


session = pytest.fixture(session_fixture, name="session")


def channel(status, name):
    return {c.name: c for c in status.channels}[name]


def tracking(session) -> ClockDriver:
    session.start_daemon()
    driver = ClockDriver(session)
    driver.run(20, mocap_q=Q0)
    session.send(TASK, constant_curvature([0.05] * N, True, utime=driver.utime))
    driver.run(100, mocap_q=Q0)
    assert driver.fresh_status(mocap_q=Q0).state == S.STATE_TRACKING
    return driver


@pytest.mark.parametrize("ahead_us", [10**12, 1_000_000, SKEW_US + 1000])
def test_a_future_mocap_frame_cannot_blind_the_daemon(session, ahead_us):
    """One frame stamped ahead, then none: stale within mocap_timeout + 1 period
    of the receipt of the last accepted frame, whatever the stamp said."""
    driver = tracking(session)
    last_good = driver.utime
    driver.step(mocap_q=Q0)  # accepted at last_good
    driver.step(before=[(MOCAP, mocap_frame(driver.utime + ahead_us, Q0))])
    commands = [driver.step() for _ in range(TIMEOUT_US // PERIOD_US + 3)]
    faulted = [c for c in commands if c.mode != V.MODE_CONTROL]
    assert faulted, "no FAULT: the daemon controlled blind"
    assert faulted[0].mode == V.MODE_VENT
    assert faulted[0].utime <= last_good + TIMEOUT_US + PERIOD_US, (faulted[0].utime - last_good)
    status = driver.fresh_status()
    assert status.state == S.STATE_FAULT and status.fault_reason == "stale mocap"
    assert status.mocap_age >= 0.0
    k = counters(status)
    assert k["mocap.future"] == 1
    assert "ahead" in channel(status, "mocap").last_rejection
    # Fresh frames are accepted again (no watermark moved): automatic recovery.
    driver.run(20, mocap_q=Q0)
    assert driver.fresh_status(mocap_q=Q0).state == S.STATE_IDLE


def test_an_early_frame_within_the_skew_holds_off_later_frames_only_that_long(session):
    driver = tracking(session)
    driver.step(before=[(MOCAP, mocap_frame(driver.utime + SKEW_US, Q0))])  # accepted
    status = driver.fresh_status(mocap_q=Q0)
    # The regular frames after it: refused as not after it while they are older,
    # accepted again once past it; never a fault.
    driver.run(SKEW_US // PERIOD_US + 40, mocap_q=Q0)
    status = driver.fresh_status(mocap_q=Q0)
    assert status.state == S.STATE_TRACKING and counters(status)["faults"] == 0
    offsets = channel(status, "mocap")
    assert offsets.offset_min == pytest.approx(-SKEW_US * 1e-6)
    assert offsets.offset_last == pytest.approx(0.0)


def test_a_future_contact_reading_does_not_lock_out_the_sensor(session):
    driver = tracking(session)
    driver.step(before=[(CONTACT, contact_reading(driver.utime + 10**9, (5.0, 0.0), True))])
    status = driver.fresh_status(mocap_q=Q0)
    assert counters(status)["contact.future"] == 1
    assert list(status.contact_force) == [0.0, 0.0], "the future reading must not be used"
    accepted = counters(status)["contact.accepted"]
    for _ in range(5):
        driver.step(before=[(CONTACT, contact_reading(driver.utime, (0.2, 0.1)))])
    status = driver.fresh_status(mocap_q=Q0)
    assert counters(status)["contact.accepted"] == accepted + 5
    assert list(status.contact_force) == pytest.approx([0.2, 0.1])
    assert counters(status)["contact.time_backwards"] == 0


def test_a_future_task_does_not_lock_out_the_task_channel(session):
    driver = tracking(session)
    future = constant_curvature([0.1] * N, True, utime=driver.utime + 10**9)
    future.id = 77
    driver.step(before=[(TASK, future)])
    status = driver.fresh_status(mocap_q=Q0)
    assert status.task_refused_id == 77 and "ahead" in status.task_refused_reason
    hold = task(T.MODE_HOLD, driver.utime)
    hold.id = 78
    driver.step(mocap_q=Q0, before=[(TASK, hold)])
    status = driver.fresh_status(mocap_q=Q0)
    assert status.state == S.STATE_HOLDING and status.task_taken_id == 78
    idle = task(T.MODE_IDLE, driver.utime)
    idle.id = 79
    driver.step(mocap_q=Q0, before=[(TASK, idle)])
    status = driver.fresh_status(mocap_q=Q0)
    assert status.state == S.STATE_IDLE and status.task_taken_id == 79 and status.task_refused_id == 77


def test_a_task_taken_without_a_change_of_state_is_confirmed_by_its_id(session):
    driver = tracking(session)
    again = constant_curvature([0.05] * N, True, utime=driver.utime)
    again.id = 4242
    driver.step(mocap_q=Q0, before=[(TASK, again)])
    status = driver.fresh_status(mocap_q=Q0)
    assert status.state == S.STATE_TRACKING and status.task_taken_id == 4242
    bad = constant_curvature([4.0] * N, True, utime=driver.utime)
    bad.id = 4243
    driver.step(mocap_q=Q0, before=[(TASK, bad)])
    status = driver.fresh_status(mocap_q=Q0)
    assert status.task_refused_id == 4243 and "curvature_limit" in status.task_refused_reason
    assert status.task_taken_id == 4242


def test_each_channel_keeps_its_own_last_rejection(session):
    driver = tracking(session)
    bad_task = constant_curvature([4.0] * N, True, utime=driver.utime)
    driver.step(mocap_q=Q0, before=[(TASK, bad_task)])
    # A mocap and a contact rejection right after must not hide the task's reason.
    driver.step(before=[(MOCAP, mocap_frame(driver.utime + 10**9, Q0))])
    driver.step(before=[(CONTACT, contact_reading(driver.utime - 10**6))])
    driver.step(before=[(SIM_CLOCK, clock(driver.seq + 3, driver.utime + 3 * PERIOD_US))])
    status = driver.fresh_status(mocap_q=Q0)
    assert "curvature_limit" in channel(status, "task").last_rejection
    assert "ahead" in channel(status, "mocap").last_rejection
    assert "older" in channel(status, "contact").last_rejection
    assert "beyond the next tick" in channel(status, "sim_clock").last_rejection
    assert status.last_rejection  # the newest, whichever channel


def test_forged_clocks_cannot_stall_or_desynchronise_the_lockstep(session):
    session.start_daemon()
    # Before the run: a clock that is not seq 0 at utime 0 does not start it.
    session.send(SIM_CLOCK, clock(500, 500 * PERIOD_US))
    driver = ClockDriver(session)
    driver.run(30, mocap_q=Q0)
    forged = [clock(driver.seq + 1000, 10**12), clock(driver.seq - 5, driver.utime - 5 * PERIOD_US),
              clock(driver.seq, driver.utime + 12345), clock(driver.seq + 1, driver.utime + PERIOD_US)]
    for f in forged:
        session.send(SIM_CLOCK, f)
    # The real next clocks still tick, one each, at their own times.
    for _ in range(20):
        c = driver.step(mocap_q=Q0)
        assert c.utime == driver.utime - PERIOD_US
    status = driver.fresh_status(mocap_q=Q0)
    k = counters(status)
    assert k["sim_clock.not_started"] == 1
    assert k["sim_clock.skipped_ahead"] >= 2 and k["sim_clock.stale"] >= 1
    assert k["sim_clock.period_mismatch"] == 1
    # One tick per real clock, none for a forged one: the tick count is the clock's.
    assert status.tick == status.utime // PERIOD_US + 1


def test_tasks_riding_in_the_clock_act_at_that_tick(session):
    session.start_daemon()
    driver = ClockDriver(session)
    driver.run(40, mocap_q=Q0)
    at = driver.utime
    pressure = task(T.MODE_PRESSURE, 0, pressures=[60.0, 40.0] * N)
    pressure.id = 9
    session.send(SIM_CLOCK, clock(driver.seq, driver.utime, [pressure]))
    answer = driver.command(driver.seq)
    assert answer.mode == V.MODE_PRESSURE and answer.utime == at
    driver.seq += 1
    driver.utime += PERIOD_US
    # A re-sent clock (same seq, same tasks) is answered again, the task not taken twice.
    session.send(SIM_CLOCK, clock(driver.seq - 1, driver.utime - PERIOD_US, [pressure]))
    status = driver.fresh_status(mocap_q=Q0)
    assert status.state == S.STATE_PRESSURE and status.task_taken_id == 9
    assert counters(status)["task.accepted"] == 1
