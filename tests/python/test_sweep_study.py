"""softarm.sweep: study files and their points (no run is started here).

The grid, list, seeds and scale give exactly the parameter sets written out by
hand; the random sample is reproducible from its seed and its distributions
pass a Kolmogorov-Smirnov test against scipy's (fixed seeds: the verdict is the
same on every run); a bad study is a ScenarioError naming the dotted key, and
`softarm sweep` prints it as one line with exit 2.
"""

import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats

from softarm.scenario import ScenarioError
from softarm.sweep import count, expand, load_study

REPO = Path(__file__).resolve().parents[2]
CURVATURE = REPO / "config" / "scenarios" / "curvature_tracking.yaml"
SURFACE = REPO / "config" / "scenarios" / "surface_following.yaml"
PLANT_STIFFNESS = yaml.safe_load((REPO / "config" / "plant.yaml").read_text())["robot"]["stiffness"]
I_Q = "controller_overrides.controller.curvature.integral_gain"
K_PLANT = "plant_overrides.robot.stiffness"


def write(tmp_path: Path, body: dict, scenario: Path = CURVATURE) -> Path:
    doc = {"name": "t", "scenario": str(scenario), "metrics": ["E"], **body}
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_grid_list_and_seeds_are_the_product_in_order(tmp_path):
    study = load_study(write(tmp_path, {
        "run": "with_integral",
        "overrides": {"duration": 6.2, "metrics.window": [1.0, 6.0]},
        "grid": {I_Q: [0.0, 0.1, 0.2], K_PLANT: {"scale": [1.0, 1.25]}},
        "list": [{"tasks[0].amplitude": "pi/24", "tasks[0].period": 3.0},
                 {"tasks[0].amplitude": 0.1, "tasks[0].period": 2.0}],
        "seeds": [4, 5],
    }))
    points = expand(study)
    assert count(study) == len(points) == 3 * 2 * 2 * 2
    expected = list(itertools.product([0.0, 0.1, 0.2], [1.0, 1.25], [(math.pi / 24, 3.0), (0.1, 2.0)], [4, 5]))
    for k, (p, (iq, factor, (amp, period), seed)) in enumerate(zip(points, expected)):
        assert p.index == k and p.run == "with_integral" and p.seed == seed
        assert p.parameters == {I_Q: iq, K_PLANT: [x * factor for x in PLANT_STIFFNESS],
                                "tasks[0].amplitude": amp, "tasks[0].period": period}
        assert p.scales == {K_PLANT: factor}
        assert p.overrides == {"duration": 6.2, "metrics.window": [1.0, 6.0], **p.parameters, "seed": seed}


def test_linspace_geomspace_and_vector_factors(tmp_path):
    study = load_study(write(tmp_path, {
        "grid": {I_Q: {"linspace": [0.0, 0.4, 5]}, "tasks[0].period": {"geomspace": [1.0, 4.0, 3]},
                 K_PLANT: {"scale": [[1, 1, 1, 1, 2]]}},
    }))
    values = sorted({p.parameters[I_Q] for p in expand(study)})
    assert values == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert sorted({p.parameters["tasks[0].period"] for p in expand(study)}) == pytest.approx([1.0, 2.0, 4.0])
    assert expand(study)[0].parameters[K_PLANT] == pytest.approx(PLANT_STIFFNESS[:4] + [2 * PLANT_STIFFNESS[4]])


def test_scale_multiplies_the_runs_own_override(tmp_path):
    # surface_following overrides controller.impedance.stiffness to [40, 20] for every run.
    study = load_study(write(tmp_path, {
        "run": ["circle", "wall"], "metrics": ["arrival_time"],
        "grid": {"controller_overrides.controller.impedance.stiffness": {"scale": [0.5, 2.0]}},
    }, SURFACE))
    got = [(p.run, p.parameters["controller_overrides.controller.impedance.stiffness"]) for p in expand(study)]
    assert got == [("circle", [20.0, 10.0]), ("circle", [80.0, 40.0]), ("wall", [20.0, 10.0]),
                   ("wall", [80.0, 40.0])]


def random_study(tmp_path, parameters, samples=2000, seed=11):
    return load_study(write(tmp_path, {"random": {"samples": samples, "seed": seed, "parameters": parameters}}))


def test_random_sample_is_reproducible_and_seeded(tmp_path):
    params = {I_Q: {"uniform": [0.0, 0.4]}, K_PLANT: {"log_uniform": [0.5, 2.0], "scale": True}}
    a = [p.parameters for p in expand(random_study(tmp_path, params, 50, 3))]
    b = [p.parameters for p in expand(random_study(tmp_path, params, 50, 3))]
    c = [p.parameters for p in expand(random_study(tmp_path, params, 50, 4))]
    assert a == b and a != c
    # One draw scales every entry alike (per_entry: false).
    for p in expand(random_study(tmp_path, params, 50, 3)):
        factor = p.scales[K_PLANT]
        assert p.parameters[K_PLANT] == pytest.approx([k * factor for k in PLANT_STIFFNESS])


@pytest.mark.parametrize("spec, reference", [
    ({"uniform": [0.1, 0.5]}, stats.uniform(loc=0.1, scale=0.4)),
    ({"normal": [0.2, 0.05]}, stats.norm(loc=0.2, scale=0.05)),
    ({"log_uniform": [0.01, 1.0]}, stats.loguniform(0.01, 1.0)),
])
def test_distributions_match_scipy(tmp_path, spec, reference):
    x = np.array([p.parameters[I_Q] for p in expand(random_study(tmp_path, {I_Q: spec}))])
    assert len(x) == 2000
    assert stats.kstest(x, reference.cdf).pvalue > 0.01
    # The wrong distribution is told apart (the test can fail).
    other = stats.uniform(loc=x.min(), scale=x.max() - x.min()) if "uniform" not in spec else stats.norm(
        loc=x.mean(), scale=x.std())
    assert stats.kstest(x, other.cdf).pvalue < 0.01


def test_per_entry_draws_each_entry(tmp_path):
    points = expand(random_study(tmp_path, {K_PLANT: {"uniform": [0.9, 1.1], "scale": True, "per_entry": True}},
                                 samples=400))
    factors = np.array([p.scales[K_PLANT] for p in points])
    assert factors.shape == (400, 5)
    assert np.all((factors >= 0.9) & (factors <= 1.1))
    assert abs(np.corrcoef(factors.T)[0, 1]) < 0.2  # independent entries
    values = np.array([p.parameters[K_PLANT] for p in points])
    np.testing.assert_allclose(values, factors * np.array(PLANT_STIFFNESS))


@pytest.mark.parametrize("body, message", [
    ({"grid": {I_Q: [0.1]}, "metrics": ["EE"]}, "metrics[0]: 'EE' is not a metric of the curvature"),
    ({"grid": {I_Q: [0.1]}, "enigne": "lockstep"}, "enigne: unknown key"),
    ({"grid": {I_Q: [0.1]}, "engine": "fast"}, "engine: must be one of in_process, lockstep"),
    ({"grid": {I_Q: [0.1]}, "run": "with_integrl"}, "run: must be one of without_integral, with_integral"),
    ({"grid": {"durtion": [1.0]}}, "durtion: no key 'durtion' under the top level"),
    ({"grid": {I_Q: {"linspace": [0, 1]}}}, f"grid.{I_Q}.linspace: has 2 entries, expected 3"),
    ({"grid": {I_Q + "n": {"scale": [2.0]}}}, "has no key 'controller.curvature.integral_gainn' to scale"),
    ({"random": {"samples": 3, "seed": 1, "parameters": {I_Q: {"uniform": [1.0, 0.0]}}}},
     f"random.parameters.{I_Q}.uniform: high must be >= low"),
    ({"random": {"samples": 3, "seed": 1, "parameters": {I_Q: {"gamma": [1.0, 2.0]}}}},
     f"random.parameters.{I_Q}: must name one distribution"),
    ({"random": {"samples": 0, "seed": 1, "parameters": {I_Q: {"normal": [1.0, 2.0]}}}}, "random.samples: must be in"),
    ({"seeds": [1, 1]}, "seeds: has a seed twice"),
    ({"seeds": [1], "grid": {"seed": [1, 2]}}, "seeds: the key `seed` is also set"),
    ({"grid": {I_Q: [0.1]}, "overrides": {I_Q: 0.2}}, f"overrides.{I_Q}: also varied"),
    ({"grid": {I_Q: [0.1]}, "acceptance": {"E_reduction": {}}}, "acceptance.E_reduction: compares two runs"),
    ({"grid": {I_Q: [0.1]}, "acceptance": {"max_E": -1}}, "acceptance.max_E: must be in"),
    ({}, "nothing varies"),
    ({"list": [{"seed": 1}, {"duration": 2.0}]}, "list[1]: must set the same keys as list[0]"),
    ({"grid": {"tasks[0].amplitude": ["a lot"]}}, "amplitude: must be a number"),
])
def test_bad_studies_name_the_key(tmp_path, body, message):
    with pytest.raises(ScenarioError) as e:
        load_study(write(tmp_path, body))
    assert message in str(e.value), str(e.value)
    assert str(tmp_path / "study.yaml") in str(e.value)


def test_the_command_prints_one_line_and_exits_2(tmp_path):
    path = write(tmp_path, {"grid": {I_Q: [0.1]}, "metrics": ["EE"]})
    done = subprocess.run([sys.executable, "-m", "softarm", "sweep", str(path), "--serial"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "metrics[0]: 'EE' is not a metric" in lines[0]
    missing = subprocess.run([sys.executable, "-m", "softarm", "sweep", "no_such_study"],
                             capture_output=True, text=True, timeout=120)
    assert missing.returncode == 2 and "no study 'no_such_study'" in missing.stderr


def test_the_shipped_studies_load():
    for name, runs in (("integral_gain_x_stiffness", 60), ("impedance_gains_x_surface", 24)):
        study = load_study(REPO / "config" / "sweeps" / f"{name}.yaml")
        assert count(study) == runs


def test_a_list_of_runs_alone_is_a_study(tmp_path):
    study = load_study(write(tmp_path, {"run": ["wall", "circle"], "metrics": ["arrival_time"]}, SURFACE))
    assert [(p.index, p.run, p.parameters) for p in expand(study)] == [(0, "wall", {}), (1, "circle", {})]
