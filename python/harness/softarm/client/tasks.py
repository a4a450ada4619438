"""Task messages from typed arguments, checked by the daemon's own Controller first.

TaskBuilder(config) loads the controller config the daemon runs (with the
core's loader, softarm.Controller) and builds task_command_t messages. Every
message is then judged the way the daemon judges it: first its conversion
(sizes, finite values, the reference's own checks — the daemon's
task_conversion.cpp, reasons worded as it words them), then
Controller.submit_* of an in-process Controller built from the same config
(limits, surfaces, reach). A task it refuses raises TaskRejected with that
reason and nothing is sent.

The in-process check knows the config, not the daemon's state: a daemon in
FAULT, or one run with a different config, can still refuse what passes here
(TaskRefused, with the daemon's reason).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np
import yaml

from softarm.client.errors import TaskRejected

__all__ = ["COSINE_DEFAULTS", "TaskBuilder", "default_config"]

# The paper's reference (SPEC 8, config/scenarios/curvature_tracking.yaml):
# q̄_i(t) = π/20 − π/24 cos(2π t / 3 s).
COSINE_DEFAULTS = {"offset": math.pi / 20, "amplitude": math.pi / 24, "period": 3.0}

# Where an installed daemon's config lives (the Debian package; cmake --install).
_INSTALLED_CONFIGS = (Path("/etc/softarm/controller.yaml"), Path("/usr/local/etc/softarm/controller.yaml"))


def default_config() -> Path:
    """The controller config the daemon is shipped with: config/controller.yaml of the
    checkout (softarm.paths.repo_root), else an installed one (/etc/softarm/,
    /usr/local/etc/softarm/)."""
    from softarm import paths

    try:
        return paths.repo_root() / "config" / "controller.yaml"
    except FileNotFoundError:
        for path in _INSTALLED_CONFIGS:
            if path.is_file():
                return path
        raise FileNotFoundError("no controller config: pass --config FILE (the daemon's config; no softarm "
                                "checkout here and none in /etc/softarm or /usr/local/etc/softarm)") from None


def _finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, float))) for a in arrays)


class TaskBuilder:
    """Builds and checks task messages for the arm of one controller config."""

    def __init__(self, config: Union[str, Path, None] = None):
        import softarm

        self.config = Path(config) if config is not None else default_config()
        if not self.config.is_file():
            raise FileNotFoundError(f"{self.config}: no such controller config")
        try:
            # The core's loader names the key. The bridge's freshness is the
            # daemon's to judge at the time: not a property of the task.
            self._controller = softarm.Controller(str(self.config), watch_valves=False)
        except ValueError as e:
            raise ValueError(f"{self.config}: {e}") from None
        self.n = self._controller.n
        self.surfaces = list(self._controller.surfaces)
        document = yaml.safe_load(self.config.read_text())
        actuation = document["controller"]["actuation"]  # the loader above has checked it
        self.p_bias = float(actuation["p_bias"])
        self.p_min = float(actuation["p_min"])
        self.p_max = float(actuation["p_max"])

    # -- messages --------------------------------------------------------------------------
    # Each builds the message as given (sizes included) and then judges it: a
    # wrong size is refused with the daemon's own words, not fixed up here.
    def curvature(self, constant: Union[float, Sequence[float], None] = None,
                  cosine: Union[bool, dict, None] = None,
                  samples: Optional[tuple] = None, integral: bool = True):
        """One of: constant (one q̄ for every segment, or n of them) [rad]; cosine (True for
        the paper's reference, or a dict of offset, amplitude, period); samples =
        (times (k,), values (k, n)) linearly interpolated."""
        from softarm.runconfig import blank_task
        from softarm.task_command_t import task_command_t as T

        given = [x is not None and x is not False for x in (constant, cosine, samples)]
        if sum(given) != 1:
            raise TaskRejected("curvature: give exactly one of constant, cosine, samples")
        t = blank_task(T.MODE_CURVATURE)
        t.use_integral = bool(integral)
        if constant is not None:
            q = np.atleast_1d(np.asarray(constant, float)).reshape(-1)
            if q.size == 1:
                q = np.full(self.n, float(q[0]))
            t.reference, t.num_segments, t.q_constant = T.REFERENCE_CONSTANT, q.size, q.tolist()
        elif cosine is not None and cosine is not False:
            params = dict(COSINE_DEFAULTS)
            if isinstance(cosine, dict):
                unknown = set(cosine) - set(params)
                if unknown:
                    raise TaskRejected(f"curvature cosine: unknown parameter {sorted(unknown)[0]!r} "
                                       f"(offset, amplitude, period)")
                params.update({k: float(v) for k, v in cosine.items() if v is not None})
            t.reference = T.REFERENCE_COSINE
            t.cosine_offset, t.cosine_amplitude = params["offset"], params["amplitude"]
            t.cosine_period = params["period"]
        else:
            times, values = samples
            times = np.asarray(times, float).reshape(-1)
            values = np.asarray(values, float)
            if values.ndim != 2 or values.shape[0] != times.size:
                raise TaskRejected(f"curvature samples: values must be one row per time, got shape "
                                   f"{values.shape} for {times.size} times")
            t.reference, t.num_segments = T.REFERENCE_SAMPLED, int(values.shape[1])
            t.q_constant = [0.0] * t.num_segments  # shares num_segments on the wire; unused
            t.num_samples, t.sample_times, t.sample_values = times.size, times.tolist(), values.tolist()
        return self.check(t)

    def impedance(self, x0: Optional[Sequence[float]] = None, xt: Optional[Sequence[float]] = None,
                  surface: str = "", integral: bool = True):
        """Surface following toward xt from the first contact point x0 (both or neither:
        neither = the config's contact.x0 / x_target) on the named surface ("" = contact.surface)."""
        from softarm.runconfig import blank_task
        from softarm.task_command_t import task_command_t as T

        if (x0 is None) != (xt is None):
            raise TaskRejected("impedance: give both x0 and xt, or neither (the config's contact.x0, x_target)")
        t = blank_task(T.MODE_IMPEDANCE)
        t.use_integral = bool(integral)
        t.surface = surface or ""
        if x0 is not None:
            x0, xt = np.asarray(x0, float).reshape(-1), np.asarray(xt, float).reshape(-1)
            if x0.size != 2 or xt.size != 2:
                raise TaskRejected(f"impedance: x0 and xt are points of the plane (2 numbers), got "
                                   f"{x0.size} and {xt.size}")
            t.x_approach, t.x_target = x0.tolist(), xt.tolist()
        return self.check(t)

    def pressure(self, segment: Optional[int] = None, delta: Optional[float] = None,
                 pressures: Optional[Sequence[float]] = None):
        """Direct chamber pressures [kPa]: either all 2n of them, or segment I (1..n) with
        its chambers at p_bias + delta (chamber a, index 2(I−1)) and p_bias − delta
        (chamber b), every other chamber at p_bias: τ_I = α_I · 2 delta (the core's
        mapping τ_i = α_i (p_2i − p_2i+1), cpp/src/pressure_mapping.cpp)."""
        from softarm.runconfig import blank_task
        from softarm.task_command_t import task_command_t as T

        if (pressures is None) == (segment is None or delta is None):
            raise TaskRejected("pressure: give either pressures (2n values) or segment and delta")
        if pressures is None:
            if int(segment) != segment or not (1 <= int(segment) <= self.n):
                raise TaskRejected(f"pressure: segment {segment}: the arm has segments 1..{self.n}")
            p = np.full(2 * self.n, self.p_bias)
            p[2 * (int(segment) - 1)] = self.p_bias + float(delta)
            p[2 * (int(segment) - 1) + 1] = self.p_bias - float(delta)
        else:
            p = np.asarray(pressures, float).reshape(-1)
        t = blank_task(T.MODE_PRESSURE)
        t.num_chambers, t.pressures = p.size, p.tolist()
        return self.check(t)

    def simple(self, mode: str):
        """hold, idle or reset_fault."""
        from softarm.runconfig import blank_task
        from softarm.task_command_t import task_command_t as T

        modes = {"hold": T.MODE_HOLD, "idle": T.MODE_IDLE, "reset_fault": T.MODE_RESET_FAULT}
        return self.check(blank_task(modes[mode]))

    # -- the check -------------------------------------------------------------------------
    def check(self, m):
        """Raises TaskRejected with the reason the daemon would give; returns m."""
        reason = self.reason(m)
        if reason:
            raise TaskRejected(reason)
        return m

    def reason(self, m) -> Optional[str]:
        """None when the daemon's code takes the message (from a controller not in FAULT),
        else the reason it gives: its conversion (a port of convertTask,
        cpp/apps/controller/task_conversion.cpp, same order, same words), then the
        Controller's submitTask, in-process."""
        import softarm
        from softarm.task_command_t import task_command_t as T

        n, ns, nc = self.n, m.num_segments, m.num_chambers
        if ns != 0 and ns != n:
            return f"task: num_segments must be 0 or {n}, got {ns}"
        if nc != 0 and nc != 2 * n:
            return f"task: num_chambers must be 0 or {2 * n}, got {nc}"
        if not _finite(m.q_constant, [m.cosine_offset, m.cosine_amplitude, m.cosine_period],
                       m.sample_times, np.asarray(m.sample_values, float).reshape(-1), m.x_approach,
                       m.x_target, m.pressures):
            return "task: non-finite value"
        c = self._controller
        now = 0  # the values are judged here; the stamp is the daemon's to judge
        if m.mode == T.MODE_CURVATURE:
            try:
                if m.reference == T.REFERENCE_CONSTANT:
                    if ns != n:
                        return f"task: CURVATURE with a constant reference needs num_segments = {n}, got {ns}"
                    ref = softarm.CurvatureReference.constant(np.asarray(m.q_constant, float))
                elif m.reference == T.REFERENCE_COSINE:
                    ref = softarm.CurvatureReference.cosine(n, m.cosine_offset, m.cosine_amplitude,
                                                            m.cosine_period)
                elif m.reference == T.REFERENCE_SAMPLED:
                    if ns != n or m.num_samples < 1:
                        return (f"task: CURVATURE with a sampled reference needs num_segments = {n} and "
                                f"num_samples >= 1, got {ns} and {m.num_samples}")
                    ref = softarm.CurvatureReference.sampled(np.asarray(m.sample_times, float),
                                                             np.asarray(m.sample_values, float).reshape(-1, n))
                else:
                    return f"task: unknown reference kind {m.reference}"
            except ValueError as e:  # the reference's InvalidParameter
                return f"task: reference {e}"
            reason = c.submit_curvature(now, ref, m.use_integral)
        elif m.mode == T.MODE_IMPEDANCE:
            targets = {}
            if any(m.x_approach) or any(m.x_target):  # the daemon's has_targets
                targets = {"x_approach": list(m.x_approach), "x_target": list(m.x_target)}
            reason = c.submit_impedance(now, m.surface, use_integral=m.use_integral, **targets)
        elif m.mode == T.MODE_PRESSURE:
            if nc != 2 * n:
                return f"task: PRESSURE needs num_chambers = {2 * n}, got {nc}"
            reason = c.submit_pressure(now, np.asarray(m.pressures, float))
        elif m.mode == T.MODE_HOLD:
            reason = c.submit_hold(now)
        elif m.mode == T.MODE_IDLE:
            reason = c.submit_idle(now)
        elif m.mode == T.MODE_RESET_FAULT:
            reason = None  # taken in any state (a no-op unless in FAULT)
        else:
            return f"task: unknown mode {m.mode}"
        if reason is None and m.mode not in (T.MODE_IDLE, T.MODE_RESET_FAULT):
            c.submit_idle(now)  # back to IDLE: every check starts from the same state
        return reason
