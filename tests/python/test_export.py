"""`softarm export` (SPEC 13) on a real log: a short curvature-tracking run of the
harness (daemon, plant, recorder over real LCM), exported to MCAP, CSV and
Parquet by the command line, and read back with readers that are not ours
(mcap.reader.make_reader + json, pandas.read_csv, pyarrow.parquet). Every message
of every channel, every field, is compared with the log as the lcm runtime's
EventLog and the generated types decode it — each channel's type named here by
hand, not found the way the exporter finds it (by fingerprint).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import lcm
import numpy as np
import pytest

from harness_support import require_binaries, scenario_copy
from softarm.lcmtypes import (contact_sensor_t, controller_startup_t, controller_status_t, mocap_frame_t,
                              plant_state_t, recorder_ack_t, sim_clock_t, valve_command_t)

# What the run's bus carries (docs/INTERFACES.md); anything else on it is not a softarm type.
CHANNEL_TYPES = {
    "SOFTARM_STATUS": controller_status_t, "SOFTARM_PLANT_STATE": plant_state_t,
    "SOFTARM_VALVE_CMD": valve_command_t, "SOFTARM_MOCAP": mocap_frame_t,
    "SOFTARM_CONTACT": contact_sensor_t, "SOFTARM_SIM_CLOCK": sim_clock_t,
    "SOFTARM_RECORDER_ACK": recorder_ack_t, "SOFTARM_CONTROLLER_STARTUP": controller_startup_t,
}
N = 5  # segments of config/robot.yaml


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    """The bus log of curvature_tracking (with the integral) cut to 1.5 s."""
    require_binaries()
    from softarm.harness import Harness

    tmp = tmp_path_factory.mktemp("export")

    def edit(doc):
        doc.update(duration=1.5, acceptance={})
        doc["metrics"]["window"] = [0.5, 1.2]  # ends before duration less the task's start
        doc["runs"] = [doc["runs"][1]]

    result = Harness(tmp / "runs", progress=lambda line: None, plots=False).run(
        scenario_copy(tmp, "curvature_tracking", edit, "short"))
    return result.runs["with_integral"].log


def reference(path):
    """(channel, event number, logger timestamp, decoded message) of every softarm
    event, in order, and the channels of the others; up to where the file ends or tears."""
    events, others = [], set()
    log = lcm.EventLog(str(path), "r")
    while (event := log.read_next_event()) is not None:
        cls = CHANNEL_TYPES.get(event.channel)
        if cls is None:
            others.add(event.channel)
        else:
            events.append((event.channel, event.eventnum, event.timestamp, cls.decode(event.data)))
    log.close()
    return events, others


def by_channel(events):
    out = defaultdict(list)
    for e in events:
        out[e[0]].append(e)
    return out


def export(log, fmt, out, check=True):
    done = subprocess.run([sys.executable, "-m", "softarm", "export", str(log), "--format", fmt, "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    if check:
        assert done.returncode == 0, done.stdout + done.stderr
    assert "Traceback" not in done.stderr
    return done


def same(json_value, value) -> bool:
    """A JSON value (json.loads) against the lcm runtime's: structs as objects with
    exactly their fields, a non-finite double as null."""
    if hasattr(value, "__slots__"):
        return (isinstance(json_value, dict) and list(json_value) == list(value.__slots__)
                and all(same(json_value[k], getattr(value, k)) for k in value.__slots__))
    if isinstance(value, (list, tuple)):
        return isinstance(json_value, list) and len(json_value) == len(value) and all(
            same(a, b) for a, b in zip(json_value, value))
    if isinstance(value, float) and not math.isfinite(value):
        return json_value is None
    if isinstance(value, bool):
        return json_value is value
    return type(json_value) is type(value) and json_value == value


# ---- the expected table row of a message: README "Export", written out for these types ----------------
CHAMBER = [f"{k // 2 + 1}{'ab'[k % 2]}" for k in range(2 * N)]
SEGMENT = [str(i + 1) for i in range(N)]
PLANAR = ["x", "y"]
LABELS = {"q": SEGMENT, "dq": SEGMENT, "q_ref": SEGMENT, "dq_ref": SEGMENT, "tau": SEGMENT,
          "tau_filtered": SEGMENT, "integral_q": SEGMENT, "saturated": SEGMENT, "pressures": CHAMBER,
          "x": PLANAR, "x_d": PLANAR, "n_par": PLANAR, "n_perp": PLANAR, "contact_force": PLANAR,
          "force": PLANAR, "tip": ["x", "y", "theta"]}
AS_JSON = {"transitions", "tasks", "bodies"}


class AsJson:
    """A cell of JSON text holding this value."""

    def __init__(self, value):
        self.value = value


def expected_row(channel, number, timestamp, m):
    row = {"log_timestamp": timestamp, "event": number}
    for name in m.__slots__:
        value = getattr(m, name)
        if name in AS_JSON:
            row[name] = AsJson(value)
        elif name == "counter_names":
            continue
        elif name == "counter_values":
            row.update({f"counter_{k}": v for k, v in zip(m.counter_names, value)})
        elif name == "channels":
            for c in value:
                row.update({f"channels_{c.name}_{f}": getattr(c, f) for f in c.__slots__ if f != "name"})
        elif isinstance(value, (list, tuple)):
            stem = "p" if name == "pressures" else name
            assert len(value) == len(LABELS[name]), name
            row.update({f"{stem}_{lab}": v for lab, v in zip(LABELS[name], value)})
        else:
            row[name] = value
    return row


def equal_cell(cell, want) -> bool:
    if isinstance(want, AsJson):
        return same(json.loads(cell), want.value)
    if isinstance(want, float) and math.isnan(want):
        return cell is None or (isinstance(cell, float) and math.isnan(cell))
    if isinstance(want, str):
        return (cell if isinstance(cell, str) else "") == want  # pandas reads an empty cell as NaN
    if isinstance(want, bool):
        return isinstance(cell, (bool, np.bool_)) and bool(cell) == want
    return cell == want


def check_tables(rows_of, events, fmt):
    """rows_of(channel) -> list of dicts (column -> cell) read back; compared with every message."""
    for channel, mine in by_channel(events).items():
        rows = rows_of(channel)
        assert len(rows) == len(mine), channel
        for row, (ch, number, timestamp, m) in zip(rows, mine):
            want = expected_row(ch, number, timestamp, m)
            assert set(want) <= set(row), (fmt, channel, sorted(set(want) - set(row)))
            bad = {k: (row[k], w) for k, w in want.items() if not equal_cell(row[k], w)}
            assert not bad, (fmt, channel, number, bad)
            extra = {k: v for k, v in row.items() if k not in want}
            assert all(v is None or (isinstance(v, float) and math.isnan(v)) for v in extra.values()), extra


# ---- MCAP -----------------------------------------------------------------------------------------------
JSON_TYPES = {"int8_t": "integer", "int16_t": "integer", "int32_t": "integer", "int64_t": "integer",
              "byte": "integer", "boolean": "boolean", "string": "string", "double": "number", "float": "number"}


def check_schema(schema, cls, defs):
    """The JSON Schema of a type: an object with each field, typed as its LCM type."""
    assert schema["type"] == "object" and list(schema["properties"]) == list(cls.__slots__)
    assert set(schema["required"]) == set(cls.__slots__)
    for name, typename, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        prop = schema["properties"][name]
        for d in dims or []:
            assert prop["type"] == "array", name
            if isinstance(d, int):
                assert prop["minItems"] == prop["maxItems"] == d, name
            prop = prop["items"]
        if typename in JSON_TYPES:
            types = prop["type"] if isinstance(prop["type"], list) else [prop["type"]]
            assert JSON_TYPES[typename] in types, (name, prop)
        else:
            ref = prop["$ref"]
            assert ref == f"#/$defs/{typename}"
            nested = getattr(sys.modules[f"softarm.{typename.split('.')[1]}"], typename.split(".")[1])
            check_schema(defs[typename], nested, defs)


@pytest.fixture(scope="module")
def run_mcap(run_log, tmp_path_factory):
    """The run exported to MCAP, and what the command printed."""
    out = tmp_path_factory.mktemp("mcap") / "run.mcap"
    return out, export(run_log, "mcap", out)


def test_mcap_holds_every_message_with_its_utime_and_a_json_schema(run_log, run_mcap):
    jsonschema = pytest.importorskip("jsonschema")
    from mcap.reader import make_reader

    events, others = reference(run_log)
    assert set(by_channel(events)) == set(CHANNEL_TYPES), "the run's bus as docs/INTERFACES.md has it"
    out, done = run_mcap
    for channel in others:  # LCM_SELF_TEST (not a softarm type): skipped and said so
        assert f"skipped {channel}:" in done.stdout
    heard = defaultdict(list)
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()}
        assert topics == set(CHANNEL_TYPES) and len(summary.channels) == len(topics)
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            cls = CHANNEL_TYPES[channel.topic]
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            assert schema.name == f"softarm.{cls.__name__}"
            doc = json.loads(schema.data)
            assert doc["$schema"].startswith("https://json-schema.org/")
            check_schema(doc, cls, doc.get("$defs", {}))
            jsonschema.Draft202012Validator.check_schema(doc)  # a valid JSON Schema
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            heard[channel.topic].append((message.log_time, message.publish_time, message.sequence,
                                         json.loads(message.data)))
    for channel, mine in by_channel(events).items():
        assert len(heard[channel]) == len(mine), channel
        for (log_time, publish_time, sequence, doc), (_, number, timestamp, m) in zip(heard[channel], mine):
            assert log_time == m.utime * 1000 and publish_time == timestamp * 1000 and sequence == number
            assert same(doc, m), (channel, number)
    # A sim run's utimes are the simulated time: 0 .. 1.5 s
    status_times = [t for t, *_ in heard["SOFTARM_STATUS"]]
    assert 0 <= min(status_times) and 1.4e9 <= max(status_times) <= 1.6e9


def test_mcap_messages_validate_against_their_schema(run_mcap):
    jsonschema = pytest.importorskip("jsonschema")
    from mcap.reader import make_reader

    out, _ = run_mcap
    checked = defaultdict(int)
    with open(out, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if checked[channel.topic] < 20:
                jsonschema.validate(json.loads(message.data), json.loads(schema.data))
                checked[channel.topic] += 1
    assert set(checked) == set(CHANNEL_TYPES)


# ---- CSV and Parquet ------------------------------------------------------------------------------------
def test_csv_one_table_per_channel_value_for_value(run_log, tmp_path):
    import pandas as pd

    events, _ = reference(run_log)
    out = tmp_path / "csv"
    export(run_log, "csv", out)
    assert {p.name for p in out.iterdir()} == {f"{c}.csv" for c in CHANNEL_TYPES}
    columns = pd.read_csv(out / "SOFTARM_STATUS.csv", nrows=1).columns
    for name in ["q_1", "q_5", "q_ref_3", "tau_filtered_5", "p_1a", "p_5b", "x_x", "x_d_y", "n_par_x",
                 "contact_force_y", "channels_mocap_accepted", "channels_sim_clock_offset_max", "transitions"]:
        assert name in columns, name
    assert any(c.startswith("counter_") for c in columns)

    def rows(channel):
        frame = pd.read_csv(out / f"{channel}.csv")
        return [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
                for r in frame.to_dict("records")]
    check_tables(rows, events, "csv")


def test_parquet_one_table_per_channel_value_for_value(run_log, tmp_path):
    import pyarrow.parquet as pq

    events, _ = reference(run_log)
    out = tmp_path / "parquet"
    export(run_log, "parquet", out)
    assert {p.name for p in out.iterdir()} == {f"{c}.parquet" for c in CHANNEL_TYPES}
    table = pq.read_table(out / "SOFTARM_PLANT_STATE.parquet")
    assert str(table.schema.field("seq").type) == "int64" and str(table.schema.field("tip_theta").type) == "double"
    assert str(table.schema.field("in_contact").type) == "bool"
    status = pq.read_table(out / "SOFTARM_STATUS.parquet").schema
    assert str(status.field("state").type) == "int8" and str(status.field("fault_reason").type) == "string"
    check_tables(lambda channel: pq.read_table(out / f"{channel}.parquet").to_pylist(), events, "parquet")


# ---- a torn log, an unknown type, an --out that cannot be written -----------------------------------------
def test_torn_log_exports_what_was_readable_and_exits_2(run_log, tmp_path):
    import pandas as pd
    from mcap.reader import make_reader

    data = run_log.read_bytes()
    torn = tmp_path / "torn.lcmlog"
    torn.write_bytes(data[: len(data) // 2 + 7])  # mid-event, as a killed logger leaves it
    events, _ = reference(torn)
    counts = {c: len(e) for c, e in by_channel(events).items()}
    for fmt, out in (("csv", tmp_path / "csv"), ("mcap", tmp_path / "torn.mcap")):
        done = export(torn, fmt, out, check=False)
        assert done.returncode == 2, done.stdout + done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "torn at byte" in lines[0] and str(torn) in lines[0], done.stderr
        assert int(lines[0].split("torn at byte ")[1].split()[0]) < len(data) // 2 + 7
        if fmt == "csv":
            assert {c: len(pd.read_csv(out / f"{c}.csv")) for c in counts} == counts
        else:
            with open(out, "rb") as f:
                got = defaultdict(int)
                for _, channel, _ in make_reader(f).iter_messages():
                    got[channel.topic] += 1
            assert dict(got) == counts


def test_a_tear_anywhere_in_an_event_is_found(run_log, tmp_path):
    """Every cut inside two events (sync word, header, channel, data) is a tear at the
    start of the cut event; a cut between events is none. LCM's reader alone misses a
    cut 1-3 bytes into an event (its tell() then points past them)."""
    from softarm.export.reader import LogReader

    data = run_log.read_bytes()
    starts, pos = [], 0
    while pos < len(data):  # the event boundaries, from the format (lcm/eventlog.c)
        starts.append(pos)
        channel_len, data_len = (int.from_bytes(data[pos + k:pos + k + 4], "big") for k in (20, 24))
        pos += 28 + channel_len + data_len
    assert pos == len(data)
    k = len(starts) // 2
    for cut in range(starts[k], starts[k + 2] + 1):
        torn = tmp_path / "torn.lcmlog"
        torn.write_bytes(data[:cut])
        reader = LogReader(str(torn))
        read = sum(1 for _ in reader.events())
        if cut in starts:
            assert reader.torn_at is None and reader.events_read == starts.index(cut), cut
        else:
            start = max(s for s in starts if s <= cut)
            assert reader.torn_at == start and reader.events_read == starts.index(start), (cut, reader.torn_at)
        assert read <= reader.events_read


def test_unknown_type_is_skipped_and_reported(run_log, tmp_path):
    import pandas as pd

    mixed = tmp_path / "mixed.lcmlog"
    source, sink = lcm.EventLog(str(run_log), "r"), lcm.EventLog(str(mixed), "w", overwrite=True)
    kept = defaultdict(int)
    for k in range(400):
        event = source.read_next_event()
        sink.write_event(event.timestamp, event.channel, event.data)
        kept[event.channel] += event.channel in CHANNEL_TYPES
        if k % 100 == 0:
            sink.write_event(event.timestamp, "LAB_OTHER", b"\x01\x02\x03\x04\x05\x06\x07\x08 not ours")
    source.close()
    sink.close()
    done = export(mixed, "csv", tmp_path / "csv")
    assert "skipped LAB_OTHER: 4 events, unknown type" in done.stdout
    assert not (tmp_path / "csv" / "LAB_OTHER.csv").exists()
    for channel, n in kept.items():
        if n:
            assert len(pd.read_csv(tmp_path / "csv" / f"{channel}.csv")) == n


@pytest.mark.parametrize("fmt,out", [("mcap", "no/such/dir/x.mcap"), ("mcap", "a_file/x.mcap"), ("mcap", "."),
                                     ("csv", "a_file/tables"), ("parquet", "a_file")])
def test_out_that_cannot_be_written_is_one_line_before_any_work(tmp_path, fmt, out):
    # a torn log: had the export started, it would say so; it must stop at --out first
    log = tmp_path / "torn.lcmlog"
    log.write_bytes(b"\xed\xa1\xda\x01" + b"\x00" * 40)
    (tmp_path / "a_file").write_text("not a directory")
    done = subprocess.run([sys.executable, "-m", "softarm", "export", str(log), "--format", fmt, "--out", out],
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("softarm export: --out") and "torn" not in lines[0], done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "torn.lcmlog"]


def test_out_that_is_the_log_is_refused(tmp_path):
    log = tmp_path / "run.lcmlog"
    log.write_bytes(b"\xed\xa1\xda\x01" + b"\x00" * 40)
    done = subprocess.run([sys.executable, "-m", "softarm", "export", str(log), "--format", "mcap", "--out",
                           str(log)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.strip() == f"softarm export: --out {log}: is the log itself"
    assert log.read_bytes() == b"\xed\xa1\xda\x01" + b"\x00" * 40


def test_missing_log_is_one_line(tmp_path):
    done = subprocess.run([sys.executable, "-m", "softarm", "export", str(tmp_path / "none.lcmlog"), "--format",
                           "csv", "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.strip() == f"softarm export: {tmp_path / 'none.lcmlog'}: no such log file"
    assert not (tmp_path / "o").exists()


def test_non_finite_doubles_and_the_bridges_arrays(tmp_path):
    """A softarm-valves state whose read-back failed (actual = NaN, docs/VALVES.md), and a
    +inf: null in MCAP's JSON (valid under the schema), NaN/inf in Parquet, empty/inf in CSV;
    its per-valve words and counters as named columns."""
    jsonschema = pytest.importorskip("jsonschema")
    import pandas as pd
    import pyarrow.parquet as pq
    from mcap.reader import make_reader

    from softarm.lcmtypes import valve_state_t

    m = valve_state_t()
    m.utime, m.cycle, m.command_seq, m.num_chambers = 1_000_000, 7, -1, 2 * N
    m.requested = [float(k) for k in range(2 * N)]
    m.setpoints = [float("inf")] + [0.5] * (2 * N - 1)
    m.actual = [float("nan")] * (2 * N)
    m.limited = [k % 3 == 0 for k in range(2 * N)]
    m.num_valves, m.diagnostics = 2 * N, [-1] * (2 * N)
    m.status_word, m.last_error = -1, "connection refused"
    m.num_counters, m.counter_names, m.counter_values = 2, ["reconnects", "cycles_late"], [3, 0]
    log = tmp_path / "valves.lcmlog"
    sink = lcm.EventLog(str(log), "w", overwrite=True)
    sink.write_event(2_000_000, "SOFTARM_VALVE_STATE", m.encode())
    sink.close()
    export(log, "mcap", tmp_path / "v.mcap")
    with open(tmp_path / "v.mcap", "rb") as f:
        ((schema, channel, message),) = list(make_reader(f).iter_messages())
    doc = json.loads(message.data)
    jsonschema.validate(doc, json.loads(schema.data))
    assert doc["actual"] == [None] * (2 * N) and doc["setpoints"][0] is None and same(doc, m)
    assert message.log_time == 1_000_000_000 and message.publish_time == 2_000_000_000
    for fmt in ("csv", "parquet"):
        export(log, fmt, tmp_path / fmt)
    (row,) = pq.read_table(tmp_path / "parquet" / "SOFTARM_VALVE_STATE.parquet").to_pylist()
    (csv_row,) = pd.read_csv(tmp_path / "csv" / "SOFTARM_VALVE_STATE.csv").to_dict("records")
    for r in (row, csv_row):
        assert math.isnan(r["actual_1a"]) and math.isnan(r["actual_5b"]) and r["setpoints_1a"] == math.inf
        assert r["requested_3b"] == 5.0 and bool(r["limited_2b"]) and r["diagnostics_10"] == -1
        assert r["counter_reconnects"] == 3 and r["counter_cycles_late"] == 0 and r["last_error"] == "connection refused"
        assert "counter_names" not in r and "actual_11" not in r
