"""Every program's bad input is one line, exit 2, no traceback; --version everywhere
prints the one project version; the daemon's start-up message is typed (issue 14,
Deliver item 5; SPEC 13).

The programs are the installed ones (`softarm`, `softarm-mocap` of the virtualenv)
and the built binaries, run as a lab user would; the cases are those the issue
lists ("Tried as a lab user would") and the ones found by trying every subcommand
with bad arguments and files.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
import yaml

import softarm
from harness_support import require_binaries, scenario_copy
from lcm_netns import REPO_ROOT, Bus, Processes, build_dir, find_binary, netns  # noqa: F401 (fixture)

BIN = Path(sys.executable).parent
BINARIES = ("softarm-controller", "softarm-plant", "softarm-recorder", "softarm-valves")


def softarm_cli(*args, timeout=120.0, cwd=None):
    return subprocess.run([str(BIN / "softarm"), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


def one_line_exit_2(done: subprocess.CompletedProcess, *must_name: str) -> str:
    """The verdict of every error case: exit 2, exactly one line on stderr naming the
    problem, no traceback. Returns the line."""
    what = f"exit {done.returncode}\nstdout: {done.stdout[-2000:]}\nstderr: {done.stderr[-4000:]}"
    assert done.returncode == 2, what
    assert "Traceback" not in done.stderr and "Traceback" not in done.stdout, what
    lines = done.stderr.splitlines()
    assert len(lines) == 1, what
    for word in must_name:
        assert word in lines[0], what
    return lines[0]


def project_version() -> str:
    """The independent reference: CMakeLists.txt's project(softarm VERSION ...)."""
    text = (REPO_ROOT / "CMakeLists.txt").read_text()
    return re.search(r"project\(softarm VERSION ([0-9][0-9.]*)", text).group(1)


# ---- logs to plot ------------------------------------------------------------------------
def write_log(path: Path, events) -> Path:
    import lcm

    log = lcm.EventLog(str(path), "w", overwrite=True)
    for utime, channel, data in events:
        log.write_event(utime, channel, data)
    log.close()
    return path


@pytest.fixture(scope="module")
def curvature_log(tmp_path_factory):
    """A real curvature run's log: a short copy of the shipped curvature scenario, one
    run, through the harness (plant + daemon, sim clock)."""
    require_binaries()
    tmp = tmp_path_factory.mktemp("curvature")

    def short(doc):
        doc.update(duration=2.0, acceptance={})
        doc["metrics"] = {"window": [0.5, 1.5]}
        doc["runs"] = doc["runs"][:1]

    path = scenario_copy(tmp, "curvature_tracking", short)
    done = softarm_cli("run", path, "--no-plots", "--out", tmp / "run", timeout=600)
    assert done.returncode in (0, 1), done.stderr[-3000:]
    logs = list((tmp / "run").rglob("curvature_tracking-*.lcmlog"))  # the bus log (not .plant, not tasks)
    logs = [p for p in logs if not p.name.endswith(".plant.lcmlog")]
    assert logs, list((tmp / "run").rglob("*"))
    return logs[0]


# ---- the cases -------------------------------------------------------------------
def test_plot_of_a_config_file_is_not_a_log():
    one_line_exit_2(softarm_cli("plot", REPO_ROOT / "config" / "robot.yaml"), "robot.yaml")


def test_plot_of_a_truncated_log(tmp_path):
    from softarm.controller_status_t import controller_status_t

    status = controller_status_t()
    whole = write_log(tmp_path / "whole.lcmlog",
                      [(1_000_000 + 20_000 * k, "SOFTARM_STATUS", status.encode()) for k in range(50)])
    torn = tmp_path / "torn.lcmlog"
    data = whole.read_bytes()
    torn.write_bytes(data[:len(data) - len(status.encode()) // 2])  # the last event cut mid-write
    one_line_exit_2(softarm_cli("plot", torn), "torn.lcmlog", "truncated")


def test_plot_of_a_log_without_the_daemon(tmp_path):
    log = write_log(tmp_path / "empty.lcmlog", [(1_000_000, "SOMETHING_ELSE", b"\x00")])
    one_line_exit_2(softarm_cli("plot", log), "empty.lcmlog", "SOFTARM_STATUS")


def test_plot_surface_of_a_curvature_log(curvature_log, tmp_path):
    one_line_exit_2(softarm_cli("plot", curvature_log, "--experiment", "surface", "--out", tmp_path / "plots"),
                    "IMPEDANCE")


def test_plot_of_the_run_directory_reads_its_bus_log_only(curvature_log, tmp_path):
    # The harness's tasks.lcmlog (the plant's input) sits beside the bus log; it is no run.
    done = softarm_cli("plot", curvature_log.parent, "--out", tmp_path / "plots")
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "plots" / "metrics.json").is_file()


def test_plot_of_a_missing_path(tmp_path):
    one_line_exit_2(softarm_cli("plot", tmp_path / "nothing.lcmlog"), "nothing.lcmlog")


def test_identify_checks_out_before_the_fit(tmp_path):
    # The log is a real record's: the fit would run for minutes; the check comes first.
    from softarm.plant_state_t import plant_state_t

    log = write_log(tmp_path / "record.lcmlog",
                    [(1_000_000 + 1000 * k, "SOFTARM_PLANT_STATE", plant_state_t().encode())
                     for k in range(10)])
    line = one_line_exit_2(softarm_cli("identify", log, "--out", "/nonexistent/x.yaml"),
                           "--out", "/nonexistent")
    assert "fit" not in line
    (tmp_path / "adir").mkdir()
    one_line_exit_2(softarm_cli("identify", log, "--out", tmp_path / "adir"), "--out", "directory")


def test_identify_excite_to_an_unwritable_place():
    one_line_exit_2(softarm_cli("identify", "--excite", "/nonexistent/p.csv", "--segments", "2"),
                    "--excite", "/nonexistent")


# ---- found by trying every subcommand ----------------------------------------------------
BAD_ARGUMENTS = [
    pytest.param([], "command", id="no-subcommand"),
    pytest.param(["frobnicate"], "frobnicate", id="unknown-subcommand"),
    pytest.param(["plot"], "log", id="plot-without-log"),
    pytest.param(["plot", "x.lcmlog", "--experiment", "juggling"], "juggling", id="plot-bad-experiment"),
    pytest.param(["plot", "x.lcmlog", "--window", "1"], "--window", id="plot-half-window"),
    pytest.param(["run"], "scenario", id="run-without-scenario"),
    pytest.param(["run", "no_such_scenario"], "no_such_scenario", id="run-unknown-scenario"),
    pytest.param(["run", "curvature_tracking", "--network", "wifi"], "wifi", id="run-bad-network"),
    pytest.param(["run", "curvature_tracking", "--run", "nope"], "nope", id="run-unknown-run"),
    pytest.param(["run", "curvature_tracking", "--hardware"], "--lcm-url", id="hardware-without-url"),
    pytest.param(["run", "curvature_tracking", "--out", "/proc/softarm-run"], "--out", id="run-out-unwritable"),
    pytest.param(["demo", "--out", "/proc/softarm-demo"], "--out", id="demo-out-unwritable"),
    pytest.param(["plot", str(REPO_ROOT / "config" / "robot.yaml"), "--out", "/proc/plots"], "--out",
                 id="plot-out-unwritable"),
    pytest.param(["identify"], "LOG", id="identify-nothing"),
    pytest.param(["identify", "/nonexistent/record.lcmlog"], "record.lcmlog", id="identify-missing-log"),
    pytest.param(["identify", "--excite", "p.csv", "--segments", "two"], "two", id="identify-bad-int"),
    pytest.param(["identify", "--excite", "p.csv", "--config", "/nonexistent/robot.yaml"], "robot.yaml",
                 id="identify-missing-config"),
    pytest.param(["bench", "--out", "/nonexistent/deeper/b.md", "--update-docs"], "--update-docs",
                 id="bench-out-and-update-docs"),
    pytest.param(["bench", "--duration", "soon"], "soon", id="bench-bad-duration"),
    pytest.param(["task"], None, id="task-without-mode"),
    pytest.param(["status", "--lcm-url", "not-a-url"], None, id="status-bad-url"),
    pytest.param(["emulate-valves"], None, id="emulate-without-config"),
    pytest.param(["emulate-valves", "--config", "/nonexistent/emulator.yaml"], "emulator.yaml",
                 id="emulate-missing-config"),
    pytest.param(["emulate-valves", "--config", str(REPO_ROOT / "config" / "robot.yaml")], None,
                 id="emulate-wrong-config"),
    pytest.param(["estop", "--lcm-url", "not-a-url"], None, id="estop-bad-url"),
    pytest.param(["mocap-zero", "--config", "/nonexistent/mocap.yaml"], "mocap.yaml", id="mocap-zero-missing"),
    pytest.param(["commission", "--config", "/nonexistent/controller.yaml"], None, id="commission-missing"),
]


@pytest.mark.parametrize("args, named", BAD_ARGUMENTS)
def test_bad_arguments_are_one_line(args, named, tmp_path):
    done = softarm_cli(*args, timeout=60, cwd=tmp_path)
    one_line_exit_2(done, *([named] if named else []))


def test_bench_refuses_an_unwritable_out_before_measuring():
    one_line_exit_2(softarm_cli("bench", "--quick", "--out", "/proc/softarm/b.md"), "--out", "/proc")


def test_mocap_bridge_bad_input(tmp_path):
    run = lambda *a: subprocess.run([str(BIN / "softarm-mocap"), *map(str, a)],  # noqa: E731
                                    capture_output=True, text=True, timeout=60)
    one_line_exit_2(run(), "--config")
    one_line_exit_2(run("--config", tmp_path / "none.yaml"), "none.yaml")
    one_line_exit_2(run("--config", REPO_ROOT / "config" / "robot.yaml"), "robot.yaml")
    one_line_exit_2(run("--config", REPO_ROOT / "config" / "mocap.yaml", "--colour"), "--colour")


BINARY_CASES = [
    pytest.param([], "--config", id="no-config"),
    pytest.param(["--config"], "--config", id="config-without-value"),
    pytest.param(["--config", "/nonexistent/x.yaml"], "x.yaml", id="missing-config"),
    pytest.param(["--config", "{robot}"], None, id="wrong-config"),
    pytest.param(["--config", "{robot}", "--frobnicate"], "frobnicate", id="unknown-option"),
]


@pytest.mark.parametrize("name", [n for n in BINARIES if n != "softarm-recorder"])
@pytest.mark.parametrize("args, named", BINARY_CASES)
def test_binaries_bad_input_is_one_line(name, args, named):
    argv = [find_binary(name)] + [a.format(robot=REPO_ROOT / "config" / "robot.yaml") for a in args]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    line = one_line_exit_2(done, *([named] if named else []))
    assert line.startswith(f"{name}: "), line


def test_recorder_bad_input_is_one_line(tmp_path):
    recorder = find_binary("softarm-recorder")
    for argv in ([], ["--output"], ["--output", tmp_path / "x.lcmlog", "--frobnicate"]):
        done = subprocess.run([recorder, *map(str, argv)], capture_output=True, text=True, timeout=60)
        assert one_line_exit_2(done).startswith("softarm-recorder: ")


# ---- --version ---------------------------------------------------------------------------
def test_version_is_the_same_everywhere():
    version = project_version()
    assert softarm.__version__ == version
    programs = [[str(BIN / "softarm")], [str(BIN / "softarm-mocap")]]
    programs += [[find_binary(name)] for name in BINARIES]
    for argv in programs:
        done = subprocess.run(argv + ["--version"], capture_output=True, text=True, timeout=60)
        name = Path(argv[0]).name
        assert done.returncode == 0, (name, done.stderr)
        assert done.stdout.strip() == f"{name} {version}", (name, done.stdout, done.stderr)


# ---- the typed start-up message ----------------------------------------------------------
def test_startup_message_decodes(netns, tmp_path):
    import lcm
    from softarm.controller_startup_t import controller_startup_t

    config = REPO_ROOT / "config" / "controller.yaml"
    procs = Processes(tmp_path)
    bus = Bus(netns)
    live = bus.collect("SOFTARM_CONTROLLER_STARTUP")
    log = tmp_path / "bus.lcmlog"
    try:
        recorder = procs.start("recorder", [find_binary("softarm-recorder"), "--lcm-url", netns,
                                            "--output", str(log)])
        assert bus.wait_until(lambda: "recording" in procs.stderr("recorder"), timeout=60,
                              alive=lambda: recorder.poll() is None), procs.describe()
        controller = procs.start("controller", [find_binary("softarm-controller"), "--config", str(config),
                                                "--lcm-url", netns])
        assert bus.wait_until(lambda: live, timeout=60, alive=lambda: controller.poll() is None), \
            procs.describe()
        assert procs.stop("controller") == 0, procs.describe()
        assert procs.stop("recorder") == 0, procs.describe()  # handles what it received, closes the log
    finally:
        procs.stop_all()
        bus.close()

    m = controller_startup_t.decode(live[0])  # the generated type's fingerprint check included
    assert m.version == project_version()
    assert Path(m.config_path) == config.resolve()
    assert m.config_hash == softarm.config_hash(str(config))
    assert m.rate == yaml.safe_load(config.read_text())["controller"]["rate"]
    assert m.clock_mode == "wall"
    assert m.host == os.uname().nodename
    assert m.pid == controller.pid
    assert abs(m.utime / 1e6 - time.time()) < 600  # a realtime stamp, not a monotonic one

    # The recorder's log: lcm's EventLog reads it and the type decodes it.
    events = [e for e in lcm.EventLog(str(log), "r") if e.channel == "SOFTARM_CONTROLLER_STARTUP"]
    assert len(events) == 1
    assert controller_startup_t.decode(events[0].data).config_hash == m.config_hash


def test_lcm_spy_jar_has_the_startup_type():
    jar = softarm.lcmtypes.JAR if softarm.lcmtypes.JAR.is_file() else build_dir() / "lcmtypes" / \
        "softarm_lcmtypes.jar"
    if not jar.is_file():
        pytest.skip(f"{jar}: no Java types jar (SOFTARM_BUILD_LCM_JAVA off)")
    assert "softarm/controller_startup_t.class" in zipfile.ZipFile(jar).namelist()


def test_bench_report_default_path_and_update_docs(tmp_path):
    import argparse

    from softarm.bench import output as bench_output
    from softarm.paths import repo_root

    parser = argparse.ArgumentParser()
    bench_output.add_arguments(parser)
    default = bench_output.resolve(parser.parse_args([]))
    assert default.parent.parent == repo_root() / "runs" and default.name == "BENCHMARKS.md"
    assert not default.parent.exists()  # checked, not made
    assert bench_output.resolve(parser.parse_args(["--update-docs"])) == repo_root() / "docs" / "BENCHMARKS.md"
    mine = tmp_path / "deeper" / "b.md"
    assert bench_output.resolve(parser.parse_args(["--out", str(mine)])) == mine

