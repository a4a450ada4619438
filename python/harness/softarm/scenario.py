"""Scenario files (config/scenarios/*.yaml): one experiment, one or more runs.

A scenario names the configs (paths relative to the scenario file), the clock,
the duration, the seed, the task commands with their times, the metrics window
and the acceptance thresholds. Every run of it starts the plant, the daemon
and the logger afresh. The format (every key is checked; an unknown key, a
missing one, a wrong type or an out-of-range value is a ScenarioError naming
the dotted key, before any process starts)::

    name: curvature_tracking          # used in run directories
    description: free text
    experiment: curvature             # curvature | surface | identification
    controller: ../controller.yaml    # the daemon's config
    plant: ../plant.yaml              # the plant's config
    plant_surfaces: [wall]            # optional: the plant's obstacles are these
                                      # surfaces of the controller config (one
                                      # source of truth); [] for none
    clock: sim                        # sim (default) | wall
    duration: 12.0                    # simulated seconds per run
    seed: 1                           # the plant's noise seed (a run may override)
    wall_timeout: 120                 # optional: give up after this many wall seconds
    controller_overrides: {...}       # optional, for every run (a run's own apply after)
    plant_overrides: {...}            # optional, for every run
    valve_bridge: ../valves.yaml      # optional: softarm-valves' config, for runs with `valves`
    metrics:
      window: [3.0, 12.0]             # curvature: seconds after the task's acceptance
    runs:
      - name: without_integral
        seed: 1                       # optional
        plant_surfaces: [circle]      # optional, replaces the scenario's
        controller_overrides: {controller.impedance.damping: [1.0, 1.0]}   # optional
        plant_overrides: {plant.mocap.dropout: 0.0}                        # optional
        valves: festo_cpx             # optional (wall clock): the chain daemon -> softarm-valves
                                      # -> Modbus TCP -> terminal emulator of this profile -> plant
                                      # (festo_cpx | festo_vtem | generic); absent: the direct path
        tasks:
          - {at: 0.2, mode: curvature, reference: cosine, offset: pi/20,
             amplitude: pi/24, period: 3.0, use_integral: false}
    acceptance: {...}                 # per experiment, see ACCEPTANCE_KEYS

Numbers may be written as arithmetic of numbers and `pi` ("pi/20"). Task
modes: curvature (reference constant: q; cosine: offset, amplitude, period;
sampled: times, values), impedance (surface, x_approach and x_target, or
neither for the controller's defaults), pressure (pressures: 2n chamber
pressures), pressure_pulses (a pulse train per segment, expanded into
pressure tasks: segments, amplitude, width, gap, count, alternate, bias),
hold, idle, reset_fault. `use_integral` (default true) applies to curvature
and impedance.
"""

from __future__ import annotations

import ast
import copy
import math
import operator
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import yaml

__all__ = ["ACCEPTANCE_KEYS", "ConfigSection", "EXPERIMENTS", "Run", "Scenario", "ScenarioError", "TaskSpec",
           "load_scenario", "load_scenario_document", "name_and_description", "override_run", "read_document"]

EXPERIMENTS = ("curvature", "surface", "identification")
TASK_MODES = ("curvature", "impedance", "pressure", "pressure_pulses", "hold", "idle", "reset_fault")
REFERENCES = ("constant", "cosine", "sampled")
VALVE_PROFILES = ("festo_cpx", "festo_vtem", "generic")  # softarm-valves' terminal profiles (docs/VALVES.md)

# The acceptance keys of each experiment (all optional) and what they mean.
ACCEPTANCE_KEYS: Dict[str, Dict[str, str]] = {
    "curvature": {
        "E_reduction": "{baseline: RUN, improved: RUN, at_least: r}: E(improved) <= (1 - r) E(baseline)",
        "max_E": "every run's E [rad] at most this",
        "E_within": "{reference: RUN, runs: [RUN, ...], fraction: r}: |E(run) - E(reference)| <= r E(reference)",
    },
    "surface": {
        "arrive_within": "ARRIVED at most this many seconds after the task [s]",
        "min_contact_fraction": "fraction of the EXPLORING time in contact (plant truth), at least",
        "keep_contact": "true: in contact from ARRIVED to the end, never left EXPLORING for APPROACHING",
        "max_tangential_error": "final |n_par^T (x - x_d)| [m]; default: the controller's contact.epsilon",
        "max_penetration": "deepest penetration over the run [m]",
    },
    "identification": {
        "pressures_applied": "true: every pressure task's chamber pressures reached the valves",
        "min_peak_response": "each pulsed segment's peak |q| during its own pulses, at least [rad]",
        "no_fault": "true: the controller never entered FAULT",
    },
}


class ScenarioError(ValueError):
    """A bad scenario: the message is `<file>: <dotted key>: <problem>`."""


# ---- numbers: plain, or arithmetic of numbers and pi ---------------------------------------
_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.Pow: operator.pow, ast.USub: operator.neg,
        ast.UAdd: operator.pos}


def _evaluate(node: ast.AST) -> float:
    if isinstance(node, ast.Expression):
        return _evaluate(node.body)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
            and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id == "pi":
        return math.pi
    if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_evaluate(node.left), _evaluate(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_evaluate(node.operand))
    raise ValueError("not arithmetic of numbers and pi")


# ---- a strict reader over the parsed YAML, naming dotted keys ------------------------------
class _Section:
    def __init__(self, node: Any, key: str, source: str):
        self.source, self.key = source, key
        if not isinstance(node, dict):
            self.fail_self("must be a map")
        self.node = node
        self._used: set = set()

    def child_key(self, name: str) -> str:
        return f"{self.key}.{name}" if self.key else name

    def fail(self, name: str, problem: str):
        raise ScenarioError(f"{self.source}: {self.child_key(name)}: {problem}")

    def fail_self(self, problem: str):
        raise ScenarioError(f"{self.source}: {self.key or '(document)'}: {problem}")

    def has(self, name: str) -> bool:
        return name in self.node

    def raw(self, name: str, default: Any = ...) -> Any:
        self._used.add(name)
        if name not in self.node:
            if default is ...:
                self.fail(name, "is missing")
            return default
        return self.node[name]

    def done(self) -> None:
        unknown = [k for k in self.node if k not in self._used]
        if unknown:
            self.fail(str(unknown[0]), "unknown key")

    def section(self, name: str, default: Any = ...) -> "_Section":
        return _Section(self.raw(name, default), self.child_key(name), self.source)

    def number(self, name: str, default: Any = ..., lo: float = -math.inf, hi: float = math.inf,
               lo_open: bool = False) -> float:
        return _number(self.raw(name, default), self.child_key(name), self.source, lo, hi, lo_open)

    def integer(self, name: str, default: Any = ..., lo: int = -(2 ** 62), hi: int = 2 ** 62) -> int:
        v = self.raw(name, default)
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(name, f"must be an integer, got {v!r}")
        if not lo <= v <= hi:
            self.fail(name, f"must be in [{lo}, {hi}], got {v}")
        return v

    def boolean(self, name: str, default: Any = ...) -> bool:
        v = self.raw(name, default)
        if not isinstance(v, bool):
            self.fail(name, f"must be true or false, got {v!r}")
        return v

    def string(self, name: str, default: Any = ...) -> str:
        v = self.raw(name, default)
        if not isinstance(v, str) or not v.strip():
            self.fail(name, f"must be a non-empty string, got {v!r}")
        return v

    def choice(self, name: str, allowed: Sequence[str], default: Any = ...) -> str:
        v = self.raw(name, default)
        if v not in allowed:
            self.fail(name, f"must be one of {', '.join(allowed)}, got {v!r}")
        return v

    def numbers(self, name: str, default: Any = ..., size: Optional[int] = None,
                lo: float = -math.inf, hi: float = math.inf) -> List[float]:
        v = self.raw(name, default)
        key = self.child_key(name)
        if not isinstance(v, list):
            raise ScenarioError(f"{self.source}: {key}: must be a list of numbers, got {v!r}")
        if size is not None and len(v) != size:
            raise ScenarioError(f"{self.source}: {key}: has {len(v)} entries, expected {size}")
        return [_number(x, f"{key}[{i}]", self.source, lo, hi) for i, x in enumerate(v)]

    def items(self, name: str, default: Any = ...) -> List[Any]:
        v = self.raw(name, default)
        if not isinstance(v, list):
            self.fail(name, f"must be a list, got {v!r}")
        return v


# The same strict reader for other YAML configs (softarm.mocap.config): errors are
# ScenarioError with the message `<file>: <dotted key>: <problem>`.
ConfigSection = _Section


def _number(v: Any, key: str, source: str, lo: float = -math.inf, hi: float = math.inf,
            lo_open: bool = False) -> float:
    if isinstance(v, bool):
        raise ScenarioError(f"{source}: {key}: must be a number, got {v!r}")
    if isinstance(v, (int, float)):
        x = float(v)
    elif isinstance(v, str):
        try:
            x = _evaluate(ast.parse(v.strip(), mode="eval"))
        except (SyntaxError, ValueError, ZeroDivisionError, OverflowError):
            raise ScenarioError(f"{source}: {key}: must be a number (or arithmetic of numbers "
                                f"and pi), got {v!r}") from None
    else:
        raise ScenarioError(f"{source}: {key}: must be a number, got {v!r}")
    if not math.isfinite(x):
        raise ScenarioError(f"{source}: {key}: must be finite, got {v!r}")
    if x < lo or x > hi or (lo_open and x == lo):
        left = "(" if lo_open else "["
        raise ScenarioError(f"{source}: {key}: must be in {left}{lo:g}, {hi:g}], got {x:g}")
    return x


# ---- the scenario -----------------------------------------------------------------------------
@dataclass
class TaskSpec:
    """One task command of a run: when (sim seconds) and what.

    `fields` holds the mode's values, already checked for type and range; the
    size checks against the arm (n) are made by Run.messages() once the
    configs are loaded.
    """

    at: float
    mode: str
    key: str  # its dotted key in the scenario file, for errors
    fields: Dict[str, Any] = field(default_factory=dict)


@dataclass
class Run:
    name: str
    key: str
    seed: int
    tasks: List[TaskSpec]
    # dotted config key -> (value, where the override is written in the scenario file)
    controller_overrides: Dict[str, Tuple[Any, str]]
    plant_overrides: Dict[str, Tuple[Any, str]]
    plant_surfaces: Optional[List[str]]  # None: the plant config's own surfaces
    plant_surfaces_key: str
    valves: Optional[str] = None  # terminal profile of the valve chain; None: the direct path


@dataclass
class Scenario:
    path: Path
    name: str
    description: str
    experiment: str
    controller: Path
    plant: Path
    plant_surfaces: Optional[List[str]]
    clock: str
    duration: float
    wall_timeout: float
    window: Optional[Tuple[float, float]]
    runs: List[Run]
    acceptance: Dict[str, Any]
    document: Dict[str, Any]  # the parsed file, as written into the run directory
    valve_bridge: Optional[Path] = None  # softarm-valves' config (runs with `valves`)

    def run(self, name: str) -> Run:
        for r in self.runs:
            if r.name == name:
                return r
        raise KeyError(name)


def load_scenario(path: "os.PathLike[str] | str") -> Scenario:
    """Reads and checks a scenario file (ScenarioError names the key on any problem)."""
    path = Path(path).resolve()
    return load_scenario_document(read_document(path), path)


def read_document(path: Path) -> Any:
    """The parsed YAML of a file; ScenarioError if it cannot be read or parsed."""
    source = str(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ScenarioError(f"{source}: cannot read: {e.strerror}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ScenarioError(f"{source}: not valid YAML: {e}") from None


def name_and_description(root: "_Section") -> Tuple[str, str]:
    """The `name` (it names directories) and the optional free-text `description`."""
    name = root.string("name")
    if not all(c.isalnum() or c in "_-." for c in name):
        root.fail("name", f"must be letters, digits, _ - . only (it names directories), got {name!r}")
    description = root.raw("description", "")
    if not isinstance(description, str):
        root.fail("description", "must be a string")
    return name, description


def load_scenario_document(document: Any, path: "os.PathLike[str] | str") -> Scenario:
    """Checks a parsed scenario document as if it were the file at `path` (its config
    paths are relative to that file's directory; errors name `path`)."""
    path = Path(path).resolve()
    source = str(path)
    root = _Section(document, "", source)
    name, description = name_and_description(root)
    experiment = root.choice("experiment", EXPERIMENTS)
    controller = _config_path(root, "controller", path.parent)
    plant = _config_path(root, "plant", path.parent)
    plant_surfaces = _surface_names(root)
    clock = root.choice("clock", ("sim", "wall"), "sim")
    duration = root.number("duration", lo=0.0, hi=3600.0, lo_open=True)
    seed = root.integer("seed", 1, lo=0, hi=2 ** 63 - 1)
    default_timeout = 30.0 + (10.0 if clock == "sim" else 2.0) * duration
    wall_timeout = root.number("wall_timeout", default_timeout, lo=0.0, hi=86400.0, lo_open=True)

    window = None
    metrics = root.section("metrics", {})
    if metrics.has("window"):
        w = metrics.numbers("window", size=2, lo=0.0)
        if w[1] <= w[0]:
            metrics.fail("window", f"must be [start, end] with end > start, got {w}")
        window = (w[0], w[1])
    metrics.done()
    if experiment == "curvature" and window is None:
        root.fail("metrics.window", "is missing (curvature: the window of E after the task)")

    common = (_overrides(root, "controller_overrides"), _overrides(root, "plant_overrides"))
    runs_raw = root.items("runs")
    if not runs_raw:
        root.fail("runs", "needs at least one run")
    runs = []
    for i, item in enumerate(runs_raw):
        runs.append(_load_run(_Section(item, f"runs[{i}]", source), seed, duration, common,
                              (plant_surfaces, "plant_surfaces")))
    names = [r.name for r in runs]
    for i, r in enumerate(runs):
        if names.index(r.name) != i:
            raise ScenarioError(f"{source}: runs[{i}].name: {r.name!r} is used twice")

    valve_bridge = _config_path(root, "valve_bridge", path.parent) if root.has("valve_bridge") else None
    for r in runs:
        if r.valves is None:
            continue
        if clock != "wall":
            raise ScenarioError(f"{source}: {r.key}.valves: the valve chain runs on the wall clock "
                                f"(the bridge and the terminal have no simulated time); set clock: wall")
        if valve_bridge is None:
            root.fail("valve_bridge", f"is missing: run {r.name!r} drives the valves through softarm-valves, "
                                      f"which needs its config file")
    acceptance = _load_acceptance(root.section("acceptance", {}), experiment, names)
    if window is not None:
        for r in runs:
            first = min((t.at for t in r.tasks), default=0.0)
            if first + window[1] > duration + 1e-9:
                root.fail("metrics.window", f"ends at {window[1]:g} s after the task at {first:g} s of "
                                            f"run {r.name!r}, beyond duration {duration:g} s")
    root.done()
    return Scenario(path, name, description, experiment, controller, plant, plant_surfaces, clock,
                    duration, wall_timeout, window, runs, acceptance, document, valve_bridge)


def _surface_names(section: _Section) -> Optional[List[str]]:
    if not section.has("plant_surfaces"):
        return None
    items = section.items("plant_surfaces")
    key = section.child_key("plant_surfaces")
    for i, s in enumerate(items):
        if not isinstance(s, str) or not s:
            raise ScenarioError(f"{section.source}: {key}[{i}]: must be a surface name, got {s!r}")
    return list(items)


def _config_path(root: _Section, name: str, base: Path) -> Path:
    rel = root.string(name)
    p = (base / rel).resolve()
    if not p.is_file():
        root.fail(name, f"no such file: {p}")
    return p


def _overrides(section: _Section, name: str) -> Dict[str, Tuple[Any, str]]:
    """dotted config key -> (value, the override's own dotted key in the scenario file)."""
    raw = section.raw(name, {})
    if not isinstance(raw, dict):
        section.fail(name, "must be a map of dotted config keys to values")
    for k in raw:
        if not isinstance(k, str) or not k or any(not part for part in k.split(".")):
            section.fail(name, f"key {k!r} must be a dotted config key such as controller.filter.zeta")
    return {k: (v, f"{section.child_key(name)}.{k}") for k, v in raw.items()}


def _load_run(run: _Section, seed: int, duration: float, common: Tuple[Dict[str, Any], Dict[str, Any]],
              surfaces: Tuple[Optional[List[str]], str]) -> Run:
    name = run.string("name")
    if not all(c.isalnum() or c in "_-." for c in name):
        run.fail("name", f"must be letters, digits, _ - . only (it names a directory), got {name!r}")
    run_seed = run.integer("seed", seed, lo=0, hi=2 ** 63 - 1)
    controller_overrides = {**common[0], **_overrides(run, "controller_overrides")}
    plant_overrides = {**common[1], **_overrides(run, "plant_overrides")}
    own_surfaces = _surface_names(run)
    plant_surfaces = (own_surfaces, run.child_key("plant_surfaces")) if own_surfaces is not None else surfaces
    valves = run.choice("valves", VALVE_PROFILES) if run.has("valves") else None
    tasks_raw = run.items("tasks")
    if not tasks_raw:
        run.fail("tasks", "needs at least one task")
    tasks = [_load_task(_Section(t, f"{run.child_key('tasks')}[{j}]", run.source), duration)
             for j, t in enumerate(tasks_raw)]
    for a, b in zip(tasks, tasks[1:]):
        if b.at < a.at:
            raise ScenarioError(f"{run.source}: {b.key}.at: tasks must be in time order "
                                f"({b.at:g} s after {a.at:g} s)")
    run.done()
    return Run(name, run.key, run_seed, tasks, controller_overrides, plant_overrides, plant_surfaces[0],
               plant_surfaces[1], valves)


def _load_task(t: _Section, duration: float) -> TaskSpec:
    at = t.number("at", lo=0.0, hi=duration)
    mode = t.choice("mode", TASK_MODES)
    f: Dict[str, Any] = {}
    if mode == "curvature":
        ref = t.choice("reference", REFERENCES)
        f["reference"] = ref
        if ref == "constant":
            q = t.raw("q")
            f["q"] = (t.numbers("q") if isinstance(q, list) else t.number("q"))
        elif ref == "cosine":
            f["offset"] = t.number("offset")
            f["amplitude"] = t.number("amplitude")
            f["period"] = t.number("period", lo=0.0, lo_open=True)
        else:
            f["times"] = t.numbers("times", lo=0.0)
            if not f["times"]:
                t.fail("times", "needs at least one sample")
            if any(b <= a for a, b in zip(f["times"], f["times"][1:])):
                t.fail("times", "must be strictly increasing")
            rows = t.items("values")
            if len(rows) != len(f["times"]):
                t.fail("values", f"has {len(rows)} rows, expected one per time ({len(f['times'])})")
            key = t.child_key("values")
            values = []
            for i, row in enumerate(rows):
                if not isinstance(row, list):
                    raise ScenarioError(f"{t.source}: {key}[{i}]: must be a list of numbers")
                values.append([_number(x, f"{key}[{i}][{j}]", t.source) for j, x in enumerate(row)])
            f["values"] = values
        f["use_integral"] = t.boolean("use_integral", True)
    elif mode == "impedance":
        f["surface"] = t.raw("surface", "")
        if not isinstance(f["surface"], str):
            t.fail("surface", "must be a surface name of the controller config")
        has_a, has_t = t.has("x_approach"), t.has("x_target")
        if has_a != has_t:
            t.fail("x_target" if has_a else "x_approach", "give x_approach and x_target together, or neither")
        if has_a:
            f["x_approach"] = t.numbers("x_approach", size=2)
            f["x_target"] = t.numbers("x_target", size=2)
        f["use_integral"] = t.boolean("use_integral", True)
    elif mode == "pressure":
        f["pressures"] = t.numbers("pressures", lo=0.0)
    elif mode == "pressure_pulses":
        segs = t.items("segments", None) if t.has("segments") else None
        if segs is not None:
            key = t.child_key("segments")
            for i, s in enumerate(segs):
                if isinstance(s, bool) or not isinstance(s, int) or s < 1:
                    raise ScenarioError(f"{t.source}: {key}[{i}]: must be a segment number (1..n), got {s!r}")
            if not segs:
                t.fail("segments", "needs at least one segment")
        f["segments"] = segs
        f["amplitude"] = t.number("amplitude", lo=0.0, lo_open=True)
        f["width"] = t.number("width", lo=0.0, lo_open=True)
        f["gap"] = t.number("gap", lo=0.0)
        f["count"] = t.integer("count", lo=1, hi=1000)
        f["alternate"] = t.boolean("alternate", True)
        f["bias"] = t.number("bias", None) if t.has("bias") else None
    t.done()
    return TaskSpec(at, mode, t.key, f)


def _load_acceptance(a: _Section, experiment: str, run_names: List[str]) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    allowed = ACCEPTANCE_KEYS[experiment]
    for k in a.node:
        if k not in allowed:
            a.fail(str(k), f"unknown key (the {experiment} experiment knows: {', '.join(allowed)})")
    if experiment == "curvature":
        if a.has("E_reduction"):
            r = a.section("E_reduction")
            base = r.choice("baseline", run_names)
            improved = r.choice("improved", run_names)
            if base == improved:
                r.fail("improved", "must be another run than the baseline")
            out["E_reduction"] = {"baseline": base, "improved": improved,
                                  "at_least": r.number("at_least", 0.0, lo=0.0, hi=1.0)}
            r.done()
        if a.has("max_E"):
            out["max_E"] = a.number("max_E", lo=0.0, lo_open=True)
        if a.has("E_within"):
            w = a.section("E_within")
            reference = w.choice("reference", run_names)
            compared = w.items("runs")
            key = w.child_key("runs")
            if not compared:
                w.fail("runs", "needs at least one run")
            for i, name in enumerate(compared):
                if name not in run_names or name == reference:
                    raise ScenarioError(f"{a.source}: {key}[{i}]: must be a run other than the reference "
                                        f"(one of: {', '.join(n for n in run_names if n != reference)}), "
                                        f"got {name!r}")
            out["E_within"] = {"reference": reference, "runs": list(compared),
                               "fraction": w.number("fraction", lo=0.0, lo_open=True)}
            w.done()
    elif experiment == "surface":
        if a.has("arrive_within"):
            out["arrive_within"] = a.number("arrive_within", lo=0.0, lo_open=True)
        if a.has("min_contact_fraction"):
            out["min_contact_fraction"] = a.number("min_contact_fraction", lo=0.0, hi=1.0)
        if a.has("keep_contact"):
            out["keep_contact"] = a.boolean("keep_contact")
        if a.has("max_tangential_error"):
            out["max_tangential_error"] = a.number("max_tangential_error", lo=0.0, lo_open=True)
        if a.has("max_penetration"):
            out["max_penetration"] = a.number("max_penetration", lo=0.0)
    else:
        if a.has("pressures_applied"):
            out["pressures_applied"] = a.boolean("pressures_applied")
        if a.has("min_peak_response"):
            out["min_peak_response"] = a.number("min_peak_response", lo=0.0, lo_open=True)
        if a.has("no_fault"):
            out["no_fault"] = a.boolean("no_fault")
    a.done()
    return out


# ---- configs with overrides -------------------------------------------------------------------
def apply_overrides(document: Dict[str, Any], overrides: Dict[str, Tuple[Any, str]], source: str,
                    base_name: str) -> Dict[str, Any]:
    """A copy of `document` with dotted keys replaced; each key must exist in it already
    (so a typo is an error, not a silently ignored addition)."""
    out = copy.deepcopy(document)
    for dotted, (value, key) in overrides.items():
        node = out
        parts = dotted.split(".")
        for depth, part in enumerate(parts):
            if not isinstance(node, dict) or part not in node:
                where = ".".join(parts[:depth]) or "the top level"
                raise ScenarioError(f"{source}: {key}: {base_name} has no key {part!r} under {where}")
            if depth == len(parts) - 1:
                node[part] = value
            else:
                node = node[part]
    return out


# ---- one run with values replaced (studies: softarm sweep, softarm.closed_loop) -------------
# The keys a run of the scenario file has itself; a study's dotted path that starts
# with one of them is written into the run, any other into the scenario's top level.
_RUN_KEYS = ("seed", "tasks", "plant_surfaces", "controller_overrides", "plant_overrides", "valves")
_OVERRIDE_MAPS = ("controller_overrides", "plant_overrides")
# Acceptance checks that compare two or more runs.
_CROSS_RUN_CHECKS = ("E_reduction", "E_within")


def _path_parts(dotted: str) -> List[Any]:
    """'tasks[0].amplitude' -> ['tasks', 0, 'amplitude']."""
    parts: List[Any] = []
    for piece in dotted.split("."):
        name, _, rest = piece.partition("[")
        if not name:
            raise ValueError(f"{dotted!r}: empty key")
        parts.append(name)
        while rest:
            index, close, rest = rest.partition("]")
            if not close or not index.isdigit() or (rest and not rest.startswith("[")):
                raise ValueError(f"{dotted!r}: bad index in {piece!r} (write tasks[0].amplitude)")
            parts.append(int(index))
            rest = rest[1:]
    return parts


def override_run(scenario: Scenario, run: Optional[str], overrides: Dict[str, Any]) -> Scenario:
    """The scenario reduced to one run (its name; None: the only run, or the first) with
    values replaced, checked like a file (ScenarioError naming the key).

    Each key of `overrides` is a dotted path as the scenario file spells it, seen from
    the run: ``seed``, ``tasks[0].amplitude``, ``plant_surfaces``, and
    ``controller_overrides.<config key>`` / ``plant_overrides.<config key>`` (the config
    key itself, e.g. ``controller.curvature.integral_gain``, must exist in the config
    file: that is checked when the run is prepared); a path that is not a run key goes
    to the scenario's top level (``duration``, ``metrics.window``, ``acceptance...``).
    Apart from the override maps, the path must exist already: a typo is an error.
    Acceptance checks that compare runs (E_reduction, E_within) are dropped: the other
    run is not there."""
    source = f"{scenario.path} (overridden)"
    names = [r.name for r in scenario.runs]
    if run is None:
        run = names[0]
    if run not in names:
        raise ScenarioError(f"{scenario.path}: runs: no run named {run!r} (runs: {', '.join(names)})")
    document = copy.deepcopy(scenario.document)
    run_doc = document["runs"][names.index(run)]
    document["runs"] = [run_doc]
    # Checks that compare this run with another one need that run: they are dropped.
    acceptance = document.get("acceptance")
    if isinstance(acceptance, dict):
        for key in _CROSS_RUN_CHECKS:
            acceptance.pop(key, None)
    for dotted, value in overrides.items():
        try:
            parts = _path_parts(str(dotted))
        except ValueError as e:
            raise ScenarioError(f"{source}: {e}") from None
        if parts[0] in _OVERRIDE_MAPS:
            if len(parts) < 2 or not all(isinstance(p, str) for p in parts[1:]):
                raise ScenarioError(f"{source}: {dotted}: write {parts[0]}.<dotted config key>")
            run_doc.setdefault(parts[0], {})
            if not isinstance(run_doc[parts[0]], dict):
                raise ScenarioError(f"{source}: runs[{run}].{parts[0]}: must be a map")
            # The scenario-wide map applies first (scenario._load_run): the run's own entry wins.
            run_doc[parts[0]][".".join(parts[1:])] = copy.deepcopy(value)
            continue
        if parts[0] == "seed" and len(parts) == 1:
            run_doc["seed"] = value
            continue
        node: Any = run_doc if parts[0] in _RUN_KEYS else document
        for depth, part in enumerate(parts):
            where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in parts[:depth]).lstrip(".")
            where = where or ("the run" if node is run_doc else "the top level")
            if isinstance(part, int):
                if not isinstance(node, list) or not 0 <= part < len(node):
                    raise ScenarioError(f"{source}: {dotted}: no entry [{part}] under {where}")
            elif not isinstance(node, dict) or part not in node:
                raise ScenarioError(f"{source}: {dotted}: no key {part!r} under {where}")
            if depth == len(parts) - 1:
                node[part] = copy.deepcopy(value)
            else:
                node = node[part]
    return load_scenario_document(document, scenario.path)
