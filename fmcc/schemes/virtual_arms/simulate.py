"""Closed-loop simulation of a virtual-arm system with the NumPy reference.

Fixed-step classical Runge–Kutta (RK4) on the state (θ, θ̇, s) with the spec's
step; the generated harness integrates the same way, so their trajectories
agree to rounding. Every ``record_every`` steps a sample is kept.
"""

from __future__ import annotations

import numpy as np

from fmcc.progress import progress_bar
from fmcc.schemes.virtual_arms import reference as ref
from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.schemes.virtual_arms.trajectory import Trajectory


def rk4_step(system: VarmSystem, t: float, state: np.ndarray, h: float) -> np.ndarray:
    k1 = ref.derivative(system, t, state)
    k2 = ref.derivative(system, t + h / 2, state + h / 2 * k1)
    k3 = ref.derivative(system, t + h / 2, state + h / 2 * k2)
    k4 = ref.derivative(system, t + h, state + h * k3)
    return state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def initial_state(system: VarmSystem) -> np.ndarray:
    return np.concatenate([system.q0, system.dq0, [system.s0]])


def end_points(system: VarmSystem, theta: np.ndarray) -> np.ndarray:
    p = ref.pose(system, theta)
    return np.array([ref.point(p, a.link, a.distance) for a in system.arms])


def simulate(system: VarmSystem, progress: bool = False) -> Trajectory:
    """RK4 with the reference controller (``progress``: a bar on a
    terminal's stderr, :mod:`fmcc.progress`)."""
    steps = int(round(system.duration / system.step))
    bar = progress_bar(steps, f"{system.name} (NumPy reference)") if progress else None
    state = initial_state(system)
    t_rec, states, H, points, desired = [], [], [], [], []

    def record(k: int, state: np.ndarray):
        t = k * system.step
        m = system.m
        xdes = ref.desired(system, t)
        t_rec.append(t)
        states.append(state.copy())
        H.append(ref.energy(system, state[:m], state[m:2 * m], state[2 * m], xdes))
        points.append(end_points(system, state[:m]))
        desired.append(xdes)

    record(0, state)
    for k in range(steps):
        if bar is not None and k % 200 == 0:
            bar.update(min(200, steps - k))
        state = rk4_step(system, k * system.step, state, system.step)
        if (k + 1) % system.record_every == 0 or k + 1 == steps:
            record(k + 1, state)
    if bar is not None:
        bar.close()
    return Trajectory(np.array(t_rec), np.array(states), np.array(H), np.array(points),
                      np.array(desired))


def figures(system: VarmSystem, cases, trajectory: Trajectory) -> dict:
    """The run's measured figures (``fmcc simulate --json``), of either
    engine's trajectory; ``cases`` are the analysis's (Section 3.3)."""
    m = system.m
    theta = trajectory.theta(m)
    error = np.linalg.norm(trajectory.points[-1] - trajectory.desired[-1], axis=1)
    H_tol = 1e-9 * max(1.0, abs(float(trajectory.H[0])))
    rise = float(np.max(np.diff(trajectory.H))) if len(trajectory.H) > 1 else 0.0
    return {
        "spec": system.name, "duration": system.duration, "step": system.step,
        "final_q": theta[-1].tolist(), "final_x": trajectory.points[-1][-1].tolist(),
        "final_points": {a.name: trajectory.points[-1][i].tolist() for i, a in enumerate(system.arms)},
        "end_point_errors": {a.name: float(error[i]) for i, a in enumerate(system.arms)},
        "final_speed": float(np.max(np.abs(trajectory.dtheta(m)[-1]))),
        "H_initial": float(trajectory.H[0]), "H_final": float(trajectory.H[-1]),
        "H_largest_rise": rise, "H_tolerance": H_tol,
        "H_nonincreasing": bool(rise <= H_tol),
        "joint_travel": (np.max(theta, axis=0) - np.min(theta, axis=0)).tolist(),
        "cases": {c.configuration: c.case for c in cases},
    }


def _round(values, digits: int = 6) -> list:
    return np.round(values, digits).tolist()


def simulation_text(result: dict) -> str:
    lines = [f"final q = {_round(result['final_q'])}, end-effector {_round(result['final_x'])}"]
    lines += [f"  {name}: end-point error {e:.4g} m" for name, e in result["end_point_errors"].items()]
    lines.append(f"H {result['H_initial']:.6g} -> {result['H_final']:.6g}, largest rise "
                 f"{result['H_largest_rise']:.3g} (non-increasing: {result['H_nonincreasing']})")
    return "\n".join(lines)


def simulation_run(system: VarmSystem, cases, trajectory: Trajectory):
    """The :class:`~fmcc.scheme.SimulationRun` of either engine's trajectory."""
    from fmcc.scheme import SimulationRun
    result = figures(system, cases, trajectory)
    m = system.m
    names = (["t"] + [f"theta{k + 1}" for k in range(m)] + [f"dtheta{k + 1}" for k in range(m)]
             + ["s", "H"])
    table = np.column_stack([trajectory.t, trajectory.state, trajectory.H])

    def draw(path):
        from fmcc.schemes.virtual_arms.plot import plot
        plot(system, trajectory, path)
    # H must fall where the goals stand still (eq. 20); moving goals feed energy in
    passed = result["H_nonincreasing"] or not system.desired_constant
    return SimulationRun(result, passed, simulation_text(result), names, table, draw)
