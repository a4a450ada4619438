"""`softarm demo` while the closed loop does not exist yet: the nominal arm in
open loop.

A step of differential chamber pressure on every segment (chamber a up, b
down around p_bias) is mapped to torques by the core's pressure mapping and
the arm is integrated with SciPy's solve_ivp through the core's forward
dynamics. The response is printed next to the static equilibrium K q = τ the
model predicts (gravity is zero on the level plane).
"""

from __future__ import annotations

import pathlib
import time

import numpy as np


def _repo_config(name: str) -> str:
    here = pathlib.Path(__file__).resolve()
    for parent in [pathlib.Path.cwd(), *here.parents]:
        candidate = parent / "config" / name
        if candidate.is_file():
            return str(candidate)
    raise FileNotFoundError(f"config/{name} not found (run from the repository)")


def run_open_loop_demo(config: str | None = None, duration: float = 3.0,
                       step_kpa: float = 20.0) -> int:
    from scipy.integrate import solve_ivp

    import softarm

    config = config or _repo_config("robot.yaml")
    model = softarm.Model.from_config(config)
    n = model.n
    alpha = softarm.load_robot_config(config)["actuator_gain"]
    mapping = softarm.PressureMapping(alpha, 1e-3)
    p_bias = 50.0
    pressures = np.empty(2 * n)
    pressures[0::2] = p_bias + step_kpa / 2
    pressures[1::2] = p_bias - step_kpa / 2
    tau = mapping.torque_from_pressures(pressures)

    def rhs(_t, x):
        q, dq = x[:n], x[n:]
        return np.concatenate([dq, model.forward_dynamics(q, dq, tau)])

    print(f"softarm demo (open loop): {n} segments from {config}")
    print(f"  pressure step: chamber a {p_bias + step_kpa / 2:.0f} kPa, chamber b "
          f"{p_bias - step_kpa / 2:.0f} kPa on every segment -> tau = {tau[0]:.4f} N m")
    t_eval = np.linspace(0.0, duration, 13)
    start = time.perf_counter()
    # The straight arm is stiff (B nearly singular): an implicit integrator.
    sol = solve_ivp(rhs, (0.0, duration), np.zeros(2 * n), method="Radau", t_eval=t_eval,
                    rtol=1e-8, atol=1e-10)
    wall = time.perf_counter() - start
    if not sol.success:
        print(f"integration failed: {sol.message}")
        return 1
    header = "   t [s] " + " ".join(f"  q{i + 1} [rad]" for i in range(n)) + "   tip x, y [m]"
    print(header)
    for k, t in enumerate(sol.t):
        q = sol.y[:n, k]
        tip = model.tip_position(q)
        print(f"  {t:6.2f} " + " ".join(f"{v:10.4f}" for v in q) + f"   {tip[0]:.4f}, {tip[1]:.4f}")
    q_static = np.linalg.solve(model.stiffness(), tau - model.gravity(sol.y[:n, -1]))
    print("  static equilibrium K q = tau: " + " ".join(f"{v:.4f}" for v in q_static))
    print(f"  final error to equilibrium: {np.abs(sol.y[:n, -1] - q_static).max():.2e} rad "
          f"({wall:.2f} s wall)")
    print("The closed-loop demo (daemon + plant) replaces this once they exist.")
    return 0
