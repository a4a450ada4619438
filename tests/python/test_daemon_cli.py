"""softarm-controller's command line and config handling (issue 5, items 1 and 6).

No LCM here: a bad config or --print-config ends the daemon before it opens
LCM. Every config error must be exactly one line on stderr naming the dotted
key, exit code 2; --print-config prints the effective config, defaults
included, as YAML that loads again (by the daemon and by the core's loader
through the bindings) and prints the same again.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import softarm
from daemon_support import CONTROLLER_CONFIG, REPO_ROOT, controller_binary


def run(*args, timeout=10.0):
    return subprocess.run([controller_binary(), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture
def config_dir(tmp_path):
    """A copy of the shipped config/ files (controller.yaml finds robot.yaml next to it)."""
    for name in ("controller.yaml", "robot.yaml"):
        shutil.copy(REPO_ROOT / "config" / name, tmp_path / name)
    return tmp_path


def edited(config_dir: Path, old: str, new: str, name="bad.yaml") -> Path:
    text = (config_dir / "controller.yaml").read_text()
    assert text.count(old) == 1, f"{old!r} must occur once in config/controller.yaml"
    path = config_dir / name
    path.write_text(text.replace(old, new))
    return path


# (replace this, by this) -> the key the error must name
BAD_CONFIGS = [
    pytest.param("  rate: 1000.0", "  rate: 1000.0\n  colour: red", "controller.colour", id="unknown-key"),
    pytest.param("  status_rate: 50.0", "  # no status_rate", "controller.status_rate", id="missing-key"),
    pytest.param("body_ids: [-1, 1, 2, 3, 4, 5]", "body_ids: [-1, 1, 2]",
                 "controller.estimator.body_ids", id="wrong-size"),
    pytest.param("mocap_timeout: 0.05", "mocap_timeout: -1.0", "controller.safety.mocap_timeout",
                 id="out-of-range"),
    pytest.param("p_max: 150.0", "p_max: lots", "controller.actuation.p_max", id="not-a-number"),
    pytest.param("action: vent", "action: explode", "controller.safety.action", id="bad-choice"),
    pytest.param("robot_file: robot.yaml", "robot_file: robot.yaml\nlcm:\n  url: udpm://239.255.76.67:7667\n"
                 "  ttl: 0", "lcm.ttl", id="lcm-unknown-key"),
    pytest.param("robot_file: robot.yaml", "robot_file: robot.yaml\nlcm:\n  url: not-a-url",
                 "lcm.url", id="lcm-bad-url"),
    pytest.param("robot_file: robot.yaml", "robot_file: robot.yaml\nlcm:\n  channel_prefix: 'SOFT ARM'",
                 "lcm.channel_prefix", id="lcm-bad-prefix"),
]


@pytest.mark.parametrize("old, new, key", BAD_CONFIGS)
def test_bad_config_exits_2_with_one_line_naming_the_key(config_dir, old, new, key):
    path = edited(config_dir, old, new)
    done = run("--config", path, "--clock", "sim")
    assert done.returncode == 2, done
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    # "softarm-controller: <file>: <key>: <problem>"
    assert re.match(rf"softarm-controller: {re.escape(str(path))}: {re.escape(key)}: \S", lines[0]), lines[0]
    assert done.stdout == ""


def test_missing_file_and_bad_command_line(config_dir):
    done = run("--config", config_dir / "nowhere.yaml")
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1, done
    assert "nowhere.yaml" in done.stderr
    for args, needle in [(["--clock", "sometimes"], "--clock"), (["--rt-priority", "0"], "--rt-priority"),
                         (["--lcm-url", "nonsense"], "--lcm-url"), (["--frobnicate"], "frobnicate")]:
        done = run("--config", config_dir / "controller.yaml", *args)
        assert done.returncode == 2, (args, done)
        assert len(done.stderr.splitlines()) == 1 and needle in done.stderr, (args, done.stderr)
    done = run()
    assert done.returncode == 2 and "--config" in done.stderr
    done = run("--help")
    assert done.returncode == 0 and "--print-config" in done.stdout


def test_print_config_round_trips(config_dir, tmp_path):
    first = run("--config", config_dir / "controller.yaml", "--print-config")
    assert first.returncode == 0, first
    assert first.stderr == ""
    text = first.stdout
    # The defaults of keys the shipped file leaves out are printed too.
    for key in ("approach_delta:", "distance_off:", "contact_timeout:", "lcm:", "channel_prefix:",
                "inertias:", "null_space:"):
        assert key in text, key
    printed = tmp_path / "printed.yaml"
    printed.write_text(text)
    again = run("--config", printed, "--print-config")
    assert again.returncode == 0, again
    # Same document but for the header comment naming the source file.
    body = lambda s: [line for line in s.splitlines() if not line.startswith("#")]  # noqa: E731
    assert body(again.stdout) == body(text)
    # The core's loader (through the bindings) accepts it and reads the same arm.
    original = softarm.Controller(str(config_dir / "controller.yaml"))
    reloaded = softarm.Controller(str(printed))
    assert reloaded.n == original.n == 5
    assert reloaded.surfaces == original.surfaces
    np.testing.assert_array_equal(reloaded.actuator_gain, original.actuator_gain)
    assert reloaded.period == original.period


def test_print_config_prints_every_key_the_loaders_know(config_dir):
    """Drift guard: a key added to a loader (its rejectUnknownKeys list) must be printed too,
    or --print-config would silently drop a setting."""
    sources = [REPO_ROOT / "cpp" / "src" / name for name in (
        "controller_config.cpp", "impedance_config.cpp", "mocap_estimator_config.cpp",
        "actuation_config.cpp", "robot_config.cpp")] + [REPO_ROOT / "cpp/apps/common/lcm_config.cpp"]
    known = set()
    for path in sources:
        for group in re.findall(r"rejectUnknownKeys\(\s*\{([^}]*)\}", path.read_text()):
            known.update(re.findall(r'"([A-Za-z0-9_]+)"', group))
    assert {"mocap_timeout", "settle_time", "channel_prefix", "omega_n"} <= known, "parsing the sources failed"
    printed = run("--config", config_dir / "controller.yaml", "--print-config").stdout
    keys = set(re.findall(r"^\s*(?:- )?([A-Za-z0-9_]+):", printed, flags=re.M))
    # Not printed by design: robot_file (the robot is written inline) and the
    # primitives' keys of surface types the shipped config does not use.
    by_design = {"robot_file", "points"}
    assert known - by_design <= keys, sorted(known - by_design - keys)


def test_print_config_round_trips_a_polyline_and_an_inline_robot(config_dir, tmp_path):
    first = run("--config", edited(config_dir, "surfaces:\n", "surfaces:\n  - name: steps\n    type: polyline\n"
                                   "    points: [[0.6, 0.3], [0.4, 0.3], [0.4, 0.2]]\n", "poly.yaml"),
                "--print-config")
    assert first.returncode == 0, first
    assert "type: polyline" in first.stdout and "points: [[0.6, 0.3], [0.4, 0.3], [0.4, 0.2]]" in first.stdout
    assert "robot_file" not in first.stdout and "segments: 5" in first.stdout
    printed = tmp_path / "printed.yaml"
    printed.write_text(first.stdout)
    again = run("--config", printed, "--print-config")
    assert again.returncode == 0, again
    body = lambda s: [line for line in s.splitlines() if not line.startswith("#")]  # noqa: E731
    assert body(again.stdout) == body(first.stdout)
    assert "steps" in softarm.Controller(str(printed)).surfaces


def test_print_config_shows_command_line_overrides(config_dir):
    url = "udpm://239.255.76.99:7999?ttl=0"
    done = run("--config", config_dir / "controller.yaml", "--lcm-url", url, "--print-config")
    assert done.returncode == 0, done
    assert f'url: "{url}"' in done.stdout


def test_shipped_unit_file():
    unit = (REPO_ROOT / "config" / "softarm-controller.service").read_text()
    settings = {}
    for line in unit.splitlines():
        if "=" in line and not line.lstrip().startswith("#"):
            k, v = line.split("=", 1)
            settings[k.strip()] = v.strip()
    assert settings["Type"] == "notify"
    assert settings["Restart"] == "on-failure"
    assert float(settings["WatchdogSec"]) > 0
    assert "LimitRTPRIO" in settings and "LimitMEMLOCK" in settings
    exec_start = settings["ExecStart"].split()
    assert exec_start[0].endswith("/bin/softarm-controller")
    config = exec_start[exec_start.index("--config") + 1]
    assert config.endswith("/etc/softarm/controller.yaml")
