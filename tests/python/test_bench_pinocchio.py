"""The Pinocchio reference of `softarm bench` (issue 15).

With Pinocchio built (build/softarm_pinocchio_bench: the pin wheel from
python/requirements-pinocchio.txt was installed when build/ was configured):
the real binary's agreement check between softarm's core and Pinocchio's RPPR
chain passes for n = 1..20 and the bench sizes up to 100, fails when the chain is wrong, and the section is
rendered from a real run. Without it: the bench says it skipped the section,
and how to get it, instead of failing. No timing verdicts.
"""

from __future__ import annotations

import json
import subprocess

import pytest

from softarm import cli
from softarm.bench import pinocchio_reference

QUANTITIES = {"xi", "J_m", "Jdot_m", "bias product", "B", "C", "G", "J"}


@pytest.fixture(scope="module")
def binary(repo_root):
    path = repo_root / "build" / pinocchio_reference.BINARY
    if not path.exists():
        pytest.skip(f"{path} not built (Pinocchio absent): {pinocchio_reference.HOW_TO_GET}")
    return path


def run_check(binary, *extra):
    done = subprocess.run([str(binary), "--check-only", *extra], capture_output=True, text=True,
                          timeout=600)
    return done.returncode, json.loads(done.stdout), done.stderr


def test_pinocchio_and_softarm_agree_for_every_n_to_20_and_the_bench_sizes(binary):
    code, document, _ = run_check(binary)
    agreement = document["agreement"]
    assert code == 0, agreement
    assert agreement["agree"] is True and agreement["max_n"] == 100 and agreement["every_n_to"] == 20
    assert agreement["states"] == 4 * (20 + 2)  # four states per n: 1..20, 50, 100
    assert set(agreement["worst"]) == QUANTITIES
    assert agreement["largest"] <= 1e-9
    assert "results" not in document  # --check-only times nothing


def test_a_wrong_chain_fails_the_check_and_is_not_timed(binary):
    # Masses off by 1e-6 relative on the Pinocchio side only: B, G and the bias
    # product must show it; the kinematic quantities must not.
    done = subprocess.run([str(binary), "--check-max-n", "5", "--perturb-mass", "1e-6",
                           "--sizes", "1", "--repetitions", "1", "--min-time", "0.001"],
                          capture_output=True, text=True, timeout=600)
    document = json.loads(done.stdout)
    assert done.returncode == 1
    assert "disagree" in done.stderr and "nothing timed" in done.stderr
    worst = document["agreement"]["worst"]
    assert worst["B"] > 1e-7 and worst["bias product"] > 1e-8
    assert max(worst["xi"], worst["J_m"], worst["J"]) <= 1e-12
    assert "results" not in document


def test_bench_writes_the_section_from_a_real_run(binary, repo_root, tmp_path):
    out = tmp_path / "BENCHMARKS.md"
    code = cli.main(["bench", "--pinocchio", "--quick", "--build-dir", str(repo_root / "build"),
                     "--out", str(out)])
    assert code == 0
    text = out.read_text()
    section = text.split("<!-- BEGIN pinocchio -->")[1].split("<!-- END pinocchio -->")[0]
    assert "agree on ξ, J_m, J̇_m, the bias product, B, C, G and J for every n = 1..20 and n = 50, 100" in section
    for family, _ in pinocchio_reference.FAMILIES:
        assert f"`{family}`" in section
        for n in pinocchio_reference.SIZES:
            assert any(line.startswith(f"| {n} | ") for line in section.split(f"`{family}`")[1].splitlines())


def test_bench_without_pinocchio_says_so_instead_of_failing(tmp_path, capsys):
    build = tmp_path / "build"  # a build configured without Pinocchio
    build.mkdir()
    (build / "CMakeCache.txt").write_text("SOFTARM_PINOCCHIO_FOUND:INTERNAL=OFF\n")
    out = tmp_path / "BENCHMARKS.md"
    out.write_text("<!-- BEGIN pinocchio -->\nearlier figures\n<!-- END pinocchio -->\n")
    code = cli.main(["bench", "--pinocchio", "--build-dir", str(build), "--out", str(out)])
    assert code == 0
    err = capsys.readouterr().err
    assert "Pinocchio reference skipped" in err
    assert "requirements-pinocchio.txt" in err and "softarm_pinocchio_bench" in err
    assert "earlier figures" in out.read_text()  # the last real figures are kept


def test_bench_names_a_found_but_unbuilt_binary(tmp_path, capsys):
    build = tmp_path / "build"
    build.mkdir()
    (build / "CMakeCache.txt").write_text("SOFTARM_PINOCCHIO_FOUND:INTERNAL=ON\n")
    assert cli.main(["bench", "--pinocchio", "--build-dir", str(build), "--out",
                     str(tmp_path / "B.md")]) == 0
    err = capsys.readouterr().err
    assert "not built although CMake found Pinocchio" in err and "--target softarm_pinocchio_bench" in err
