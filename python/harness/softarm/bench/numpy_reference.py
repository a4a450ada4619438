"""The planar PCC arm's B, C, G and J (SPEC section 2) in plain numpy.

Written only as the benchmark's reference (SPEC section 9: every figure is
measured side by side with a plain numpy implementation of the same model).
It is the textbook construction, deliberately independent of the C++ core's
O(n) recursion:

- geometry from the chord form of a constant-curvature segment: the segment's
  tip is 2 d(q) e(theta_{i-1} + q/2), with d = L sin(q/2)/q the RPPR joint
  length and e(a) = [cos a, sin a] (the C++ core uses L [sinc q, versc q]);
- the mass-point Jacobians J_ci (2 x n) and their Hessians d^2 c_i / dq dq;
- B = sum_i mu_i J_ci^T J_ci + I_i J_phi_i^T J_phi_i;
- dB/dq_k analytically from the Hessians, and C by the Christoffel symbols
  C_ij = sum_k 1/2 (dB_ij/dq_k + dB_ik/dq_j - dB_jk/dq_i) dq_k;
- G = -sum_i mu_i J_ci^T g, J = the Jacobian of the last frame.

B costs O(n^3) and C O(n^4) this way; that is the point of the comparison.
Everything is exact at q_i = 0: sin(x)/x comes from np.sinc, its derivatives
from their Taylor series near zero (closed forms lose digits there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# |x| below which sinc's derivatives use the series: at 0.5 the first omitted
# term is below 1e-17 relative, and the closed forms above it lose < 2 digits.
_SERIES_RADIUS = 0.5
_SERIES_TERMS = 9


def _series_coefficients() -> tuple[np.ndarray, np.ndarray]:
    """sin(x)/x = sum_k a_k x^(2k), a_k = (-1)^k / (2k+1)!, so that
    d/dx = x sum_j c1_j x^(2j) and d2/dx2 = sum_j c2_j x^(2j) with k = j + 1."""
    a = [1.0]
    for k in range(1, _SERIES_TERMS + 1):
        a.append(-a[-1] / ((2 * k) * (2 * k + 1)))
    k = np.arange(1, _SERIES_TERMS + 1)
    a = np.array(a[1:])
    return a * 2 * k, a * 2 * k * (2 * k - 1)


_C1, _C2 = _series_coefficients()
_POWERS = np.arange(_SERIES_TERMS)


def sinc_derivatives(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sin(x)/x and its first two derivatives, elementwise, exact at x = 0."""
    x = np.asarray(x, dtype=float)
    f = np.sinc(x / np.pi)
    small = np.abs(x) < _SERIES_RADIUS
    # The closed forms divide by x; evaluate them at a harmless 1 where the
    # series is used, so no warning and no inf ever appears.
    xc = np.where(small, 1.0, x)
    fc = np.where(small, np.sinc(1.0 / np.pi), f)
    d1_closed = (np.cos(xc) - fc) / xc
    d2_closed = -fc - 2.0 * d1_closed / xc
    x2_powers = (x * x)[..., None] ** _POWERS
    d1_series = x * (x2_powers @ _C1)
    d2_series = x2_powers @ _C2
    return f, np.where(small, d1_series, d1_closed), np.where(small, d2_series, d2_closed)


def _perp(v: np.ndarray) -> np.ndarray:
    """S v with S the 90-degree rotation, on the last axis."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


@dataclass(frozen=True)
class Geometry:
    """Positions and segment derivatives at one q (world frame)."""

    p: np.ndarray  # (n+1, 2) frame origins p_0..p_n
    t: np.ndarray  # (n, 2)   d(p_i - p_{i-1}) / dq_i
    u: np.ndarray  # (n, 2)   d^2(p_i - p_{i-1}) / dq_i^2


class NumpyArm:
    """The arm of SPEC section 2 with constant parameters, all methods pure."""

    def __init__(
        self,
        lengths,
        masses,
        stiffness,
        damping,
        gravity=(0.0, 0.0),
        inertias=None,
        base=(0.0, 0.0, 0.0),
    ) -> None:
        self.lengths = np.asarray(lengths, dtype=float)
        self.n = self.lengths.size
        self.masses = np.asarray(masses, dtype=float)
        self.stiffness = np.asarray(stiffness, dtype=float)
        self.damping = np.asarray(damping, dtype=float)
        self.gravity_vector = np.asarray(gravity, dtype=float)
        self.inertias = np.zeros(self.n) if inertias is None else np.asarray(inertias, dtype=float)
        self.base = np.asarray(base, dtype=float)
        for name in ("masses", "stiffness", "damping", "inertias"):
            if getattr(self, name).shape != (self.n,):
                raise ValueError(f"{name}: expected {self.n} entries")
        # Rotation Jacobians of the mass links: the link of segment i turns at
        # theta_0 + sum_{j<i} q_j + q_i / 2, so J_phi_i = [1 .. 1, 1/2, 0 .. 0].
        self._j_phi = np.tril(np.ones((self.n, self.n)), -1) + 0.5 * np.eye(self.n)
        self._rotational_inertia = self._j_phi.T @ (self.inertias[:, None] * self._j_phi)

    @classmethod
    def from_model(cls, model) -> "NumpyArm":
        """The same parameters as a softarm.Model (read back through its API)."""
        return cls(
            model.lengths,
            model.masses,
            np.diag(model.stiffness()),
            np.diag(model.damping()),
            gravity=model.gravity_vector,
            inertias=model.inertias,
            base=model.base,
        )

    # ---- kinematics ----------------------------------------------------
    def geometry(self, q) -> Geometry:
        q = np.asarray(q, dtype=float)
        theta = self.base[2] + np.concatenate(([0.0], np.cumsum(q)))  # frame angles
        s, s1, s2 = sinc_derivatives(0.5 * q)
        d = 0.5 * self.lengths * s  # d(q) = L sin(q/2)/q = (L/2) sinc(q/2)
        d1 = 0.25 * self.lengths * s1
        d2 = 0.125 * self.lengths * s2
        angle = theta[:-1] + 0.5 * q  # chord direction
        e = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        se = _perp(e)
        chord = 2.0 * d[:, None] * e
        # d/dq of 2 d e(a), with da/dq = 1/2 and de/da = S e, S S = -I.
        t = 2.0 * d1[:, None] * e + d[:, None] * se
        u = 2.0 * d2[:, None] * e + 2.0 * d1[:, None] * se - 0.5 * d[:, None] * e
        p = self.base[:2] + np.concatenate((np.zeros((1, 2)), np.cumsum(chord, axis=0)))
        return Geometry(p=p, t=t, u=u)

    def _frame_jacobians(self, g: Geometry) -> np.ndarray:
        """(n+1, 2, n): dp_m/dq_j = t_j + S (p_m - p_{j+1}) for j < m, else 0."""
        n = self.n
        offset = g.p[:, None, :] - g.p[None, 1:, :]  # [m, j] = p_m - p_{j+1}
        columns = g.t[None, :, :] + _perp(offset)
        proximal = np.arange(n)[None, :] < np.arange(n + 1)[:, None]
        return np.where(proximal[..., None], columns, 0.0).transpose(0, 2, 1)

    def _frame_hessians(self, g: Geometry) -> np.ndarray:
        """(n+1, n, n, 2): d^2 p_m / dq_k dq_j.

        With l = max(j, k) < m: S t_l - (p_m - p_{l+1}) for j != k and
        u_l - (p_m - p_{l+1}) for j == k (differentiate dp_m/dq_j once more:
        q_k rotates t_j and everything distal of the joint it bends).
        """
        n = self.n
        index = np.arange(n)
        last = np.maximum.outer(index, index)  # l = max(j, k)
        shape_term = _perp(g.t)[last]  # (n, n, 2)
        shape_term[index, index] = g.u
        offset = g.p[:, None, :] - g.p[None, 1:, :]  # [m, l] = p_m - p_{l+1}
        hessians = shape_term[None] - offset[:, last, :]
        proximal = last[None, :, :] < np.arange(n + 1)[:, None, None]
        return np.where(proximal[..., None], hessians, 0.0)

    def mass_point_jacobians(self, q) -> np.ndarray:
        """(n, 2, n) J_ci of the chord midpoints c_i = (p_{i-1} + p_i) / 2."""
        jp = self._frame_jacobians(self.geometry(q))
        return 0.5 * (jp[:-1] + jp[1:])

    def jacobian(self, q) -> np.ndarray:
        """(2, n) end-effector position Jacobian (only frame n's columns)."""
        g = self.geometry(q)
        return (g.t + _perp(g.p[-1] - g.p[1:])).T

    def jacobian_transpose_times(self, q, f) -> np.ndarray:
        return self.jacobian(q).T @ np.asarray(f, dtype=float)

    # ---- dynamics ------------------------------------------------------
    def _inertia_from(self, jc: np.ndarray) -> np.ndarray:
        return np.einsum("i,ixa,ixb->ab", self.masses, jc, jc) + self._rotational_inertia

    def _gravity_from(self, jc: np.ndarray) -> np.ndarray:
        return -np.einsum("i,ixa,x->a", self.masses, jc, self.gravity_vector)

    def _coriolis_from(self, jc: np.ndarray, hc: np.ndarray, dq: np.ndarray) -> np.ndarray:
        # dB[k, a, b] = dB_ab / dq_k = sum_i mu_i (H_ik,a . J_i,b + J_i,a . H_ik,b)
        # (the rotation Jacobians are constant, so I_i does not contribute).
        half = np.tensordot(self.masses[:, None, None, None] * hc, jc, axes=([0, 3], [0, 1]))
        d_inertia = half + half.transpose(0, 2, 1)
        return 0.5 * (
            np.einsum("kij,k->ij", d_inertia, dq)  # dB_ij/dq_k
            + np.einsum("jik,k->ij", d_inertia, dq)  # dB_ik/dq_j
            - np.einsum("ijk,k->ij", d_inertia, dq)  # dB_jk/dq_i
        )

    def _kinematic_terms(self, q) -> tuple[Geometry, np.ndarray, np.ndarray]:
        g = self.geometry(q)
        jp = self._frame_jacobians(g)
        return g, jp, 0.5 * (jp[:-1] + jp[1:])

    def inertia(self, q) -> np.ndarray:
        """(n, n) B(q)."""
        return self._inertia_from(self.mass_point_jacobians(q))

    def gravity(self, q) -> np.ndarray:
        """(n,) G(q) = -sum_i mu_i J_ci^T g."""
        return self._gravity_from(self.mass_point_jacobians(q))

    def coriolis(self, q, dq) -> np.ndarray:
        """(n, n) Christoffel-symbol C(q, dq)."""
        g, _, jc = self._kinematic_terms(q)
        hp = self._frame_hessians(g)
        return self._coriolis_from(jc, 0.5 * (hp[:-1] + hp[1:]), np.asarray(dq, dtype=float))

    def all_terms(self, q, dq) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """B, C, G, J from one geometry evaluation."""
        g, jp, jc = self._kinematic_terms(q)
        hp = self._frame_hessians(g)
        hc = 0.5 * (hp[:-1] + hp[1:])
        return (
            self._inertia_from(jc),
            self._coriolis_from(jc, hc, np.asarray(dq, dtype=float)),
            self._gravity_from(jc),
            jp[-1],
        )

    def bias_product(self, q, dq, v, a) -> np.ndarray:
        """C(q, dq) v + B(q) a + G(q) from the formed matrices."""
        b, c, gravity, _ = self.all_terms(q, dq)
        return c @ np.asarray(v, dtype=float) + b @ np.asarray(a, dtype=float) + gravity

    def forward_dynamics(self, q, dq, tau, f_ext=None) -> np.ndarray:
        """ddq of B ddq + (C + D) dq + G + K q = tau + J^T f_ext."""
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        b, c, gravity, jac = self.all_terms(q, dq)
        rhs = np.asarray(tau, dtype=float) - c @ dq - self.damping * dq - gravity - self.stiffness * q
        if f_ext is not None:
            rhs = rhs + jac.T @ np.asarray(f_ext, dtype=float)
        return np.linalg.solve(b, rhs)

    def inverse_dynamics(self, q, dq, ddq, f_ext=None) -> np.ndarray:
        """tau of B ddq + (C + D) dq + G + K q = tau + J^T f_ext, from the formed matrices."""
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        b, c, gravity, jac = self.all_terms(q, dq)
        tau = b @ np.asarray(ddq, dtype=float) + c @ dq + gravity + self.damping * dq + self.stiffness * q
        if f_ext is not None:
            tau = tau - jac.T @ np.asarray(f_ext, dtype=float)
        return tau
