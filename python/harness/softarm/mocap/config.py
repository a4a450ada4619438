"""softarm-mocap's config file (config/mocap.yaml, docs/MOCAP.md), read strictly.

Every key is checked before anything connects: an unknown key, a missing one,
a wrong type or an out-of-range value is a MocapConfigError whose message is
`<file>: <dotted key>: <problem>` (the command lines print it and exit 2).
The rig's address has no default: a network backend without `hostname` is an
error (shipped examples and tests use 127.0.0.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np
import yaml

from softarm.mocap.transforms import AXIS_PRESETS, PLANE_NORMALS, BodyTransform, quaternion_to_matrix
from softarm.scenario import ConfigSection, ScenarioError

__all__ = ["BACKENDS", "BodyConfig", "MocapConfig", "MocapConfigError", "NETWORK_BACKENDS",
           "ReplayConfig", "load_config"]

NETWORK_BACKENDS = ("vicon", "optitrack", "qualisys", "vrpn")
BACKENDS = NETWORK_BACKENDS + ("mock", "replay")
DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"


class MocapConfigError(ValueError):
    """A bad softarm-mocap config: `<file>: <dotted key>: <problem>`."""


@dataclass(frozen=True)
class BodyConfig:
    name: str               # the rig's rigid-body name
    id: int                 # its SOFTARM_MOCAP body id (the daemon's controller.estimator.body_ids)
    transform: BodyTransform


@dataclass(frozen=True)
class ReplayConfig:
    log: Path               # an lcmlog with mocap_frame_t on `channel`
    channel: str
    loop: bool              # start over at the end (else the bridge exits 0 there)


@dataclass
class MocapConfig:
    path: Path
    backend: str
    hostname: Optional[str]
    options: Dict[str, str]             # passed to motioncapture.connect as they are
    replay: Optional[ReplayConfig]
    bodies: List[BodyConfig]
    rotation: np.ndarray                # rig → plane axes
    scale: float
    plane: str
    reference_angle: float              # what mocap-zero makes every body read [rad]
    latency: float                      # subtracted from the receipt stamp [s]
    startup_timeout: float              # [s]
    frame_timeout: float                # no frame this long: the connection is lost [s]
    connect_timeout: float              # a connection not made within this is lost [s]
    reconnect_initial: float            # back-off [s]
    reconnect_max: float
    report_period: float                # console line and SOFTARM_MOCAP_STATUS [s]
    report_gap: float                   # an interval longer than this is a gap [s]
    lcm_url: str
    channel_prefix: str
    zero_offsets: Dict[str, float] = field(default_factory=dict)

    @property
    def mocap_channel(self) -> str:
        return self.channel_prefix + "MOCAP"

    @property
    def status_channel(self) -> str:
        return self.channel_prefix + "MOCAP_STATUS"

    def body_by_id(self) -> Dict[int, BodyConfig]:
        return {b.id: b for b in self.bodies}


def _option_text(value: Any) -> Optional[str]:
    """libmotioncapture reads every option as a string ("true"/"1" for booleans)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return str(value)
    return None


def _rotation(section: ConfigSection, name: str) -> np.ndarray:
    v = section.raw(name, "identity")
    key = section.child_key(name)
    if isinstance(v, str):
        if v not in AXIS_PRESETS:
            section.fail(name, f"must be one of {', '.join(AXIS_PRESETS)} or a 3x3 matrix, got {v!r}")
        return AXIS_PRESETS[v].copy()
    if not (isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) and len(r) == 3 for r in v)):
        section.fail(name, f"must be a preset name or a 3x3 matrix (3 rows of 3), got {v!r}")
    A = np.array([[_num(x, f"{key}[{i}][{j}]", section) for j, x in enumerate(r)]
                  for i, r in enumerate(v)])
    if not (np.allclose(A @ A.T, np.eye(3), atol=1e-6) and np.linalg.det(A) > 0):
        section.fail(name, "is not a rotation matrix (orthonormal, determinant +1)")
    return A


def _num(x: Any, key: str, section: ConfigSection) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise ScenarioError(f"{section.source}: {key}: must be a finite number, got {x!r}")
    return float(x)


def _body(section: ConfigSection, name: str, node: Any, common: Dict[str, Any]) -> BodyConfig:
    if isinstance(node, int) and not isinstance(node, bool):
        node = {"id": node}
    b = ConfigSection(node, section.child_key(name), section.source)
    body_id = b.integer("id", lo=0, hi=2 ** 31 - 1)
    t = np.zeros(3)
    R_ms = np.eye(3)
    if b.has("marker_to_segment"):
        m = b.section("marker_to_segment")
        t = np.array(m.numbers("translation", [0.0, 0.0, 0.0], size=3))
        quat = m.numbers("rotation", [1.0, 0.0, 0.0, 0.0], size=4)
        if abs(np.linalg.norm(quat) - 1.0) > 1e-6:
            m.fail("rotation", f"must be a unit quaternion (w, x, y, z), |q| = {np.linalg.norm(quat):.9g}")
        R_ms = quaternion_to_matrix(quat)
        m.done()
    b.done()
    return BodyConfig(str(name), body_id, BodyTransform(
        axes=common["rotation"], scale=common["scale"], marker_translation=t, marker_rotation=R_ms,
        plane=common["plane"], zero_offset=common["zero_offsets"].get(str(name), 0.0)))


def _load(path: Path) -> MocapConfig:
    source = str(path)
    try:
        document = yaml.safe_load(path.read_text())
    except OSError as e:
        raise ScenarioError(f"{source}: cannot read: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise ScenarioError(f"{source}: not valid YAML: {e}") from None
    top = ConfigSection({} if document is None else document, "", source)

    backend = top.choice("backend", BACKENDS)
    hostname = top.string("hostname", None) if top.has("hostname") else None
    if backend in NETWORK_BACKENDS and hostname is None:
        top.fail("hostname", f"is missing: the {backend} server's address is required (no default; "
                             "e.g. 127.0.0.1 for a server on this host)")
    options: Dict[str, str] = {}
    opts = top.section("options", {})
    for k in list(opts.node):
        if k == "hostname":
            opts.fail(k, "use the top-level hostname key")
        text = _option_text(opts.raw(k))
        if text is None:
            opts.fail(k, "must be a string, number or boolean (libmotioncapture takes strings)")
        options[str(k)] = text
    opts.done()
    if hostname is not None:
        options["hostname"] = hostname

    replay = None
    if backend == "replay":
        r = top.section("replay")
        log = Path(r.string("log"))
        if not log.is_absolute():
            log = path.parent / log
        replay = ReplayConfig(log, r.string("channel", "SOFTARM_MOCAP"), r.boolean("loop", False))
        r.done()
    elif top.has("replay"):
        top.fail("replay", "is for backend: replay only")

    common: Dict[str, Any] = {
        "rotation": _rotation(top, "rotation"),
        "scale": top.number("scale", 1.0, lo=0.0, lo_open=True),
        "plane": top.choice("plane", tuple(PLANE_NORMALS), "xy"),
    }
    zero = top.section("zero_offsets", {})
    bodies_node = top.section("bodies")
    offsets = {str(k): zero.number(k) for k in list(zero.node)}
    for k in offsets:
        if k not in bodies_node.node:
            zero.fail(k, "is not a configured body (bodies)")
    zero.done()
    common["zero_offsets"] = offsets

    if not bodies_node.node:
        top.fail("bodies", "must name at least one rigid body")
    bodies = [_body(bodies_node, str(k), bodies_node.raw(k), common) for k in list(bodies_node.node)]
    bodies_node.done()
    seen: Dict[int, str] = {}
    for b in bodies:
        if b.id in seen:
            bodies_node.fail(f"{b.name}.id", f"{b.id} is also the id of {seen[b.id]}")
        seen[b.id] = b.name

    rc = top.section("reconnect", {})
    reconnect_initial = rc.number("initial_delay", 0.1, lo=0.0, lo_open=True)
    reconnect_max = rc.number("max_delay", 5.0, lo=reconnect_initial)
    rc.done()
    rep = top.section("report", {})
    report_period = rep.number("period", 1.0, lo=0.0, lo_open=True)
    report_gap = rep.number("gap", 0.05, lo=0.0, lo_open=True)
    rep.done()
    lc = top.section("lcm", {})
    lcm_url = lc.string("url", DEFAULT_LCM_URL)
    prefix = lc.string("channel_prefix", "SOFTARM_")
    lc.done()

    config = MocapConfig(
        path=path, backend=backend, hostname=hostname, options=options, replay=replay, bodies=bodies,
        rotation=common["rotation"], scale=common["scale"], plane=common["plane"],
        reference_angle=top.number("reference_angle", 0.0),
        latency=top.number("latency", 0.0, lo=0.0, hi=1.0),
        startup_timeout=top.number("startup_timeout", 5.0, lo=0.0, lo_open=True),
        frame_timeout=top.number("frame_timeout", 1.0, lo=0.0, lo_open=True),
        connect_timeout=top.number("connect_timeout", 5.0, lo=0.0, lo_open=True),
        reconnect_initial=reconnect_initial, reconnect_max=reconnect_max,
        report_period=report_period, report_gap=report_gap, lcm_url=lcm_url, channel_prefix=prefix,
        zero_offsets=offsets)
    top.done()
    return config


def load_config(path: "Path | str") -> MocapConfig:
    """The config at `path`; MocapConfigError naming the key when it is not right."""
    try:
        return _load(Path(path))
    except ScenarioError as e:
        raise MocapConfigError(str(e)) from None
