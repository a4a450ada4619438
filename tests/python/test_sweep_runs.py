"""softarm sweep's execution with real closed loops (the lockstep engine: the real
binaries over LCM, a network namespace per run): a local Dask cluster of two
worker processes gives the same rows as the serial run in this process (the
sim-clock lockstep is deterministic), two runs at once each in their own
namespace; a run that errors is a row with its error, the others go on; the
table reads back with pandas with the documented columns."""

import numpy as np
import pandas as pd
import pytest

from harness_support import require_binaries
from sweep_support import I_Q, K_PLANT, short_study
from softarm.sweep import load_study, read_table, run_study
from softarm.sweep.plots import plot_study

# Per-run columns that say where and how fast it ran, not what it computed.
WHERE = ["wall_seconds", "worker"]


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    require_binaries()
    tmp = tmp_path_factory.mktemp("sweep")
    # The factor -1 makes the plant's stiffness negative: the plant's loader refuses
    # it when the run is prepared (on the worker), so those runs are error rows.
    study = load_study(short_study(tmp, {"grid": {I_Q: [0.0, 0.4], K_PLANT: {"scale": [1.0, -1.0]}}}))
    serial = run_study(study, tmp / "serial", serial=True, say=lambda _line: None)
    parallel = run_study(study, tmp / "parallel", workers=2, say=lambda _line: None)
    return study, serial, parallel


def test_parallel_rows_equal_serial_rows(tables):
    _, serial, parallel = tables
    a = read_table(serial.table).drop(columns=WHERE)
    b = read_table(parallel.table).drop(columns=WHERE)
    assert len(a) == len(b) == 4
    # An error names the run's directory, which is the study's own.
    a["error"] = a["error"].str.replace(str(serial.directory), "STUDY")
    b["error"] = b["error"].str.replace(str(parallel.directory), "STUDY")
    pd.testing.assert_frame_equal(a, b)
    # Each finished run's metric is a real one: E from the plant's true curvatures.
    ok = a[a["error"].isna()]
    assert len(ok) == 2 and (ok["metric:E"] > 0).all()
    # More integral gain, another E: the parameter reached the daemon.
    assert ok["metric:E"].iloc[0] != ok["metric:E"].iloc[1]


def test_two_worker_processes_ran_runs(tables):
    _, serial, parallel = tables
    workers = set(read_table(parallel.table)["worker"])
    assert len(workers) == 2
    assert set(read_table(serial.table)["worker"]).isdisjoint(workers)
    assert parallel.workers == 2


def test_a_run_that_errors_is_a_row(tables):
    _, _, parallel = tables
    t = read_table(parallel.table)
    bad = t[t["scale:" + K_PLANT] == -1.0]
    assert len(bad) == 2
    assert bad["error"].str.contains("stiffness").all(), list(bad["error"])
    assert (~bad["passed"]).all() and bad["metric:E"].isna().all()
    good = t[t["error"].isna()]
    assert len(good) == 2 and good["sim_seconds"].ge(1.4).all()


def test_the_table_reads_back_with_pandas(tables):
    study, _, parallel = tables
    t = pd.read_parquet(parallel.table)
    assert list(t["run"]) == [0, 1, 2, 3]
    assert list(t.columns) == ["run", "scenario_run", f"param:{I_Q}", f"param:{K_PLANT}", f"scale:{K_PLANT}",
                               "seed", "metric:E", "metric:rms", "metric:faults", "check:E [rad]", "passed",
                               "wall_seconds", "sim_seconds", "worker", "error"]
    assert list(t[f"param:{I_Q}"]) == [0.0, 0.0, 0.4, 0.4]
    # Vectors are lists in the table: the stiffness applied, the RMS per segment.
    np.testing.assert_allclose(np.stack(t[f"param:{K_PLANT}"]), np.outer([1, -1, 1, -1], [0.48] * 5))
    assert len(t["metric:rms"].dropna().iloc[0]) == 5
    assert (t["scenario_run"] == "with_integral").all() and (t["seed"] == 1).all()
    good = t[t["error"].isna()]
    assert (good["check:E [rad]"] == (good["metric:E"] <= 0.05)).all()
    assert (good["passed"] == good["check:E [rad]"]).all()


def test_plots(tables, tmp_path):
    study, _, parallel = tables
    written = plot_study(read_table(parallel.table), study.parameters(), study.metrics, tmp_path)
    assert sorted(p.name for p in written) == ["metric_E.png", "pass_rate.png"]
    for p in written:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_collectable_metrics_are_the_harness_metrics(tables):
    """softarm.sweep.study.METRICS names what the harness's evaluation of a run gives."""
    import json

    from softarm.sweep.study import METRICS

    _, serial, _ = tables
    metrics = json.loads((serial.directory / "runs" / "00000" / "with_integral" / "metrics.json").read_text())
    assert set(METRICS["curvature"]) <= set(metrics)
    # Evaluated: the run's logs are gone (no --keep-logs), its configs stay.
    run = serial.directory / "runs" / "00000" / "with_integral"
    assert not list(run.glob("*.lcmlog")) and (run / "controller.yaml").is_file()


def test_in_process_rows_equal_lockstep_rows(tables, tmp_path):
    """The default engine (softarm.closed_loop, bit-identical to the lockstep) gives the
    lockstep's metrics and checks, and the same runs fail."""
    from softarm.sweep.engines import in_process_available

    if not in_process_available():
        pytest.skip("softarm.closed_loop is not in this build")
    study, serial, _ = tables
    study.engine = "in_process"
    try:
        in_process = run_study(study, tmp_path / "in_process", serial=True, say=lambda _line: None)
    finally:
        study.engine = "lockstep"
    a = read_table(serial.table)
    b = read_table(in_process.table)
    compared = [c for c in a.columns if c.startswith(("param:", "scale:", "metric:", "check:"))]
    compared += ["run", "seed", "passed"]
    pd.testing.assert_frame_equal(a[compared], b[compared])
    assert list(a["error"].isna()) == list(b["error"].isna())
