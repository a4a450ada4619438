"""The hardened systemd units, installed (issue 14, Deliver 1; SPEC 13).

- `cmake --install` into a temporary prefix puts the three units, the shared
  hardening drop-in (softarm-.service.d/10-hardening.conf) and the sysusers.d
  entry there; `systemd-analyze security --offline=yes` rates every installed
  unit (with its drop-in) <= 2.5 "OK", and `systemd-analyze verify` has nothing
  to say about any of them.
- `--prefix /usr` (as the .deb): configs in /etc/softarm, units in
  /lib/systemd/system, the user in /usr/lib/sysusers.d; an edited config is
  never overwritten by a second install (the shipped one lands beside it as .new).
- the hardened daemon still gets SCHED_FIFO and mlockall with no capability:
  run as an unprivileged user, no-new-privs, an empty bounding set, with only
  the unit's LimitRTPRIO/LimitMEMLOCK (prlimit), it runs its loop under
  SCHED_FIFO at the unit's priority with its memory locked (/proc/PID/sched,
  /proc/PID/status VmLck); skipped, naming why, where this process cannot raise
  a hard rlimit to the unit's values (no CAP_SYS_RESOURCE). The seccomp filter itself is not applied here (no
  systemd as PID 1): the filter's resolved allow list is checked to contain the
  calls the real-time set-up makes.
"""

from __future__ import annotations

import filecmp
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from install_support import (EXPOSURE_TARGET, UNITS, cmake_install, exposure, systemd_analyze,
                             unit_settings, verify)
from lcm_netns import REPO_ROOT, build_dir, netns  # noqa: F401 (fixture)


def installable_build() -> Path:
    build = build_dir()
    if not (build / "CMakeCache.txt").is_file() or not (build / "softarm-controller").is_file():
        pytest.skip(f"{build} is not a CMake build with the apps")
    return build


@pytest.fixture(scope="module")
def prefix():
    """The build installed into a temporary prefix (the units name its real paths)."""
    build = installable_build()
    # World-readable: the unprivileged daemon below reads the installed configs.
    directory = Path(tempfile.mkdtemp(prefix="softarm-services-"))
    os.chmod(directory, 0o755)
    try:
        cmake_install(build, str(directory / "p"))
        # softarm-mocap is the Python package's console script, pip's entry point.
        entry = Path(sys.executable).parent / "softarm-mocap"
        if entry.is_file():
            shutil.copy(entry, directory / "p/bin/softarm-mocap")
        yield directory / "p"
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def installed_unit(prefix: Path, unit: str) -> Path:
    return prefix / "lib/systemd/system" / unit


@pytest.mark.parametrize("unit", UNITS)
def test_installed_unit_is_rated_ok(prefix, unit):
    score, rating, report = exposure(installed_unit(prefix, unit))
    assert score <= EXPOSURE_TARGET, report
    assert rating == "OK", report
    # The drop-in is what is rated: the unit alone names no user.
    assert "✓ User=/DynamicUser=" in report, report
    # SCHED_FIFO must stay available: realtime is the one thing not restricted.
    assert "✗ RestrictRealtime=" in report, report


def test_unit_alone_without_the_drop_in_is_not(prefix, tmp_path):
    """Independent check that the rating above comes from the shared drop-in."""
    shutil.copy(installed_unit(prefix, "softarm-controller.service"), tmp_path)
    score, _, report = exposure(tmp_path / "softarm-controller.service")
    assert score > 5.0, report


@pytest.mark.parametrize("unit", UNITS)
def test_installed_unit_verifies_clean(prefix, unit):
    path = installed_unit(prefix, unit)
    exec_start = unit_settings(path.read_text())["ExecStart"][0].split()[0]
    if not os.access(exec_start, os.X_OK):
        pytest.skip(f"{exec_start} is not installed (softarm-mocap: pip's entry point not found)")
    done = verify(path)
    assert done.returncode == 0, done
    assert done.stdout.strip() == "" and done.stderr.strip() == "", done


def test_installed_units_and_user(prefix):
    dropin = prefix / "lib/systemd/system/softarm-.service.d/10-hardening.conf"
    hardening = unit_settings(dropin.read_text())
    assert hardening["User"] == ["softarm"]
    assert hardening["CapabilityBoundingSet"] == [""]
    assert hardening["RestartPreventExitStatus"] == ["2"]
    sysusers = (prefix / "lib/sysusers.d/softarm.conf").read_text()
    assert any(line.split()[:2] == ["u", "softarm"] for line in sysusers.splitlines()
               if not line.startswith("#") and line.strip())
    for unit in UNITS:
        settings = unit_settings(installed_unit(prefix, unit).read_text())
        argv = settings["ExecStart"][0].split()
        assert argv[0] == str(prefix / "bin" / unit.replace(".service", ""))
        config = argv[argv.index("--config") + 1]
        assert config.startswith(str(prefix / "etc/softarm") + "/") and Path(config).is_file(), config


def test_filter_allows_what_the_realtime_setup_calls():
    """The unit's SystemCallFilter= (@system-service minus @privileged) keeps
    sched_setscheduler and mlockall, as systemd itself resolves the sets."""
    def calls(group):
        done = subprocess.run([systemd_analyze(), "syscall-filter", "--no-pager", group],
                              capture_output=True, text=True)
        assert done.returncode == 0, done
        out, groups = set(), []
        for line in done.stdout.splitlines()[1:]:
            item = line.strip()
            if item.startswith("@"):
                groups.append(item)
            elif item and not item.startswith("#"):
                out.add(item)
        for g in groups:
            out |= calls(g)
        return out

    allowed = calls("@system-service") - calls("@privileged")
    for call in ("sched_setscheduler", "mlockall", "sched_getscheduler"):
        assert call in allowed, call


# ---- --prefix /usr, as the .deb ---------------------------------------------------------------
def test_prefix_usr_layout_and_edited_configs_are_kept(tmp_path):
    build = installable_build()
    cmake_install(build, "/usr", destdir=tmp_path)
    etc = tmp_path / "etc/softarm"
    for name in ("controller.yaml", "robot.yaml", "plant.yaml", "valves.yaml", "mocap.yaml"):
        assert filecmp.cmp(etc / name, REPO_ROOT / "config" / name, shallow=False), name
    assert not (tmp_path / "usr/etc").exists()
    for unit in UNITS:
        settings = unit_settings((tmp_path / "lib/systemd/system" / unit).read_text())
        argv = settings["ExecStart"][0].split()
        assert argv[0] == "/usr/bin/" + unit.replace(".service", "")
        assert argv[argv.index("--config") + 1].startswith("/etc/softarm/")
    assert (tmp_path / "lib/systemd/system/softarm-.service.d/10-hardening.conf").is_file()
    assert (tmp_path / "usr/lib/sysusers.d/softarm.conf").is_file()
    for name in ("softarm-controller", "softarm-valves", "softarm-plant", "softarm-recorder"):
        assert os.access(tmp_path / "usr/bin" / name, os.X_OK), name
    # The LCM types for other programs.
    lcm_files = sorted(p.name for p in (REPO_ROOT / "lcmtypes").glob("*.lcm"))
    assert sorted(p.name for p in (tmp_path / "usr/share/softarm/lcmtypes").glob("*.lcm")) == lcm_files
    headers = sorted(p.name for p in (tmp_path / "usr/include/softarm").glob("*.hpp"))
    assert headers == sorted(n.replace(".lcm", ".hpp") for n in lcm_files)
    if (build / "lcmtypes/softarm_lcmtypes.jar").is_file():
        assert (tmp_path / "usr/share/softarm/softarm_lcmtypes.jar").is_file()

    # The lab edits one config; a re-install keeps it and leaves the shipped one beside it.
    edited = etc / "controller.yaml"
    edited.write_text(edited.read_text() + "# edited by the lab\n")
    lab = edited.read_text()
    again = cmake_install(build, "/usr", destdir=tmp_path)
    assert edited.read_text() == lab
    assert filecmp.cmp(etc / "controller.yaml.new", REPO_ROOT / "config/controller.yaml", shallow=False)
    assert "Kept edited" in again.stdout, again.stdout
    assert not (etc / "robot.yaml.new").exists()  # unedited: nothing beside it


# ---- SCHED_FIFO and mlockall under the unit's limits --------------------------------------------
def limit_bytes(value: str) -> str:
    return "unlimited" if value == "infinity" else value


def test_hardened_daemon_gets_fifo_and_locked_memory(prefix, netns, tmp_path):  # noqa: F811
    setpriv, prlimit = shutil.which("setpriv"), shutil.which("prlimit")
    if os.geteuid() != 0 or setpriv is None or prlimit is None:
        pytest.skip("needs root, setpriv and prlimit to run the daemon as an unprivileged user")
    settings = unit_settings(installed_unit(prefix, "softarm-controller.service").read_text())
    argv = settings["ExecStart"][0].split()
    priority = int(argv[argv.index("--rt-priority") + 1])
    rtprio, memlock = settings["LimitRTPRIO"][0], limit_bytes(settings["LimitMEMLOCK"][0])
    assert "--lock-memory" in argv
    # systemd (as root, CAP_SYS_RESOURCE) raises the limits before exec; a test
    # process without that capability cannot raise a hard limit (a container's
    # hard RLIMIT_RTPRIO is often 0): then nothing here can stand in for systemd.
    tried = subprocess.run([prlimit, f"--rtprio={rtprio}", f"--memlock={memlock}", "--", "true"],
                           capture_output=True, text=True)
    if tried.returncode != 0:
        pytest.skip(f"cannot give a process the unit's LimitRTPRIO={rtprio}/LimitMEMLOCK={memlock} "
                    f"here (no CAP_SYS_RESOURCE?): {tried.stderr.strip()}")
    # The unit's user exists only where the package is installed: an unused uid
    # stands in for softarm (the limits and the missing capabilities are what matter).
    uid = 64_999
    command = [prlimit, f"--rtprio={rtprio}", f"--memlock={memlock}", "--",
               setpriv, "--reuid", str(uid), "--regid", str(uid), "--clear-groups",
               "--inh-caps", "-all", "--bounding-set", "-all", "--no-new-privs", "--", *argv]
    from daemon_support import Session  # the softarm package, for the bus; only here
    session = Session(tmp_path)
    try:
        proc = session.procs.start("daemon", command, extra_env={})
        session.wait(lambda: len(session.commands) > 100, 20.0, "ticks of the hardened daemon")
        status = Path(f"/proc/{proc.pid}/status").read_text()
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        assert fields["Uid"].split()[0] == str(uid), status
        assert fields["CapEff"].strip() == "0" * 16 and fields["CapBnd"].strip() == "0" * 16, status
        assert fields["NoNewPrivs"].strip() == "1", status
        assert int(fields["VmLck"].split()[0]) > 0, status
        assert int(fields["VmLck"].split()[0]) >= int(fields["VmRSS"].split()[0]) * 0.9, status
        # Every thread of the daemon (the loop's included) under SCHED_FIFO at the unit's priority.
        tasks = list(Path(f"/proc/{proc.pid}/task").iterdir())
        for task in tasks:
            sched = (task / "sched").read_text()
            policy = next(line for line in sched.splitlines() if line.startswith("policy"))
            assert policy.split(":")[1].strip() == "1", (task, sched)  # SCHED_FIFO
            stat = (task / "stat").read_text().rsplit(")", 1)[1].split()
            assert int(stat[37]) == priority, (task, stat)             # rt_priority
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(5.0) == 0, session.procs.describe()
        err = session.procs.stderr("daemon")
        assert "warning" not in err, err
    finally:
        session.close()
