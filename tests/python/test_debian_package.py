"""The Debian package, installed in a clean Debian 12 root (issue 14, Deliver 2).

`bash scripts/package.sh` builds dist/softarm_<version>_amd64.deb; the root is
a debootstrap'd bookworm (minbase), made once by scripts/debian_root.sh and
cached outside the repo (/var/cache/softarm/debian12-root; the first run
downloads it, a few minutes), copied per test module so the cache stays clean.
As an admin would, in the root: `apt-get install ./softarm_*.deb` resolves the
dependencies from the Debian registry, the daemons run and print the installed
config, the softarm user exists; with systemd installed too the units verify
and rate OK; an upgrade keeps an edited config (conffiles).

Needs root (chroot), debootstrap and the network to deb.debian.org; the root
tests run when the cached root exists or SOFTARM_TEST_DEBIAN_ROOT=1 (its first
download takes minutes), and are skipped, saying so, otherwise.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from install_support import EXPOSURE_TARGET, exposure, verify
from lcm_netns import REPO_ROOT, build_dir

APT_ENV = {"DEBIAN_FRONTEND": "noninteractive", "PATH": "/usr/sbin:/usr/bin:/sbin:/bin",
           "LC_ALL": "C"}


def run(argv, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in argv], capture_output=True, text=True, **kw)


def in_root(root: Path, *argv) -> subprocess.CompletedProcess:
    return run(["chroot", root, *argv], env=APT_ENV)


@pytest.fixture(scope="module")
def deb() -> Path:
    if shutil.which("dpkg-deb") is None or shutil.which("dpkg-shlibdeps") is None:
        pytest.skip("dpkg-dev is not installed")
    if not (build_dir() / "CMakeCache.txt").is_file():
        pytest.skip(f"{build_dir()} is not a CMake build")
    done = run(["bash", REPO_ROOT / "scripts/package.sh"], cwd=REPO_ROOT,
               env={**os.environ, "SOFTARM_BUILD_DIR": str(build_dir())})
    assert done.returncode == 0, done.stdout + done.stderr
    path = REPO_ROOT / done.stdout.strip().splitlines()[-1]
    assert re.fullmatch(r"softarm_\d+\.\d+\.\d+_amd64\.deb", path.name), path
    return path


CACHED_ROOT = Path(os.environ.get("SOFTARM_DEBIAN_ROOT", "/var/cache/softarm/debian12-root"))


@pytest.fixture(scope="module")
def debian_root(tmp_path_factory) -> Path:
    if os.geteuid() != 0 or shutil.which("debootstrap") is None:
        pytest.skip("needs root and debootstrap")
    # The first root is a 4-5 minute download of Debian: the suite makes it only
    # when asked (or when a cached one is there), so the default run stays short.
    if not (CACHED_ROOT / ".softarm-ready").exists() and os.environ.get("SOFTARM_TEST_DEBIAN_ROOT") != "1":
        pytest.skip(f"no cached Debian 12 root at {CACHED_ROOT}: run `bash scripts/debian_root.sh` once "
                    f"(or set SOFTARM_TEST_DEBIAN_ROOT=1) to install the package in a clean root")
    made = run(["bash", REPO_ROOT / "scripts/debian_root.sh"])
    assert made.returncode == 0, made.stderr[-3000:]
    cache = Path(made.stdout.strip().splitlines()[-1])
    root = tmp_path_factory.mktemp("debian") / "root"
    assert run(["cp", "-a", cache, root]).returncode == 0
    shutil.copy("/etc/resolv.conf", root / "etc/resolv.conf")
    return root


def control(deb: Path, field: str) -> str:
    return run(["dpkg-deb", "-f", deb, field]).stdout.strip()


def test_package_contents_and_conffiles(deb, tmp_path):
    listing = run(["dpkg-deb", "-c", deb]).stdout
    files = {line.split()[-1].lstrip(".") for line in listing.splitlines()}
    for name in ("softarm-controller", "softarm-valves", "softarm-plant", "softarm-recorder"):
        assert f"/usr/bin/{name}" in files, name
    configs = sorted(p.name for p in (REPO_ROOT / "config").glob("*.yaml"))
    for name in configs:
        assert f"/etc/softarm/{name}" in files, name
    for unit in ("softarm-controller.service", "softarm-valves.service", "softarm-mocap.service",
                 "softarm-.service.d/10-hardening.conf"):
        assert f"/lib/systemd/system/{unit}" in files, unit
    assert "/usr/lib/sysusers.d/softarm.conf" in files
    for lcm in (REPO_ROOT / "lcmtypes").glob("*.lcm"):
        assert f"/usr/share/softarm/lcmtypes/{lcm.name}" in files
        assert f"/usr/include/softarm/{lcm.stem}.hpp" in files
    assert "/usr/share/softarm/softarm_lcmtypes.jar" in files
    assert not any(f.startswith("/usr/etc") for f in files)
    run(["dpkg-deb", "-e", deb, tmp_path / "control"])
    conffiles = (tmp_path / "control/conffiles").read_text().split()
    assert sorted(conffiles) == sorted(f"/etc/softarm/{n}" for n in configs)


def test_depends_name_the_package_of_every_linked_library(deb, tmp_path):
    """Independent of dpkg-shlibdeps: each NEEDED soname of each binary, found on this
    (Debian 12) machine, belongs to a package that Depends: names."""
    depends = {d.strip().split()[0] for d in control(deb, "Depends").split(",")}
    run(["dpkg-deb", "-x", deb, tmp_path / "x"])
    owners = set()
    cache = run(["ldconfig", "-p"]).stdout
    for binary in (tmp_path / "x/usr/bin").iterdir():
        needed = re.findall(r"NEEDED\s+(\S+)", run(["objdump", "-p", binary]).stdout)
        assert needed, binary
        for soname in needed:
            found = re.search(rf"^\s*{re.escape(soname)} \(libc6,x86-64[^)]*\) => (\S+)", cache, re.M)
            assert found, soname
            owner = run(["dpkg", "-S", os.path.realpath(found.group(1))])
            if owner.returncode != 0:
                owner = run(["dpkg", "-S", found.group(1)])
            assert owner.returncode == 0, (soname, owner.stderr)
            owners.add(owner.stdout.split(":")[0])
    assert owners, "no libraries found"
    assert owners <= depends, (owners - depends, depends)
    for expected in ("liblcm1", "libmodbus5", "libyaml-cpp0.7"):
        assert expected in depends, depends


def test_apt_installs_it_in_a_clean_debian_root(deb, debian_root):
    root = debian_root
    assert not (root / "usr/bin/systemctl").exists(), "the cached root must be a bare one"
    shutil.copy(deb, root / "tmp" / deb.name)
    done = in_root(root, "apt-get", "install", "-y", "--no-install-recommends", f"/tmp/{deb.name}")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert in_root(root, "dpkg-query", "-W", "-f=${Status}", "softarm").stdout == "install ok installed"
    # The daemons run with the installed config.
    # (--version is another change of issue 14; where absent, --help.)
    helped = in_root(root, "softarm-controller", "--version")
    if helped.returncode != 0:
        helped = in_root(root, "softarm-controller", "--help")
    assert helped.returncode == 0, helped
    printed = in_root(root, "softarm-controller", "--config", "/etc/softarm/controller.yaml", "--print-config")
    assert printed.returncode == 0, printed
    assert "segments: 5" in printed.stdout
    for name in ("softarm-valves", "softarm-plant", "softarm-recorder"):
        assert in_root(root, name, "--help").returncode == 0, name
    # The postinst made the user (no systemd here: useradd, as sysusers.d says).
    user = in_root(root, "getent", "passwd", "softarm")
    assert user.returncode == 0 and user.stdout.split(":")[6].strip() == "/usr/sbin/nologin", user


def test_units_verify_in_the_root_with_systemd(deb, debian_root):
    root = debian_root
    if not (root / "usr/bin/softarm-controller").exists():
        pytest.skip("the package install test did not run")
    done = in_root(root, "apt-get", "install", "-y", "--no-install-recommends", "systemd")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    # softarm-mocap is not in the .deb (the Python package's script): its unit
    # verifies once the entry point is installed; the C++ daemons' units here.
    for unit in ("softarm-controller.service", "softarm-valves.service"):
        verified = verify(unit, root=root)
        assert verified.returncode == 0 and not (verified.stdout + verified.stderr).strip(), verified
        score, rating, report = exposure(unit, root=root)
        assert score <= EXPOSURE_TARGET and rating == "OK", report
    sysusers = in_root(root, "systemd-sysusers", "--dry-run", "softarm.conf")
    assert sysusers.returncode == 0, sysusers  # the entry parses; the user exists already


def test_upgrade_keeps_an_edited_config(deb, debian_root, tmp_path):
    root = debian_root
    if not (root / "usr/bin/softarm-controller").exists():
        pytest.skip("the package install test did not run")
    edited = root / "etc/softarm/controller.yaml"
    edited.write_text(edited.read_text() + "# edited by the lab\n")
    lab = edited.read_text()
    # A newer version whose shipped controller.yaml and robot.yaml changed.
    tree = tmp_path / "tree"
    assert run(["dpkg-deb", "-R", deb, tree]).returncode == 0
    for name in ("controller.yaml", "robot.yaml"):
        path = tree / "etc/softarm" / name
        path.write_text(path.read_text() + "# shipped by the next version\n")
    ctrl = tree / "DEBIAN/control"
    version = control(deb, "Version")
    ctrl.write_text(ctrl.read_text().replace(f"Version: {version}", f"Version: {version}+next1"))
    sums = tree / "DEBIAN/md5sums"
    if sums.exists():
        sums.unlink()
    newer = root / "tmp/softarm_next_amd64.deb"
    built = run(["dpkg-deb", "--root-owner-group", "-b", tree, newer])
    assert built.returncode == 0, built
    done = in_root(root, "apt-get", "install", "-y", "-o", "Dpkg::Options::=--force-confdef",
                   "-o", "Dpkg::Options::=--force-confold", "/tmp/softarm_next_amd64.deb")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert in_root(root, "dpkg-query", "-W", "-f=${Version}", "softarm").stdout == f"{version}+next1"
    assert edited.read_text() == lab                                   # the lab's edit kept
    assert (root / "etc/softarm/controller.yaml.dpkg-dist").read_text().endswith(
        "# shipped by the next version\n")                             # the new one beside it
    assert (root / "etc/softarm/robot.yaml").read_text().endswith(
        "# shipped by the next version\n")                             # unedited: upgraded
