"""Study files (config/sweeps/*.yaml): many closed-loop runs of one scenario run.

Every key is checked the way softarm.scenario checks a scenario: an unknown key,
a missing one, a wrong type or an out-of-range value is a ScenarioError naming
the dotted key (`softarm sweep` prints it as one line and exits 2), before any
run starts. The format (docs/SWEEPS.md)::

    name: integral_gain_x_stiffness        # names the output directory
    description: free text                 # optional
    scenario: ../scenarios/curvature_tracking.yaml   # relative to this file
    run: with_integral                     # optional: the scenario's first run; a list
                                           # of runs is a dimension (surface: [circle, wall])
    engine: in_process                     # in_process (default) | lockstep
    overrides: {duration: 6.2}             # optional: the same for every run
    grid:                                  # optional: every combination
      controller_overrides.controller.curvature.integral_gain: [0.0, 0.2, 0.4]
      plant_overrides.robot.stiffness: {scale: [0.8, 1.0, 1.2]}
    list:                                  # optional: these points (same keys in each)
      - {tasks[0].amplitude: pi/24, tasks[0].period: 3.0}
    random:                                # optional: a seeded sample
      samples: 20
      seed: 7
      parameters:
        plant_overrides.robot.damping: {log_uniform: [0.5, 2.0], scale: true}
    seeds: [1, 2, 3]                       # optional: every point with each seed
    metrics: [E, rms]                      # harness metrics of the experiment
    acceptance: {max_E: 0.05}              # optional: replaces the run's checks

The points are the product runs x grid x list x random x seeds (an absent part
counts once). A parameter is a dotted path as softarm.scenario.override_run takes it.
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import yaml

from softarm.scenario import (ConfigSection, Scenario, ScenarioError, _number, _path_parts, load_scenario,
                              load_scenario_document, name_and_description, override_run, read_document)

__all__ = ["DISTRIBUTIONS", "ENGINES", "METRICS", "Axis", "RandomParameter", "Study", "base_value",
           "load_study"]

ENGINES = ("in_process", "lockstep")
DISTRIBUTIONS = ("uniform", "normal", "log_uniform")

# The harness metrics (softarm.metrics) a study can collect, per experiment: the
# values of one run (numbers, vectors, strings); the transition lists are not.
METRICS: Dict[str, Tuple[str, ...]] = {
    "curvature": ("E", "rms", "mean_error", "max_abs_error", "reference_mismatch", "final_integral_q",
                  "task_time", "samples", "faults"),
    "surface": ("contact_time", "first_true_contact_time", "arrival_time", "final_state", "exploring_time",
                "exploring_contact_fraction", "contact_after_arrival", "contact_lost_transitions",
                "final_tip", "final_x_d", "final_tangential_error", "final_tangential_error_estimate",
                "final_distance_to_target", "final_signed_distance", "max_penetration",
                "max_penetration_exploring", "final_in_contact", "surface", "task_time", "faults"),
    "identification": ("pressure_tasks", "pressure_tasks_applied", "valve_commands_pressure_mode",
                       "mocap_frames", "fault_entered", "task_time", "faults"),
}
# Checks that compare two runs of the scenario: a study's run is alone.
_CROSS_RUN = ("E_reduction", "E_within")


@dataclass
class Axis:
    """One parameter of the grid (or of a list point): its values in order.
    scales: for `{scale: [...]}`, the factors (the values are base x factor)."""

    path: str
    values: List[Any]
    scales: Optional[List[Any]] = None


@dataclass
class RandomParameter:
    path: str
    distribution: str                 # uniform | normal | log_uniform
    a: Any                            # low / mean: a number or a vector
    b: Any                            # high / standard deviation
    scale: bool = False               # the draw multiplies the base value
    per_entry: bool = False           # vector key: one draw per entry
    size: Optional[int] = None        # entries drawn (vector bounds or per_entry), None: one number
    base: Any = None                  # the base value (scale)


@dataclass
class Study:
    path: Path
    name: str
    description: str
    scenario: Scenario                # the base scenario, acceptance replaced if the study says so
    runs: List[str]                   # the scenario runs (more than one: a dimension)
    engine: str
    overrides: Dict[str, Any]
    grid: List[Axis]
    points: List[Dict[str, Any]]      # the list part
    random: List[RandomParameter]
    samples: int
    random_seed: int
    seeds: Optional[List[int]]
    metrics: List[str]
    document: Dict[str, Any] = field(default_factory=dict)

    @property
    def experiment(self) -> str:
        return self.scenario.experiment

    def parameters(self) -> List[str]:
        """Every varied dotted path, in file order (grid, list, random)."""
        out = [a.path for a in self.grid]
        if self.points:
            out += list(self.points[0])
        return out + [r.path for r in self.random]

    def scaled(self) -> List[str]:
        return [a.path for a in self.grid if a.scales is not None] + [r.path for r in self.random if r.scale]


def load_study(path: "os.PathLike[str] | str") -> Study:
    path = Path(path).resolve()
    source = str(path)
    document = read_document(path)
    root = ConfigSection(document, "", source)
    name, description = name_and_description(root)
    scenario_file = (path.parent / root.string("scenario")).resolve()
    if not scenario_file.is_file():
        root.fail("scenario", f"no such file: {scenario_file}")
    scenario = load_scenario(scenario_file)
    names = [r.name for r in scenario.runs]
    if isinstance(root.raw("run", None), list):
        runs = root.items("run")
        if not runs:
            root.fail("run", "needs at least one run")
        for i, r in enumerate(runs):
            if r not in names:
                raise ScenarioError(f"{source}: run[{i}]: must be one of {', '.join(names)}, got {r!r}")
        if len(set(runs)) != len(runs):
            root.fail("run", "names a run twice")
    else:
        runs = [root.choice("run", names, names[0])]
    run = runs[0]  # scale's base values: the first run's (a list of runs must agree, checked below)
    engine = root.choice("engine", ENGINES, "in_process")
    if root.has("acceptance"):
        scenario = _with_acceptance(scenario, root, source)
    overrides = _point(root, "overrides", {})
    grid = []
    if root.has("grid"):
        g = root.section("grid")
        if not g.node:
            g.fail_self("needs at least one parameter")
        grid = [_axis(g, p, scenario, run, overrides) for p in g.node]
    points = _points(root) if root.has("list") else []
    random, samples, random_seed = _random(root, scenario, run, overrides) if root.has("random") else ([], 1, 0)
    seeds = None
    if root.has("seeds"):
        seeds = _seeds(root)
    metrics_raw = root.items("metrics")
    known = METRICS[scenario.experiment]
    if not metrics_raw:
        root.fail("metrics", "needs at least one metric")
    for i, m in enumerate(metrics_raw):
        if m not in known:
            raise ScenarioError(f"{source}: metrics[{i}]: {m!r} is not a metric of the {scenario.experiment} "
                                f"experiment (it has: {', '.join(known)})")
    root.done()

    study = Study(path, name, description, scenario, runs, engine, overrides, grid, points, random, samples,
                  random_seed, seeds, list(metrics_raw), document)
    varied = study.parameters()
    for p in varied:
        if varied.count(p) > 1:
            raise ScenarioError(f"{source}: {p}: varied twice (grid, list and random must name different keys)")
        if p in overrides:
            raise ScenarioError(f"{source}: overrides.{p}: also varied; fix it or vary it, not both")
    if seeds is not None and "seed" in varied + list(overrides):
        root.fail("seeds", "the key `seed` is also set as a parameter or override: give the seeds once")
    if not (grid or points or random or seeds or len(runs) > 1):
        raise ScenarioError(f"{source}: (document): nothing varies: give grid, list, random, seeds or a list "
                            f"of runs")
    # The paths and values of the study's first point, checked like a scenario file now.
    from softarm.sweep.sampling import expand

    first = expand(study, limit=1)[0]
    try:
        override_run(study.scenario, run, first.overrides)
    except ScenarioError as e:
        raise ScenarioError(f"{source}: the first run (overrides {first.overrides}) does not make a valid "
                            f"scenario: {e}") from None
    for other in runs[1:]:
        for p in study.scaled():
            if base_value(scenario, other, p, overrides, p, source) != base_value(scenario, run, p, overrides, p,
                                                                                  source):
                raise ScenarioError(f"{source}: {p}: scaled, but its value differs between runs {run!r} and "
                                    f"{other!r}: give the values instead of factors")
    return study


def _with_acceptance(scenario: Scenario, root: ConfigSection, source: str) -> Scenario:
    acceptance = root.raw("acceptance")
    if not isinstance(acceptance, dict):
        root.fail("acceptance", "must be a map of the experiment's acceptance keys")
    for key in _CROSS_RUN:
        if key in acceptance:
            root.fail(f"acceptance.{key}", "compares two runs of the scenario; a study's runs are one run each")
    document = copy.deepcopy(scenario.document)
    document["acceptance"] = copy.deepcopy(acceptance)
    try:
        return load_scenario_document(document, scenario.path)
    except ScenarioError as e:  # name the study's key, not the scenario's
        raise ScenarioError(f"{source}: {str(e).split(': ', 1)[1]}") from None


def value(raw: Any, key: str, source: str) -> Any:
    """A parameter value as the files write it: numbers (or arithmetic of pi) become
    floats, lists element by element; other strings stay (surface names)."""
    if isinstance(raw, list):
        return [value(v, f"{key}[{i}]", source) for i, v in enumerate(raw)]
    if isinstance(raw, str):
        try:
            return _number(raw, key, source)
        except ScenarioError:
            return raw
    if isinstance(raw, (int, float)) and not isinstance(raw, bool):
        if not math.isfinite(raw):
            raise ScenarioError(f"{source}: {key}: must be finite, got {raw!r}")
    return raw


def _check_path(section: ConfigSection, p: Any) -> str:
    if not isinstance(p, str) or not p:
        section.fail_self(f"key {p!r} must be a dotted path such as tasks[0].amplitude")
    try:
        _path_parts(p)
    except ValueError as e:
        section.fail(p, str(e))
    return p


def _point(root: ConfigSection, name: str, default: Any) -> Dict[str, Any]:
    section = root.section(name, default)
    out = {}
    for p in section.node:
        _check_path(section, p)
        out[p] = value(section.raw(p), section.child_key(p), section.source)
    section.done()
    return out


def _axis(grid: ConfigSection, p: Any, scenario: Scenario, run: str, overrides: Dict[str, Any]) -> Axis:
    _check_path(grid, p)
    raw = grid.raw(p)
    key = grid.child_key(p)
    if isinstance(raw, list):
        if not raw:
            grid.fail(p, "needs at least one value")
        return Axis(p, value(raw, key, grid.source))
    spec = ConfigSection(raw, key, grid.source)
    forms = [f for f in ("scale", "linspace", "geomspace") if spec.has(f)]
    if len(forms) != 1:
        spec.fail_self("must be a list of values, or a map with one of scale, linspace, geomspace")
    form = forms[0]
    if form == "scale":
        factors = value(spec.items("scale"), spec.child_key("scale"), spec.source)
        if not factors:
            spec.fail("scale", "needs at least one factor")
        base = base_value(scenario, run, p, overrides, spec.child_key("scale"), spec.source)
        values = [_scaled(base, f, f"{spec.child_key('scale')}[{i}]", spec.source) for i, f in enumerate(factors)]
        spec.done()
        return Axis(p, values, factors)
    numbers = spec.numbers(form, size=3)
    count = numbers[2]
    if count != int(count) or count < 1:
        spec.fail(form, f"[start, stop, count]: count must be a whole number >= 1, got {count:g}")
    count = int(count)
    start, stop = numbers[0], numbers[1]
    if form == "geomspace" and (start <= 0 or stop <= 0):
        spec.fail(form, "start and stop must be > 0")
    spec.done()
    if count == 1:
        return Axis(p, [start])
    if form == "linspace":
        return Axis(p, [start + (stop - start) * k / (count - 1) for k in range(count)])
    ratio = math.log(stop / start)
    return Axis(p, [start * math.exp(ratio * k / (count - 1)) for k in range(count)])


def _points(root: ConfigSection) -> List[Dict[str, Any]]:
    items = root.items("list")
    if not items:
        root.fail("list", "needs at least one point")
    points = []
    for i, item in enumerate(items):
        section = ConfigSection(item, f"list[{i}]", root.source)
        point = {}
        for p in section.node:
            _check_path(section, p)
            point[p] = value(section.raw(p), section.child_key(p), section.source)
        section.done()
        if not point:
            section.fail_self("needs at least one dotted path")
        if points and set(point) != set(points[0]):
            section.fail_self(f"must set the same keys as list[0] ({', '.join(points[0])})")
        points.append(point)
    return points


def _random(root: ConfigSection, scenario: Scenario, run: str,
            overrides: Dict[str, Any]) -> Tuple[List[RandomParameter], int, int]:
    r = root.section("random")
    samples = r.integer("samples", lo=1, hi=1_000_000)
    seed = r.integer("seed", lo=0, hi=2 ** 63 - 1)
    params_section = r.section("parameters")
    if not params_section.node:
        params_section.fail_self("needs at least one parameter")
    params = []
    for p in params_section.node:
        _check_path(params_section, p)
        spec = params_section.section(p)
        forms = [d for d in DISTRIBUTIONS if spec.has(d)]
        if len(forms) != 1:
            spec.fail_self(f"must name one distribution: {', '.join(DISTRIBUTIONS)}")
        dist = forms[0]
        bounds = spec.items(dist)
        key = spec.child_key(dist)
        if len(bounds) != 2:
            spec.fail(dist, "must be [low, high]" if dist != "normal" else "must be [mean, standard deviation]")
        a, b = (value(x, f"{key}[{i}]", spec.source) for i, x in enumerate(bounds))
        sizes = {len(x) for x in (a, b) if isinstance(x, list)}
        for i, x in enumerate((a, b)):
            entries = x if isinstance(x, list) else [x]
            if not entries or not all(isinstance(e, float) or (isinstance(e, int) and not isinstance(e, bool))
                                      for e in entries):
                raise ScenarioError(f"{spec.source}: {key}[{i}]: must be a number or a list of numbers, got {x!r}")
        if len(sizes) > 1:
            spec.fail(dist, "vector bounds must have the same length")
        size = sizes.pop() if sizes else None
        width = size or 1
        lo = a if isinstance(a, list) else [a] * width
        hi = b if isinstance(b, list) else [b] * width
        for x, y in zip(lo, hi):
            if dist == "normal" and y < 0:
                spec.fail(dist, f"the standard deviation must be >= 0, got {y:g}")
            if dist != "normal" and y < x:
                spec.fail(dist, f"high must be >= low, got [{x:g}, {y:g}]")
            if dist == "log_uniform" and x <= 0:
                spec.fail(dist, f"log_uniform needs low > 0, got {x:g}")
        scale = spec.boolean("scale", False)
        per_entry = spec.boolean("per_entry", False)
        base = None
        if scale or per_entry:
            base = base_value(scenario, run, p, overrides, spec.child_key("scale" if scale else "per_entry"),
                              spec.source)
        if per_entry:
            if not isinstance(base, list):
                spec.fail("per_entry", f"the key's value is not a vector (it is {base!r})")
            if size is not None and size != len(base):
                spec.fail(dist, f"has {size} entries, the key's vector {len(base)}")
            size = len(base)
        if scale and size is not None and isinstance(base, list) and size != len(base):
            spec.fail(dist, f"has {size} entries, the key's vector {len(base)}")
        spec.done()
        params.append(RandomParameter(p, dist, a, b, scale, per_entry, size, base))
    params_section.done()
    r.done()
    return params, samples, seed


def _seeds(root: ConfigSection) -> List[int]:
    raw = root.raw("seeds")
    if isinstance(raw, dict):
        s = root.section("seeds")
        count = s.integer("count", lo=1, hi=1_000_000)
        first = s.integer("first", 1, lo=0, hi=2 ** 63 - 1)
        s.done()
        return list(range(first, first + count))
    seeds = root.items("seeds")
    if not seeds:
        root.fail("seeds", "needs at least one seed")
    for i, s in enumerate(seeds):
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ScenarioError(f"{root.source}: seeds[{i}]: must be an integer >= 0, got {s!r}")
    if len(set(seeds)) != len(seeds):
        root.fail("seeds", "has a seed twice")
    return list(seeds)


def _scaled(base: Any, factor: Any, key: str, source: str) -> Any:
    """base x factor: a number times a number, a vector entry by entry (the factor a
    number or a vector of the same length)."""
    if isinstance(factor, list):
        if not isinstance(base, list) or len(base) != len(factor):
            raise ScenarioError(f"{source}: {key}: a vector factor needs a vector value of {len(factor)} "
                                f"entries (the key's value: {base!r})")
        return [float(x) * float(f) for x, f in zip(base, factor)]
    if not isinstance(factor, (int, float)) or isinstance(factor, bool):
        raise ScenarioError(f"{source}: {key}: a factor must be a number or a vector, got {factor!r}")
    if isinstance(base, list):
        return [float(x) * float(factor) for x in base]
    return float(base) * float(factor)


def base_value(scenario: Scenario, run: str, path: str, overrides: Dict[str, Any], key: str, source: str) -> Any:
    """The value `path` has in the run before the study changes it (what `scale` multiplies):
    the study's `overrides`, else the run's (or scenario's) override of the config key,
    else the config file's value; a scenario path is read from the scenario file. Errors
    name `key` of the study file `source`."""
    if path in overrides:
        return _numeric(overrides[path], key, source, path)
    parts = _path_parts(path)
    r = scenario.run(run)
    if parts[0] in ("controller_overrides", "plant_overrides"):
        dotted = ".".join(str(p) for p in parts[1:])
        own = r.controller_overrides if parts[0] == "controller_overrides" else r.plant_overrides
        if dotted in own:
            return _numeric(own[dotted][0], key, source, path)
        config = scenario.controller if parts[0] == "controller_overrides" else scenario.plant
        node: Any = yaml.safe_load(config.read_text())
        for part in parts[1:]:
            if not isinstance(node, dict) or part not in node:
                raise ScenarioError(f"{source}: {key}: {config} has no key {dotted!r} to scale")
            node = node[part]
        return _numeric(node, key, source, path)
    document = scenario.document
    run_doc = document["runs"][[x.name for x in scenario.runs].index(run)]
    node = run_doc if parts[0] in ("seed", "tasks", "plant_surfaces") else document
    if parts[0] == "seed" and "seed" not in run_doc:
        node = document
    for part in parts:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            raise ScenarioError(f"{source}: {key}: the scenario has no {path!r} to scale") from None
    return _numeric(node, key, source, path)


def _numeric(v: Any, key: str, source: str, path: str) -> Any:
    out = value(copy.deepcopy(v), key, source)
    entries = out if isinstance(out, list) else [out]
    if not entries or not all(isinstance(e, (int, float)) and not isinstance(e, bool) for e in entries):
        raise ScenarioError(f"{source}: {key}: {path} is {v!r}, not a number or a vector of numbers")
    return out
