"""Offline plant simulation: ``softarm.simulate(config, pressures, duration)``.

The C++ plant (SUNDIALS CVODE over the core's model, valve lag, friction,
penalty contact, mocap and force-sensor emulation) driven by a scripted valve
command sequence -- the very code ``softarm-plant --clock offline`` runs.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Union

import numpy as np

from softarm import _core

__all__ = ["Simulation", "simulate"]


@dataclass
class Simulation:
    """Result of :func:`simulate`; every array is float64 unless noted.

    Ground truth, one row per plant period (and at t = 0):
      time (K,), q, dq (K, n), tip (K, 3) [x, y, theta], contact_force (K, 2) on
      the whole arm, tip_contact_force (K, 2), in_contact (K,) bool,
      penetration (K,), pressures (K, 2n) actual chamber pressures, commands
      (K, 2n) held (clamped) valve commands.
    Scripted commands as applied: command_time (C,), command_pressures (C, 2n).
    Mocap frames that were not dropped: mocap_capture_time (M,) (the frame's
      utime), mocap_publish_time (M,) (capture + latency), mocap_body_ids (B,)
      int32, mocap_position (M, B, 3), mocap_orientation (M, B, 4) w x y z,
      mocap_tracked (M, B) bool.
    Force sensor: sensor_time (S,), sensor_publish_time (S,), sensor_force (S, 2),
      sensor_in_contact (S,) bool.
    Contact mode switches located by CVODE's root finding: event_time (E,),
      event_kind (list of "onset" | "release" | "exit" | "repress"),
      event_frame (E,) int, event_surface (E,) int.
    stats: integrator and emulation counters.
    """

    n: int
    period: float
    time: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tip: np.ndarray
    contact_force: np.ndarray
    tip_contact_force: np.ndarray
    in_contact: np.ndarray
    penetration: np.ndarray
    pressures: np.ndarray
    commands: np.ndarray
    command_time: np.ndarray
    command_pressures: np.ndarray
    mocap_body_ids: np.ndarray
    mocap_capture_time: np.ndarray
    mocap_publish_time: np.ndarray
    mocap_position: np.ndarray
    mocap_orientation: np.ndarray
    mocap_tracked: np.ndarray
    sensor_time: np.ndarray
    sensor_publish_time: np.ndarray
    sensor_force: np.ndarray
    sensor_in_contact: np.ndarray
    event_time: np.ndarray
    event_kind: List[str]
    event_frame: np.ndarray
    event_surface: np.ndarray
    stats: Dict[str, int] = field(default_factory=dict)

    def events(self, kind: str) -> np.ndarray:
        """Times of the contact events of one kind."""
        return np.array([t for t, k in zip(self.event_time, self.event_kind) if k == kind])


PathLike = Union[str, "os.PathLike[str]"]


def simulate(
    config: Union[PathLike, Dict[str, Any]],
    pressures: Union[PathLike, np.ndarray, List[List[float]]],
    duration: Optional[float] = None,
    seed: Optional[int] = None,
) -> Simulation:
    """Run the plant offline.

    config: a plant config file (config/plant.yaml format) or the same content
        as a dict (sections robot, surfaces, plant).
    pressures: (rows, 1 + 2n) array of [time, p_1a, p_1b, ..., p_na, p_nb],
        each row held until the next, or the path of such a CSV file.
    duration: simulated seconds (default: the time of the last row).
    seed: noise seed (default: plant.seed of the config).

    Config errors raise softarm.ConfigError (a ValueError) naming the key.
    """
    if isinstance(config, dict):
        text, is_text = json.dumps(config), True  # JSON is YAML
    else:
        text, is_text = os.fspath(config), False
    if isinstance(pressures, (str, os.PathLike)):
        table: Any = os.fspath(pressures)
    else:
        table = np.asarray(pressures, dtype=float)
    raw = _core.simulate_plant(text, is_text, table, duration, seed)
    return Simulation(**raw)
