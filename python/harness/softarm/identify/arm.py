"""What is known about the arm before identification: its robot config
(lengths, masses, inertias, gravity, base; the stiffness, damping and gain in
it are only the values the report compares against) and how mocap sees it
(body ids of frames 0..n, the plane).

The model terms come from the C++ core through ``softarm.Model``; the frame
Jacobians J_k (k = 1..n) the friction regressor needs are the tip Jacobians of
the sub-arms made of the first k segments (frame k is their tip), so no
kinematics is written here.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import List, Optional, Sequence

import numpy as np

import softarm
from softarm.identify.errors import IdentificationError

__all__ = ["Arm", "PLANES"]

# In-plane coordinates of a mocap position for each robot plane (the first
# and second plane axes, mocap_estimator.hpp's convention).
PLANES = {"xy": (0, 1), "yz": (1, 2), "zx": (2, 0)}


@dataclass
class Arm:
    config_path: str
    lengths: np.ndarray
    masses: np.ndarray
    inertias: np.ndarray
    gravity: np.ndarray
    base: np.ndarray
    stiffness: np.ndarray      # the config's values (the nominal model), for the report
    damping: np.ndarray
    actuator_gain: np.ndarray
    body_ids: List[int]        # n + 1 mocap ids of frames 0..n, -1: not tracked
    plane: str = "xy"
    _sub_models: Optional[List[softarm.Model]] = field(default=None, repr=False)

    @property
    def n(self) -> int:
        return len(self.lengths)

    @classmethod
    def from_config(cls, path: str, body_ids: Optional[Sequence[int]] = None,
                    plane: str = "xy") -> "Arm":
        """The `robot` section of a config file (a robot config such as
        config/robot.yaml, or a plant config). body_ids default to
        [-1, 1, ..., n] (the convention of config/controller.yaml and
        config/plant.yaml)."""
        path = os.fspath(path)
        try:
            c = softarm.load_robot_config(path)
        except softarm.ConfigError as e:  # names the file and the key
            raise IdentificationError(f"--config: {e}") from None
        n = int(c["segments"])
        ids = list(body_ids) if body_ids is not None else [-1] + list(range(1, n + 1))
        if len(ids) != n + 1:
            raise IdentificationError(f"--body-ids: needs {n + 1} ids (frames 0..{n}) for the "
                                      f"{n}-segment arm of {path}, got {len(ids)}")
        if any(i < 0 for i in ids[1:]):
            raise IdentificationError("--body-ids: frames 1..n must be tracked (ids >= 0)")
        if plane not in PLANES:
            raise IdentificationError(f"--plane: one of {', '.join(PLANES)}, got {plane!r}")
        return cls(config_path=path, lengths=np.asarray(c["lengths"], float),
                   masses=np.asarray(c["masses"], float), inertias=np.asarray(c["inertias"], float),
                   gravity=np.asarray(c["gravity"], float), base=np.asarray(c["base"], float),
                   stiffness=np.asarray(c["stiffness"], float),
                   damping=np.asarray(c["damping"], float),
                   actuator_gain=np.asarray(c["actuator_gain"], float), body_ids=ids, plane=plane)

    def model(self, stiffness: np.ndarray, damping: np.ndarray) -> softarm.Model:
        return softarm.Model(self.lengths, self.masses, stiffness, damping,
                             gravity=tuple(self.gravity), inertias=self.inertias,
                             base=tuple(self.base))

    def frame_jacobians(self, q: np.ndarray) -> np.ndarray:
        """(n + 1, 2, n): position Jacobians of frames 0..n at q."""
        n = self.n
        if self._sub_models is None:
            self._sub_models = [
                softarm.Model(self.lengths[:k], self.masses[:k], np.ones(k), np.ones(k),
                              gravity=tuple(self.gravity), inertias=self.inertias[:k],
                              base=tuple(self.base))
                for k in range(1, n + 1)
            ]
        out = np.zeros((n + 1, 2, n))
        for k, sub in enumerate(self._sub_models, start=1):
            out[k, :, :k] = sub.jacobian(q[:k])
        return out
