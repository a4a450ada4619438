"""softarm.scenario.override_run: one run of a scenario with values replaced by their
dotted paths (the studies of softarm sweep and softarm.closed_loop build on it)."""

import pytest

from softarm import paths
from softarm.scenario import ScenarioError, load_scenario, override_run

SCENARIOS = paths.repo_root() / "config" / "scenarios"


@pytest.fixture(scope="module")
def curvature():
    return load_scenario(SCENARIOS / "curvature_tracking.yaml")


def test_run_keys_override_maps_and_top_level(curvature):
    o = override_run(curvature, "with_integral", {
        "controller_overrides.controller.curvature.integral_gain": 0.5,
        "plant_overrides.robot.stiffness": [1.0, 2.0],
        "seed": 7,
        "tasks[0].amplitude": 0.2,
        "duration": 10.0,
        "metrics.window": [2.0, 9.0],
    })
    assert [r.name for r in o.runs] == ["with_integral"]
    run = o.runs[0]
    assert run.seed == 7
    assert run.controller_overrides["controller.curvature.integral_gain"][0] == 0.5
    # The scenario-wide plant override stays, the run's own is added.
    assert set(run.plant_overrides) == {"surfaces", "robot.stiffness"}
    assert run.tasks[0].fields["amplitude"] == 0.2
    assert run.tasks[0].fields["use_integral"] is True
    assert (o.duration, o.window) == (10.0, (2.0, 9.0))
    # E_reduction compares two runs: with one left it is dropped.
    assert o.acceptance == {}
    # The original is untouched.
    assert len(curvature.runs) == 2 and curvature.duration == 12.2
    assert "controller.curvature.integral_gain" not in curvature.runs[1].controller_overrides


def test_default_run_is_the_first(curvature):
    assert override_run(curvature, None, {}).runs[0].name == "without_integral"


@pytest.mark.parametrize("overrides, message", [
    ({"tasks[3].amplitude": 1.0}, "tasks[3].amplitude: no entry [3] under tasks"),
    ({"durtion": 1.0}, "durtion: no key 'durtion' under the top level"),
    ({"tasks[0].amplitud": 1.0}, "no key 'amplitud' under tasks[0]"),
    ({"tasks[x].amplitude": 1.0}, "bad index"),
    ({"controller_overrides": 1.0}, "write controller_overrides.<dotted config key>"),
    ({"seed": -1}, "runs[0].seed: must be in"),
    ({"duration": 0.0}, "duration: must be"),
])
def test_bad_paths_and_values_name_the_key(curvature, overrides, message):
    with pytest.raises(ScenarioError, match=None) as e:
        override_run(curvature, "with_integral", overrides)
    assert message in str(e.value)


def test_unknown_run(curvature):
    with pytest.raises(ScenarioError, match="no run named 'nope'"):
        override_run(curvature, "nope", {})


def test_single_run_checks_are_kept():
    surface = load_scenario(SCENARIOS / "surface_following.yaml")
    name = surface.runs[0].name
    o = override_run(surface, name, {})
    assert o.acceptance == surface.acceptance


def test_cross_run_checks_of_a_chain_scenario_are_dropped():
    chain = load_scenario(SCENARIOS / "valve_terminal.yaml")
    assert "E_within" in chain.acceptance
    assert "E_within" not in override_run(chain, "festo_cpx", {}).acceptance
