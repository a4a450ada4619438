"""In-process closed loops for the Python tests: a "true" arm integrated step
by step next to a controller ticked at its rate (the offline plant runs a
fixed pressure schedule only, so a loop through it is not possible here).
"""

import numpy as np


class SemiImplicitArm:
    """The plant: a softarm.Model advanced by its own dynamics, from rest.

    The arm's damping-dominated fast modes (eigenvalues near −9e5 s⁻¹ with
    I_i = 0) rule out explicit Runge–Kutta at control-rate steps; each step
    is linearly implicit Euler, ddq from forward_dynamics and the step
    matrix B + h D + h² K for stability (a W-method: consistent whatever the
    matrix, exact at equilibria). Halving the step changes the curvature
    tests' E by < 1e-4 rad.
    """

    def __init__(self, model, dt, substeps=2):
        self.model = model
        self.h = dt / substeps
        self.substeps = substeps
        self.stiffness, self.damping = model.stiffness(), model.damping()
        self.q, self.dq = np.zeros(model.n), np.zeros(model.n)

    def step(self, tau):
        """Advance one period dt under the generalised force tau (held)."""
        h = self.h
        for _ in range(self.substeps):
            ddq = self.model.forward_dynamics(self.q, self.dq, tau)
            b = self.model.inertia(self.q)
            self.dq = self.dq + np.linalg.solve(b + h * self.damping + h * h * self.stiffness,
                                                h * (b @ ddq))
            self.q = self.q + h * self.dq


def mocap_frame(model, q, utime, ids):
    """A noise-free mocap frame of frames 1..n (bodies `ids`) in the XY plane,
    as softarm.Controller.tick takes it: (utime, ids, positions, orientations)."""
    frames = model.forward_kinematics(q)[1:]
    positions = np.column_stack([frames[:, 0], frames[:, 1], np.zeros(len(frames))])
    half = frames[:, 2] / 2
    orientations = np.column_stack([np.cos(half), np.zeros(len(frames)), np.zeros(len(frames)),
                                    np.sin(half)])
    return (int(utime), np.asarray(ids, dtype=np.int64), positions, orientations)
