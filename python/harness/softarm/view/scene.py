"""What `softarm view` logs to Rerun for each message.

Entities (all 2-D, metres, in the world plane of the arm):

- surfaces/<name>            the controller config's surfaces (static): line strips
- arm/estimate               the arm's arcs at the status estimate q, through the
  arm/estimate/frames        controller config's model (frames 0..n: segment tips)
- arm/truth, arm/truth/frames  the same at the plant's true q (SOFTARM_PLANT_STATE),
                             through the plant's model where its config is known
- points/x, points/x_d       end effector and set point (status)
- points/x_t                 the target on the surface (impedance task, or config default)
- contact/force              the sensed contact force, an arrow at x (scaled, see FORCE_SCALE)
- q/<i>/estimate, q/<i>/reference, tau/<i>, pressure/<i>a|b, pressure_true/<i>a|b   scalars
- state                      TextLog: one line per state transition (at its own utime)

Time: one timeline, "time", at each message's utime — a timestamp for realtime
utimes (wall clock), a duration since 0 for a sim clock run. The arcs are drawn
through softarm.Model.forward_kinematics of a finer model (plots.fine_model:
each segment cut into arcs of the same curvature), so no kinematics is redone
in Python; the frames are the model's own frames. Plant states come at the
plant's rate: one in every `truth_every` is drawn.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from softarm.logs import STATE_NAMES, clock_tasks
from softarm.plots import arm_points, fine_model

__all__ = ["FORCE_SCALE", "TIMELINE", "Scene", "surface_points"]

TIMELINE = "time"
FORCE_SCALE = 0.02  # [m/N]: the drawn arrow of the contact force
REALTIME_UTIME = 10 ** 15  # [µs] 2001: a utime above is on a realtime clock, below a sim clock


def surface_points(spec: Dict[str, Any], segments: int = 96) -> np.ndarray:
    """A surface of the config format (circle, line, polyline) as points of a line strip."""
    kind = spec.get("type")
    if kind == "circle":
        a = np.linspace(0.0, 2.0 * np.pi, segments + 1)
        c, r = np.asarray(spec["center"], float), float(spec["radius"])
        return np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)])
    if kind == "line":
        return np.array([spec["a"], spec["b"]], float)
    if kind == "polyline":
        return np.asarray(spec["points"], float)
    raise ValueError(f"surfaces: {spec.get('name')!r} has an unknown type {kind!r}")


class Scene:
    """Logs decoded softarm messages to a Rerun recording stream."""

    def __init__(self, rec, model, surfaces: Sequence[Dict[str, Any]], x_target_default: Sequence[float],
                 plant_model=None, truth_every: int = 20):
        import rerun as rr

        self.rr = rr
        self.rec = rec
        self.model = model
        self.fine = fine_model(model)
        self.plant_model = plant_model if plant_model is not None else model
        self.plant_fine = fine_model(self.plant_model)
        self.x_target_default = np.asarray(x_target_default, float)
        self.x_target = self.x_target_default
        self.truth_every = max(1, int(truth_every))
        self.realtime: Optional[bool] = None
        self.counts: Dict[str, int] = {}
        self._transitions: set = set()
        self._clock_seqs: set = set()
        self._truth_seen = 0
        self._decoders = self._types()
        for spec in surfaces:
            rec.log(f"surfaces/{spec['name']}", rr.LineStrips2D([surface_points(spec)], colors=[[150, 150, 150]],
                                                                 radii=0.002), static=True)

    @staticmethod
    def _types():
        from softarm.controller_status_t import controller_status_t
        from softarm.plant_state_t import plant_state_t
        from softarm.task_command_t import task_command_t

        return {"SOFTARM_STATUS": controller_status_t, "SOFTARM_PLANT_STATE": plant_state_t,
                "SOFTARM_TASK": task_command_t}

    # -- dispatch ---------------------------------------------------------------------------
    def event(self, channel: str, data: bytes) -> None:
        """One bus message; channels the view does not draw are counted and skipped."""
        if channel == "SOFTARM_SIM_CLOCK":
            for task in clock_tasks(data, self._clock_seqs):
                self.task(task)
            return
        kind = self._decoders.get(channel)
        if kind is None:
            return
        try:
            message = kind.decode(data)
        except ValueError:
            return  # not ours (a foreign message on a shared bus): nothing to draw
        self.counts[channel] = self.counts.get(channel, 0) + 1
        if channel == "SOFTARM_STATUS":
            self.status(message)
        elif channel == "SOFTARM_PLANT_STATE":
            self.truth(message)
        else:
            self.task(message)

    def _at(self, utime: int) -> None:
        if self.realtime is None:
            self.realtime = utime >= REALTIME_UTIME
        if self.realtime:
            self.rec.set_time(TIMELINE, timestamp=np.datetime64(int(utime), "us"))
        else:
            self.rec.set_time(TIMELINE, duration=np.timedelta64(int(utime), "us"))

    # -- messages ----------------------------------------------------------------------------
    def task(self, t) -> None:
        """An impedance task moves x_t (a zero target: the config's default, as the daemon takes it)."""
        from softarm.task_command_t import task_command_t as T

        if t.mode != T.MODE_IMPEDANCE:
            return
        self.x_target = (np.asarray(t.x_target, float) if (any(t.x_approach) or any(t.x_target))
                         else self.x_target_default)
        self._at(t.utime)
        self.rec.log("points/x_t", self.rr.Points2D([self.x_target], radii=0.006, colors=[[230, 60, 60]]))

    def status(self, s) -> None:
        rr, rec = self.rr, self.rec
        for tr in s.transitions:  # before _at(s.utime): each at its own time
            key = (tr.utime, tr.from_state, tr.to_state, tr.reason)
            if key in self._transitions:
                continue
            self._transitions.add(key)
            self._at(tr.utime)
            level = "ERROR" if tr.to_state == 4 else "INFO"
            rec.log("state", rr.TextLog(f"{_state(tr.from_state)} -> {_state(tr.to_state)}: {tr.reason}",
                                        level=level))
        self._at(s.utime)
        q = np.asarray(s.q, float)
        if len(q) != self.model.n:
            return  # a daemon of another arm than the config's: no shape to draw
        self._arm("arm/estimate", self.model, self.fine, q, [40, 120, 220])
        x = np.asarray(s.x, float)
        rec.log("points/x", rr.Points2D([x], radii=0.005, colors=[[40, 120, 220]]))
        rec.log("points/x_d", rr.Points2D([s.x_d], radii=0.005, colors=[[40, 180, 80]]))
        if self.counts["SOFTARM_STATUS"] == 1:
            rec.log("points/x_t", rr.Points2D([self.x_target], radii=0.006, colors=[[230, 60, 60]]))
        rec.log("contact/force", rr.Arrows2D(origins=[x], vectors=[np.asarray(s.contact_force) * FORCE_SCALE],
                                             colors=[[230, 140, 20]]))
        for i in range(len(q)):
            rec.log(f"q/{i + 1}/estimate", rr.Scalars(q[i]))
            rec.log(f"q/{i + 1}/reference", rr.Scalars(s.q_ref[i]))
            rec.log(f"tau/{i + 1}", rr.Scalars(s.tau[i]))
        for j, p in enumerate(s.pressures):
            rec.log(f"pressure/{_chamber(j)}", rr.Scalars(p))

    def truth(self, p) -> None:
        self._truth_seen += 1
        if (self._truth_seen - 1) % self.truth_every:
            return
        q = np.asarray(p.q, float)
        if len(q) != self.plant_model.n:
            return
        self._at(p.utime)
        self._arm("arm/truth", self.plant_model, self.plant_fine, q, [160, 160, 160])
        for j, value in enumerate(p.pressures):
            self.rec.log(f"pressure_true/{_chamber(j)}", self.rr.Scalars(value))

    def _arm(self, entity: str, model, fine, q: np.ndarray, color: List[int]) -> None:
        rr = self.rr
        self.rec.log(entity, rr.LineStrips2D([arm_points(fine, q)], colors=[color], radii=0.004))
        frames = model.forward_kinematics(q)[:, :2]
        self.rec.log(f"{entity}/frames", rr.Points2D(frames, radii=0.006, colors=[color],
                                                     labels=[str(i) for i in range(len(frames))]))


def _state(code: int) -> str:
    return STATE_NAMES.get(int(code), str(code))


def _chamber(j: int) -> str:
    """Chamber j of the message's order: segment j//2 + 1, chamber a (even j) or b."""
    return f"{j // 2 + 1}{'ab'[j % 2]}"
