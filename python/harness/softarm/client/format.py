"""The text of `softarm status`: one screen of a daemon's Status."""

from __future__ import annotations

from typing import Dict, List

import numpy as np

from softarm.client.status import Status

__all__ = ["format_status", "grouped_counters"]


def _vector(v, digits: int) -> str:
    return "[" + ", ".join(f"{x:+.{digits}f}" for x in np.asarray(v, float)) + "]"


def grouped_counters(counters: Dict[str, int]) -> Dict[str, Dict[str, int]]:
    """The non-zero counters by group (the part of the name before the first '.')."""
    groups: Dict[str, Dict[str, int]] = {}
    for name, value in counters.items():
        if value:
            group, _, rest = name.partition(".")
            groups.setdefault(group, {})[rest or group] = value
    return groups


def format_status(s: Status, url: str = "") -> str:
    lines: List[str] = []
    source = f" on {url}" if url else ""
    clock = "sim" if s.sim_clock else "wall"
    lines.append(f"softarm-controller{source}: {clock} clock, tick {s.tick}, utime {s.utime}")
    lines.append(f"state      {s.state}   task {s.task_mode}")
    if s.fault_reason:
        lines.append(f"fault      {s.fault_reason}")
    lines.append(f"q          {_vector(s.q, 4)} rad")
    if s.task_mode == "CURVATURE":
        lines.append(f"q_ref      {_vector(s.q_ref, 4)} rad")
    lines.append(f"x          {_vector(s.x, 4)} m   x_d {_vector(s.x_d, 4)} m")
    contact = "in contact" if s.in_contact else "no contact"
    lines.append(f"contact    {contact}, force {_vector(s.contact_force, 3)} N")
    saturated = [i + 1 for i, v in enumerate(s.saturated) if v]
    lines.append(f"pressures  {_vector(s.pressures, 1)} kPa"
                 + (f"   saturated segments {saturated}" if saturated else ""))
    lines.append(f"mocap age  {s.mocap_age * 1e3:.1f} ms   overruns {s.overruns}")
    if s.task_taken_id >= 0 or s.task_refused_id >= 0:
        refused = (f", last refused {s.task_refused_id}: {s.task_refused_reason}"
                   if s.task_refused_id >= 0 else "")
        lines.append(f"tasks      last taken {s.task_taken_id}{refused}")
    if s.last_rejection:
        lines.append(f"rejection  {s.last_rejection}")
    lines.append("channels   name        accepted  rejected      rate   last rejection")
    for name, c in s.channels.items():
        rate = s.rates.get(name)
        rate_text = f"{rate:7.1f}/s" if rate is not None else "      ?  "
        lines.append(f"           {name:<10} {c.accepted:9d} {c.rejected:9d} {rate_text}   {c.last_rejection}")
    if "status" in s.rates:
        lines.append(f"status     {s.rates['status']:.1f}/s")
    groups = grouped_counters(s.counters)
    if groups:
        lines.append("counters")
        for group, values in groups.items():
            lines.append(f"  {group:<11}" + ", ".join(f"{k} {v}" for k, v in values.items()))
    return "\n".join(lines)
