"""The columns softarm.logs.read_log takes its bulk from (softarm._core.plant_state_columns,
valve_command_columns: the lcm-gen C++ types) against the generated Python classes,
field by field, on a real run's log (the in-process closed loop's), and their errors.
Then read_log itself against an evaluation built from the Python classes alone.
"""

from __future__ import annotations

import numpy as np
import pytest

import lcm

from softarm import _core
from softarm.closed_loop import closed_loop
from softarm.logs import read_log
from softarm.paths import repo_root
from softarm.plant_state_t import plant_state_t
from softarm.valve_command_t import valve_command_t


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    """A surface-following run (contact, penetration, every field moving), 2 s of it."""
    path = tmp_path_factory.mktemp("columns") / "run.lcmlog"
    closed_loop(repo_root() / "config" / "scenarios" / "surface_following.yaml", "circle",
                overrides={"duration": 2.0}, log=path)
    return path


def payloads(path, channel):
    return [e.data for e in lcm.EventLog(str(path), "r") if e.channel == channel]


def test_plant_state_columns_equal_the_generated_python_decoder(run_log):
    raw = payloads(run_log, "SOFTARM_PLANT_STATE")
    ref = [plant_state_t.decode(d) for d in raw]
    c = _core.plant_state_columns(raw)
    assert len(raw) > 1500 and c["num_segments"] == ref[0].num_segments == 5
    assert c["num_chambers"] == 10
    for field in ("utime", "seq"):
        assert c[field].dtype == np.int64
        np.testing.assert_array_equal(c[field], [getattr(m, field) for m in ref])
    for field in ("q", "dq", "tip", "contact_force", "penetration", "pressures"):
        np.testing.assert_array_equal(c[field], np.array([getattr(m, field) for m in ref]), err_msg=field)
    assert c["in_contact"].dtype == bool
    np.testing.assert_array_equal(c["in_contact"], [m.in_contact for m in ref])
    # The run touched the surface: the fields that are zero otherwise did move.
    assert c["in_contact"].any() and (c["penetration"] > 0).any() and np.abs(c["contact_force"]).max() > 0


def test_valve_command_columns_equal_the_generated_python_decoder(run_log):
    raw = payloads(run_log, "SOFTARM_VALVE_CMD")
    ref = [valve_command_t.decode(d) for d in raw]
    c = _core.valve_command_columns(raw, 10)
    for field in ("utime", "seq", "mocap_utime", "mode"):
        np.testing.assert_array_equal(c[field], [getattr(m, field) for m in ref], err_msg=field)
    np.testing.assert_array_equal(c["pressures"], np.array([m.pressures for m in ref]))
    assert len(set(c["mode"].tolist())) >= 2  # IDLE before the task, CONTROL after


def test_columns_name_the_message_that_does_not_fit(run_log):
    states = payloads(run_log, "SOFTARM_PLANT_STATE")[:5]
    with pytest.raises(ValueError, match=r"plant_state\[3\]: does not decode"):
        _core.plant_state_columns(states[:3] + [states[3][:-5]] + states[4:])
    other = plant_state_t.decode(states[2])
    other.num_segments, other.q, other.dq = 4, other.q[:4], other.dq[:4]
    with pytest.raises(ValueError, match=r"plant_state\[2\]\.num_segments: 4, the first state has 5"):
        _core.plant_state_columns(states[:2] + [other.encode()])
    with pytest.raises(TypeError, match=r"plant_state\[1\]: must be bytes"):
        _core.plant_state_columns([states[0], "text"])
    commands = payloads(run_log, "SOFTARM_VALVE_CMD")[:3]
    with pytest.raises(ValueError, match=r"valve_command\[0\]\.num_chambers: 10, expected 8"):
        _core.valve_command_columns(commands, 8)
    empty = _core.plant_state_columns([])
    assert empty["q"].shape[0] == 0 and _core.valve_command_columns([], 10)["pressures"].shape == (0, 10)


def test_read_log_equals_an_evaluation_by_the_python_classes(run_log):
    """The ground truth and the commands as read_log built them before the columns: each
    seq's first message, in seq order, from the generated Python classes."""
    log = read_log(run_log)
    truth = {}
    for d in payloads(run_log, "SOFTARM_PLANT_STATE"):
        m = plant_state_t.decode(d)
        truth.setdefault(m.seq, m)
    states = [truth[k] for k in sorted(truth)]
    commands = {}
    for d in payloads(run_log, "SOFTARM_VALVE_CMD"):
        m = valve_command_t.decode(d)
        commands.setdefault(m.seq, m)
    cmds = [commands[k] for k in sorted(commands)]
    utime0 = states[0].utime
    assert log.utime0 == utime0 and log.n == 5
    np.testing.assert_array_equal(log.truth_seq, [m.seq for m in states])
    np.testing.assert_array_equal(log.truth_time, [(m.utime - utime0) * 1e-6 for m in states])
    np.testing.assert_array_equal(log.truth_q, [m.q for m in states])
    np.testing.assert_array_equal(log.chamber_pressures, [m.pressures for m in states])
    np.testing.assert_array_equal(log.in_contact, [m.in_contact for m in states])
    np.testing.assert_array_equal(log.valve_seq, [m.seq for m in cmds])
    np.testing.assert_array_equal(log.valve_mode, [m.mode for m in cmds])
    np.testing.assert_array_equal(log.valve_pressures, [m.pressures for m in cmds])
    np.testing.assert_array_equal(log.valve_time, [(m.utime - utime0) * 1e-6 for m in cmds])


def test_read_log_keeps_the_first_of_each_seq_in_seq_order(run_log, tmp_path):
    """A log whose commands and states come twice (the second copy altered) and out of
    order reads as the clean one: the first message of each seq counts."""
    written = []  # (utime, channel, payload)
    for i, e in enumerate(lcm.EventLog(str(run_log), "r")):
        written.append((e.timestamp, e.channel, e.data))
        if e.channel == "SOFTARM_VALVE_CMD" and i % 7 == 0:
            late = valve_command_t.decode(e.data)
            late.pressures = [p + 1.0 for p in late.pressures]
            written.append((e.timestamp, e.channel, late.encode()))
        if e.channel == "SOFTARM_PLANT_STATE" and i % 11 == 0:
            late = plant_state_t.decode(e.data)
            late.q = [v + 1.0 for v in late.q]
            written.append((e.timestamp, e.channel, late.encode()))
    # And two neighbouring states in the other order.
    states = [k for k, (_, channel, _) in enumerate(written) if channel == "SOFTARM_PLANT_STATE"]
    a, b = states[100], states[101]
    written[a], written[b] = written[b], written[a]
    shuffled = tmp_path / "shuffled.lcmlog"
    out = lcm.EventLog(str(shuffled), "w", overwrite=True)
    for utime, channel, data in written:
        out.write_event(utime, channel, data)
    out.close()
    clean, messy = read_log(run_log), read_log(shuffled)
    assert messy.counts["SOFTARM_VALVE_CMD"] > clean.counts["SOFTARM_VALVE_CMD"]
    for field in ("truth_seq", "truth_time", "truth_q", "chamber_pressures", "valve_seq", "valve_time",
                  "valve_mode", "valve_pressures"):
        np.testing.assert_array_equal(getattr(messy, field), getattr(clean, field), err_msg=field)
