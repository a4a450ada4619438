"""The benchmark report: section replacement, aggregation, fits and targets."""

from __future__ import annotations

import numpy as np
import pytest

from softarm import cli
from softarm.bench import forward_dynamics, report
from softarm.bench.markdown_sections import replace_section, update_section_file


def test_replace_section_keeps_other_sections(tmp_path):
    path = tmp_path / "BENCHMARKS.md"
    path.write_text(
        "# title\n\nintro\n\n<!-- BEGIN tick -->\ntick table\n<!-- END tick -->\n\n"
        "<!-- BEGIN model -->\nold model\n<!-- END model -->\n\ntrailer\n"
    )
    update_section_file(path, "model", "new model\n")
    text = path.read_text()
    assert "old model" not in text
    assert "<!-- BEGIN model -->\nnew model\n<!-- END model -->" in text
    assert text.startswith("# title\n\nintro\n\n<!-- BEGIN tick -->\ntick table\n<!-- END tick -->")
    assert text.endswith("\n\ntrailer\n")


def test_missing_section_is_appended_and_missing_file_created(tmp_path):
    path = tmp_path / "docs" / "BENCHMARKS.md"
    update_section_file(path, "model", "first")
    update_section_file(path, "plant", "second")
    update_section_file(path, "model", "third")
    text = path.read_text()
    assert text.startswith("# softarm benchmarks")
    assert text.index("<!-- BEGIN model -->\nthird\n<!-- END model -->") < text.index("<!-- BEGIN plant -->")
    assert "first" not in text and "second" in text


@pytest.mark.parametrize("broken", [
    "<!-- BEGIN model -->\nno end\n",
    "<!-- END model -->\n<!-- BEGIN model -->\n",
    "<!-- BEGIN model -->\na\n<!-- END model -->\n<!-- BEGIN model -->\nb\n<!-- END model -->\n",
])
def test_unbalanced_markers_are_refused(broken):
    with pytest.raises(ValueError, match="model"):
        replace_section(broken, "model", "x")


def test_parse_aggregates_takes_medians_in_ns():
    raw = [
        {"run_name": "BM_Inertia/5", "run_type": "aggregate", "aggregate_name": "mean",
         "real_time": 9.0, "time_unit": "us"},
        {"run_name": "BM_Inertia/5", "run_type": "aggregate", "aggregate_name": "median",
         "real_time": 2.5, "time_unit": "us"},
        {"run_name": "BM_Inertia/5", "run_type": "aggregate", "aggregate_name": "cv",
         "real_time": 0.01, "time_unit": "us"},
        {"run_name": "BM_Inertia", "run_type": "aggregate", "aggregate_name": "BigO"},
        {"run_name": "BM_Gravity/10", "run_type": "iteration", "real_time": 1.0, "time_unit": "ns"},
    ]
    parsed = report.parse_aggregates(raw)
    assert list(parsed) == [("BM_Inertia", 5)]
    assert parsed[("BM_Inertia", 5)].median_ns == pytest.approx(2500.0)
    assert parsed[("BM_Inertia", 5)].cv == pytest.approx(0.01)


def test_growth_exponent_uses_large_n_only():
    # t = 3 n^2 for n >= 10, with a constant-dominated small-n regime that must be ignored.
    times = {1: 500.0, 2: 500.0, 5: 500.0, **{n: 3.0 * n**2 for n in (10, 20, 50, 100)}}
    assert report.growth_exponent(times) == pytest.approx(2.0, abs=1e-12)
    assert report.growth_exponent({1: 1.0, 100: 5.0}) is None


def results_with(all_terms_ns, linear_exponent):
    results = report.Results()
    results.cpp[("BM_AllTerms_BCGJ", 5)] = report.Measurement(all_terms_ns)
    for name in (*report.LINEAR_FAMILIES, *forward_dynamics.LINEAR_FAMILIES):
        for n in (10, 20, 50, 100):
            results.cpp[(name, n)] = report.Measurement(7.0 * n**linear_exponent)
    return results


def test_targets_follow_the_data():
    met = {t.description: t.status for t in report.evaluate_targets(results_with(950.0, 1.0))}
    assert list(met.values()) == ["met"] * 5
    missed = [t.status for t in report.evaluate_targets(results_with(1050.0, 1.5))]
    assert missed == ["not met"] * 5
    none = [t.status for t in report.evaluate_targets(report.Results())]
    assert none == ["not measured"] * 5
    # The dynamics' limit is 1.1, the products' 1.2: an exponent between meets only the latter.
    between = [t.status for t in report.evaluate_targets(results_with(950.0, 1.15))]
    assert between == ["met", "met", "met", "not met", "not met"]


def test_forward_dynamics_crossover_is_where_the_recursion_stays_faster():
    dense = {1: 100.0, 2: 150.0, 4: 260.0, 8: 700.0, 16: 2000.0}
    assert forward_dynamics.crossover(dense, {1: 90.0, 2: 160.0, 4: 250.0, 8: 400.0, 16: 800.0}) == 4
    assert forward_dynamics.crossover(dense, {n: t / 2 for n, t in dense.items()}) == 1
    assert forward_dynamics.crossover(dense, {n: 2 * t for n, t in dense.items()}) is None
    assert forward_dynamics.crossover(dense, {}) is None
    lines = forward_dynamics.comparison_lines(dense, {1: 90.0, 2: 160.0, 4: 250.0, 8: 400.0, 16: 800.0})
    assert "| 8 | 700 | 400 | 1.75× |" in lines
    assert any("faster from n = 4 on" in line for line in lines)
    assert forward_dynamics.comparison_lines(dense, {}) == []


def test_render_has_a_table_per_measured_term(tmp_path):
    results = results_with(900.0, 1.0)
    results.numpy = {k: report.Measurement(1000 * m.median_ns) for k, m in results.cpp.items()}
    text = report.render(results, tmp_path, report.QUICK, report.default_filter(), True, 1.0)
    assert "### B, C, G and J together — `BM_AllTerms_BCGJ`" in text
    assert "| 5 | 900 | — | 900,000 | 1,000× |" in text
    assert "`BM_Inertia`" not in text.split("### Growth with n")[1]  # not measured, no table


def test_cli_bench_reports_missing_binary(tmp_path, capsys):
    code = cli.main(["bench", "--build-dir", str(tmp_path / "nowhere"), "--output", str(tmp_path / "B.md")])
    assert code == 2
    err = capsys.readouterr().err
    assert "softarm_bench not found" in err and "run scripts/setup.sh first" in err
    assert not (tmp_path / "B.md").exists()


def test_numpy_timing_covers_every_family():
    from softarm.bench.numpy_timing import CASES, bench_state, nominal_arm

    assert set(CASES) == {f.name for f in report.FAMILIES}
    arm, state = nominal_arm(3), bench_state(3)
    for make in CASES.values():
        result = make(arm, state)()
        assert all(np.all(np.isfinite(x)) for x in (result if isinstance(result, tuple) else (result,)))


def test_busy_machine_is_flagged_net_of_the_benchmark_itself():
    assert not report.busy(None)
    assert not report.busy((0.4, 2.0, 3.0))  # only the 1-minute figure counts
    assert report.busy((1.2, 0.0, 0.0))
    assert not report.busy((1.5, 0.0, 0.0), own=1.0)
    assert report.busy((2.5, 0.0, 0.0), own=1.0)


def test_machine_rows_name_only_what_the_section_has(tmp_path):
    # No numpy reference ran: no numpy row. A busy machine: the note points at
    # the cv column only where the section's tables have one.
    results = report.Results(load_at_start=(3.0, 3.0, 3.0), load_at_end=(3.0, 3.0, 3.0))
    rows = dict(report.machine_rows(tmp_path, results, cv_column=False))
    assert "Python / numpy" not in rows
    assert "pessimistic" in rows["Note"] and "cv column" not in rows["Note"]
    results.numpy_info = {"numpy_version": np.__version__}
    rows = dict(report.machine_rows(tmp_path, results))
    assert rows["Python / numpy"].split(" / ")[1].startswith(np.__version__)
    assert "cv column" in rows["Note"]
