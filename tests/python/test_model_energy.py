"""Energy balance of simulations driven by Model.forward_dynamics.

With tau = 0 and no external force, d/dt (T + V) = -dq^T D dq exactly, where T
and V come from Model.energy. Integrating forward_dynamics tightly and
checking that balance ties the dynamics (B, C, G, K, D) to the energies: a C
that breaks the skew-symmetry of Bdot - 2C, a G that is not the gradient of
the gravity potential, a missing inertia term or a wrong sign anywhere makes
the balance drift by orders of magnitude more than the integration error.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import softarm

DURATION = 2.0


def _arm(n, damping):
    rng = np.random.default_rng(40 + n)
    p = {
        "lengths": rng.uniform(0.08, 0.12, n),
        "masses": rng.uniform(0.04, 0.06, n),
        "stiffness": rng.uniform(0.3, 0.5, n),
        "damping": np.full(n, damping) * rng.uniform(0.8, 1.2, n),
        "inertias": rng.uniform(1e-4, 3e-4, n),
        "gravity": np.array([2.0, -9.81]),  # a vertical arm, gravity not along a base axis
        "base": np.array([0.05, 0.3, 0.4]),
    }
    m = softarm.Model(p["lengths"], p["masses"], p["stiffness"], p["damping"],
                      gravity=p["gravity"], inertias=p["inertias"], base=p["base"])
    # Bent alternately, moving: everything (elastic, gravity, kinetic) exchanges.
    q0 = np.array([0.6 * (-1) ** i + 0.1 * i for i in range(n)])
    dq0 = rng.uniform(-2.0, 2.0, n)
    return p, m, q0, dq0


def _simulate(m, p, q0, dq0):
    n = m.n
    zero_tau = np.zeros(n)
    d = np.asarray(p["damping"])

    def rhs(_t, y):
        q, dq = y[:n], y[n:2 * n]
        ddq = m.forward_dynamics(q, dq, zero_tau)
        # Extra state: the damping work W = int dq^T D dq dt.
        return np.concatenate([dq, ddq, [np.sum(d * dq * dq)]])

    sol = solve_ivp(rhs, (0.0, DURATION), np.concatenate([q0, dq0, [0.0]]), method="DOP853",
                    rtol=1e-10, atol=1e-12, dense_output=False,
                    t_eval=np.linspace(0.0, DURATION, 401))
    assert sol.success, sol.message
    energies = np.array([m.energy(y[:n], y[n:2 * n]) for y in sol.y.T])
    return sol, energies


@pytest.mark.parametrize("n", [3, 5])
def test_energy_conserved_without_damping(n):
    p, m, q0, dq0 = _arm(n, damping=0.0)
    sol, energies = _simulate(m, p, q0, dq0)
    kinetic, potential = energies[:, 0], energies[:, 1]
    total = kinetic + potential
    # The motion is not trivial: energy really moves between kinetic and potential.
    assert np.ptp(kinetic) > 0.5 * np.max(kinetic)
    assert np.max(np.abs(sol.y[:n])) > 0.5
    # Drift measured against the energy that sloshes (max T), not against |E|,
    # whose gravity part has an arbitrary offset from the base position.
    drift = np.max(np.abs(total - total[0])) / np.max(kinetic)
    assert drift <= 1e-7, f"relative energy drift {drift:.2e}"


@pytest.mark.parametrize("n", [3, 5])
def test_energy_lost_equals_damping_work(n):
    # A tenth of the nominal damping: still dissipates most of the energy in
    # 2 s, while the nominal value makes the light tip modes stiff enough to
    # triple the explicit integrator's work.
    p, m, q0, dq0 = _arm(n, damping=0.003)
    sol, energies = _simulate(m, p, q0, dq0)
    total = energies.sum(axis=1)
    work = sol.y[2 * n]
    lost = total[0] - total
    # Damping must have taken a sizeable part of the energy for this to mean much.
    assert work[-1] > 0.2 * np.max(energies[:, 0])
    assert np.all(np.diff(total) < 0.0), "energy must decrease monotonically with damping"
    err = np.max(np.abs(lost - work)) / work[-1]
    assert err <= 1e-8, f"energy balance error {err:.2e} of the damping work"
