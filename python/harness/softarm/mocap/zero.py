"""`softarm mocap-zero --config FILE [--duration S] [--lcm-url URL]` (docs/MOCAP.md).

With the arm held straight, every frame's in-plane angle should be the same,
`reference_angle` (the direction of the straight arm: the daemon's
controller.estimator.base_pose[2]), so that every q_i = θ_i − θ_{i−1} reads 0.
The markers are never mounted that well. This averages the running bridge's
SOFTARM_MOCAP frames for `duration` seconds and, per body, finds the zero
offset δ that makes its mean angle read reference_angle:

    δ_new = wrap(δ_applied + wrap(reference_angle − mean angle))

The bridge's frames, not the rig directly: they are exactly what the daemon
reads (axes, scale and marker → segment transforms included), any backend
works, nothing opens a second connection to the lab's server, and the bridge's
SOFTARM_MOCAP_STATUS says which offsets produced them (δ_applied), so the
result is right even if the file was edited since the bridge started. The
angle a zero offset adds is exact (a rotation about the plane's normal), so one
pass suffices.

The offsets are written to the config's top-level `zero_offsets` block (the
rest of the file is kept as it is, comments included), after a copy of the old
file is kept beside it as FILE.<UTC time>.bak. Restart the bridge to apply
them. Exit codes: 0 written; 1 no bridge, a body not tracked, or the arm not
held still; 2 a bad config or usage.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Dict, List

import numpy as np
import yaml

from softarm.mocap.config import MocapConfig, MocapConfigError, load_config
from softarm.mocap.transforms import planar_angle, quaternion_to_matrix, wrap_angle

__all__ = ["add_arguments", "compute_offsets", "new_config_text", "rewrite_zero_offsets", "run_from_args"]

MIN_FRAMES = 10
MAX_SPREAD = 0.02  # [rad], the standard deviation of a body's angle over the window


class ZeroError(RuntimeError):
    pass


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", required=True, help="softarm-mocap's config (its zero_offsets are rewritten)")
    p.add_argument("--duration", type=float, default=2.0, help="seconds of frames to average (default 2)")
    p.add_argument("--lcm-url", default=None, help="LCM URL (default: the config's lcm.url)")


def compute_offsets(config: MocapConfig, angles: Dict[int, List[float]],
                    applied: Dict[int, float]) -> Dict[str, Dict[str, float]]:
    """Per body name: mean and spread of its angle, the offset applied and the new one."""
    result = {}
    for body in config.bodies:
        a = np.asarray(angles.get(body.id, []), float)
        if a.size < MIN_FRAMES:
            raise ZeroError(f"body {body.name} (id {body.id}) tracked in {a.size} frames, "
                            f"need at least {MIN_FRAMES}")
        mean = math.atan2(float(np.sin(a).sum()), float(np.cos(a).sum()))  # circular mean
        spread = float(np.sqrt(np.mean([wrap_angle(x - mean) ** 2 for x in a])))
        old = applied[body.id]
        new = wrap_angle(old + wrap_angle(config.reference_angle - mean))
        result[body.name] = {"mean": mean, "spread": spread, "applied": old, "offset": new}
    return result


def _yaml_key(name: str) -> str:
    return name if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]*", name) else json.dumps(name)


def rewrite_zero_offsets(text: str, offsets: Dict[str, float], stamp: str) -> str:
    """`text` with its top-level zero_offsets block replaced (or appended)."""
    block = [f"zero_offsets:             # [rad], written by softarm mocap-zero at {stamp}"]
    block += [f"  {_yaml_key(name)}: {float(value)!r}" for name, value in offsets.items()]
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if re.match(r"zero_offsets\s*:", line)), None)
    if start is None:
        while lines and not lines[-1].strip():
            lines.pop()
        return "\n".join(lines + [""] + block) + "\n"
    end = start + 1
    last = start
    while end < len(lines) and (not lines[end].strip() or lines[end][0] in " \t#"):
        if lines[end].strip() and lines[end][0] in " \t":
            last = end  # an indented line: still the block (comments after it belong to what follows)
        end += 1
    return "\n".join(lines[:start] + block + lines[last + 1:]) + "\n"


def _collect(config: MocapConfig, url: str, duration: float):
    import lcm

    from softarm.lcmtypes import mocap_bridge_status_t, mocap_frame_t

    bus = lcm.LCM(url)
    ids = {b.id for b in config.bodies}
    angles: Dict[int, List[float]] = {i: [] for i in ids}
    statuses: List = []

    def on_frame(_channel, data):
        for b in mocap_frame_t.decode(data).bodies:
            if b.id in ids and b.tracked:
                angles[b.id].append(planar_angle(quaternion_to_matrix(b.orientation), config.plane))

    def on_status(_channel, data):
        statuses.append(mocap_bridge_status_t.decode(data))

    bus.subscribe(config.mocap_channel, on_frame)
    bus.subscribe(config.status_channel, on_status)
    # A status first: it says the bridge runs, with which bodies and offsets.
    deadline = time.monotonic() + max(5.0, 3.0 * config.report_period)
    while not statuses and time.monotonic() < deadline:
        bus.handle_timeout(100)
    if not statuses:
        raise ZeroError(f"no softarm-mocap status on {config.status_channel} within "
                        f"{max(5.0, 3.0 * config.report_period):g} s: is the bridge running?")
    for v in angles.values():
        v.clear()
    end = time.monotonic() + duration
    while time.monotonic() < end:
        bus.handle_timeout(max(1, int((end - time.monotonic()) * 1000)))
    return angles, statuses[-1]


def run_from_args(args: argparse.Namespace) -> int:
    def fail(message: str, code: int) -> int:
        from softarm.commandline import fail as one_line

        return one_line(f"error: {message}", code, program="softarm mocap-zero")

    try:
        config = load_config(args.config)
    except MocapConfigError as e:
        return fail(str(e), 2)
    if not (args.duration > 0 and math.isfinite(args.duration)):
        return fail(f"--duration must be positive, got {args.duration:g}", 2)
    if config.backend == "replay":
        return fail(f"{config.path}: backend: replay frames are recorded with their offsets; "
                    "zero against the live rig", 2)
    try:
        angles, status = _collect(config, args.lcm_url or config.lcm_url, args.duration)
        by_id = dict(zip(status.body_ids, status.body_zero_offset))
        names = dict(zip(status.body_ids, status.body_names))
        wrong = [b.name for b in config.bodies if names.get(b.id) != b.name]
        if wrong or status.backend == "replay":
            raise ZeroError(f"the running bridge's bodies ({', '.join(status.body_names)}, backend "
                            f"{status.backend}) are not this config's: {', '.join(wrong) or 'replay'}")
        result = compute_offsets(config, angles, by_id)
    except ZeroError as e:
        return fail(str(e), 1)
    moving = [f"{n} ({r['spread']:.4f} rad)" for n, r in result.items() if r["spread"] > MAX_SPREAD]
    if moving:
        return fail(f"the arm was not held still (angle spread above {MAX_SPREAD} rad): "
                    + ", ".join(moving), 1)

    print(f"{'body':<16} {'mean angle':>12} {'spread':>9} {'applied':>12} {'new offset':>12}  [rad]")
    for name, r in result.items():
        print(f"{name:<16} {r['mean']:12.6f} {r['spread']:9.6f} {r['applied']:12.6f} {r['offset']:12.6f}")
    path = Path(config.path)
    now = datetime.now(timezone.utc)
    offsets = {name: r["offset"] for name, r in result.items()}
    text = new_config_text(path.read_text(), offsets, now.strftime("%Y-%m-%d %H:%M:%S UTC"))
    backup = path.with_name(f"{path.name}.{now.strftime('%Y%m%dT%H%M%SZ')}.bak")
    shutil.copy2(path, backup)
    path.write_text(text)
    written = load_config(path).zero_offsets  # the file is still a valid config
    assert all(abs(written[k] - v) < 1e-8 for k, v in offsets.items()), (written, offsets)
    print(f"wrote zero_offsets to {path} (old file: {backup}); restart softarm-mocap to apply them")
    return 0


def new_config_text(text: str, offsets: Dict[str, float], stamp: str) -> str:
    """The config with its zero offsets replaced: the top-level block rewritten in place,
    comments and all; if the file is not written that way (flow style, JSON), the whole
    document re-written, every other key kept (comments are then lost)."""
    document = yaml.safe_load(text) or {}
    wanted = dict(document, zero_offsets=offsets)
    edited = rewrite_zero_offsets(text, offsets, stamp)
    try:
        if yaml.safe_load(edited) == wanted:
            return edited
    except yaml.YAMLError:
        pass
    return yaml.safe_dump(wanted, sort_keys=False, default_flow_style=False)
