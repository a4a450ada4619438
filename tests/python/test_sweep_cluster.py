"""`softarm sweep` as a user runs it: against a real Dask distributed cluster
started with Dask's own commands (`dask scheduler`, two `dask worker`
processes, on 127.0.0.1 with ports of their own), and Ctrl-C (SIGINT to the
`softarm sweep` process) in the middle of a study keeps the finished rows."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from harness_support import require_binaries
from sweep_support import I_Q, short_study

DASK = Path(sys.executable).with_name("dask")


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)  # dask's commands close cleanly on SIGINT
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """(scheduler address, the workers' pids): started with Dask's CLI entry points."""
    require_binaries()
    if not DASK.is_file():
        pytest.skip(f"{DASK}: no dask command (pip install 'dask[distributed]')")
    tmp = tmp_path_factory.mktemp("dask")
    scheduler_file = tmp / "scheduler.json"
    logs = []
    started = []

    def start(args, name):
        log = open(tmp / f"{name}.log", "w")
        logs.append(log)
        p = subprocess.Popen([str(DASK), *args], stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        started.append(p)
        return p

    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
               "--scheduler-file", str(scheduler_file)], "scheduler")
        deadline = time.monotonic() + 120
        while not scheduler_file.is_file() or not scheduler_file.read_text().strip():
            assert time.monotonic() < deadline, (tmp / "scheduler.log").read_text()
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = [start(["worker", "--scheduler-file", str(scheduler_file), "--host", "127.0.0.1",
                          "--nthreads", "1", "--nworkers", "1", "--no-dashboard", "--no-nanny"], f"worker{k}")
                   for k in range(2)]
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
        yield address, {p.pid for p in workers}, tmp
    finally:
        for p in reversed(started):
            _stop(p)
        for log in logs:
            log.close()


def _sweep(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "softarm", "sweep", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def test_a_study_on_a_separately_started_cluster(cluster, tmp_path):
    address, worker_pids, _ = cluster
    study = short_study(tmp_path, {"grid": {I_Q: [0.0, 0.2]}, "seeds": [1, 2]})
    out = tmp_path / "out"
    p = _sweep(str(study), "--scheduler", address, "--out", str(out))
    stdout, stderr = p.communicate(timeout=600)
    assert p.returncode == 0, stderr
    assert f"dask: {address}, 2 worker(s)" in stdout
    t = pd.read_parquet(out / "results.parquet")
    assert len(t) == 4 and t["error"].isna().all(), t["error"].tolist()
    assert list(t["seed"]) == [1, 2, 1, 2] and list(t[f"param:{I_Q}"]) == [0.0, 0.0, 0.2, 0.2]
    # The runs ran in the cluster's worker processes, not in the sweep's.
    pids = {int(w.rsplit(":", 1)[1]) for w in t["worker"]}
    assert pids <= worker_pids and p.pid not in pids
    # Both workers ran lockstep runs (each in a network namespace of its own, side by side).
    assert len(pids) == 2
    # Progress on stderr: runs done of the total.
    assert re.search(r"4/4 runs", stderr)
    assert sorted(f.name for f in (out / "plots").iterdir()) == ["metric_E.png", "pass_rate.png"]
    assert (out / "study.yaml").read_text() == study.read_text()


def test_ctrl_c_keeps_the_finished_rows(tmp_path):
    require_binaries()
    # Eight runs one after another (one local worker): Ctrl-C after the first finished.
    study = short_study(tmp_path, {"seeds": {"count": 8}})
    out = tmp_path / "out"
    p = _sweep(str(study), "--workers", "1", "--out", str(out))
    done_at_signal = 0
    stderr_lines = []
    try:
        for line in p.stderr:  # not a terminal: one line per finished run
            stderr_lines.append(line)
            m = re.search(r"(\d+)/8 runs", line)
            if m and int(m.group(1)) >= 1:
                done_at_signal = int(m.group(1))
                os.kill(p.pid, signal.SIGINT)
                break
        rest_out, rest_err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    stderr = "".join(stderr_lines) + rest_err
    assert done_at_signal >= 1, stderr
    assert p.returncode == 130, stderr
    assert "interrupted" in stderr
    t = pd.read_parquet(out / "results.parquet")
    assert done_at_signal <= len(t) < 8, (len(t), stderr)
    assert t["error"].isna().all() and (t["metric:E"] > 0).all()
    assert list(t["seed"]) == sorted(t["seed"]) and set(t["seed"]) <= set(range(1, 9))
