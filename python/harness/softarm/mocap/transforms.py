"""From a rig's rigid-body pose to the pose softarm-mocap publishes (docs/MOCAP.md).

Three steps, in this order, each a fixed rigid transform:

1. Axes and units. The rig's world axes are not the plane's (OptiTrack is
   Y-up, the arm's plane is XY with Z up): a fixed rotation A takes a rig
   vector to ours, and `scale` takes rig units to metres. Positions become
   p = scale · A p_rig. Orientations are re-expressed by the same change of
   axes, R = A R_rig Aᵀ: a body that reads identity in the rig (its axes along
   the rig's) reads identity here, so a rigid body defined in the rig's
   software keeps meaning "aligned with the world".
2. Marker → segment. The tracked marker body is not the segment frame it
   stands for: a per-body fixed transform (translation t in the marker's
   frame, rotation R_ms) gives the segment frame p_s = p + R t, R_s = R R_ms.
3. Zero offset. A rotation by δ about the plane's normal, applied in the
   world (R_z = Rot(n, δ) R_s, position unchanged). It adds exactly δ to the
   in-plane angle the daemon's estimator reads (the direction of the body's
   local x axis in the plane), so `softarm mocap-zero` can make a straight
   arm read q = 0 whatever the markers' mounting.

Quaternions are (w, x, y, z), as in mocap_body_t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

__all__ = ["AXIS_PRESETS", "BodyTransform", "PLANE_NORMALS", "matrix_to_quaternion", "planar_angle",
           "quaternion_to_matrix", "rotation_about", "wrap_angle"]

# Rig → plane axes. y_up_to_z_up: the rig's up (y) becomes our z, its z
# becomes our −y, x stays (a +90° rotation about x): OptiTrack's default
# (and Qualisys/Vicon configured Y-up) to the arm's Z-up plane.
AXIS_PRESETS: Dict[str, np.ndarray] = {
    "identity": np.eye(3),
    "y_up_to_z_up": np.array([[1.0, 0.0, 0.0],
                              [0.0, 0.0, -1.0],
                              [0.0, 1.0, 0.0]]),
}

# The robot plane as the daemon's estimator reads it (controller.estimator.plane):
# (first axis, second axis, normal). Angles go from the first toward the second.
PLANE_NORMALS: Dict[str, Tuple[int, int, int]] = {"xy": (0, 1, 2), "yz": (1, 2, 0), "zx": (2, 0, 1)}


def wrap_angle(a: float) -> float:
    """a in (−π, π]."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def quaternion_to_matrix(q: Sequence[float]) -> np.ndarray:
    """Rotation matrix of a quaternion (w, x, y, z); normalised first."""
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(w, x, y, z) with w >= 0 of a rotation matrix (Shepperd's method: the largest
    diagonal term first, so no branch divides by a small number)."""
    R = np.asarray(R, float)
    t = np.trace(R)
    diag = np.array([t, R[0, 0], R[1, 1], R[2, 2]])
    k = int(np.argmax(diag))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2])
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2])
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def rotation_about(axis: int, angle: float) -> np.ndarray:
    """Rotation by `angle` about world axis 0 (x), 1 (y) or 2 (z)."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def planar_angle(R: np.ndarray, plane: str) -> float:
    """The in-plane angle the daemon's estimator reads from an orientation: the
    direction of the body's local x axis (R's first column) in the plane."""
    first, second, _ = PLANE_NORMALS[plane]
    return math.atan2(R[second, 0], R[first, 0])


@dataclass(frozen=True)
class BodyTransform:
    """Steps 1-3 of the module docstring for one body."""

    axes: np.ndarray                       # A (3, 3), rig → plane axes
    scale: float                           # rig units → m
    marker_translation: np.ndarray         # t (3,), in the marker's frame [m]
    marker_rotation: np.ndarray            # R_ms (3, 3)
    plane: str = "xy"
    zero_offset: float = 0.0               # δ [rad]

    def apply(self, position: Sequence[float], quaternion: Sequence[float]
              ) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """(position [m], quaternion w, x, y, z) published for a rig pose, or None when
        the rig's pose is not a pose (non-finite, or a quaternion far from unit: what
        some rigs send for a lost body) and the body is to be sent untracked."""
        p_rig = np.asarray(position, float)
        q_rig = np.asarray(quaternion, float)
        if p_rig.shape != (3,) or q_rig.shape != (4,) or not (np.all(np.isfinite(p_rig))
                                                               and np.all(np.isfinite(q_rig))):
            return None
        if abs(np.linalg.norm(q_rig) - 1.0) > 0.01:
            return None
        A = self.axes
        p = self.scale * (A @ p_rig)
        R = A @ quaternion_to_matrix(q_rig) @ A.T
        p = p + R @ self.marker_translation
        R = R @ self.marker_rotation
        if self.zero_offset != 0.0:
            R = rotation_about(PLANE_NORMALS[self.plane][2], self.zero_offset) @ R
        return p, matrix_to_quaternion(R)
