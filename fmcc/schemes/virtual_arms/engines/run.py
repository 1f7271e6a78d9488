"""A virtual-arm run's figures and its :class:`~fmcc.scheme.SimulationRun`,
whichever engine ran it (the NumPy reference's RK4, reference/simulate.py,
or the generated C, engines/c.py)."""

from __future__ import annotations

import numpy as np

from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.schemes.virtual_arms.reference.simulate import end_points, goals
from fmcc.trajectory import Trajectory


def figures(system: VarmSystem, cases, trajectory: Trajectory) -> dict:
    """The run's measured figures (``fmcc simulate --json``), of either
    engine's trajectory; ``cases`` are the analysis's (Section 3.3)."""
    theta, H = trajectory.group("theta"), trajectory.column("H")
    # the samples whose state is not finite: a run that blew up fails on them
    # whatever its goals do (the function-mode scheme's bad steps)
    state = np.column_stack([theta, trajectory.group("dtheta"), H])
    bad = int(np.sum(~np.all(np.isfinite(state), axis=1)))
    final_points = end_points(system, theta[-1])
    error = np.linalg.norm(final_points - goals(system, trajectory)[-1], axis=1)
    H_tol = 1e-9 * max(1.0, abs(float(H[0])))
    rise = float(np.max(np.diff(H))) if len(H) > 1 else 0.0
    return {
        "spec": system.name, "duration": system.duration, "step": system.step,
        "samples": int(len(H)), "bad_steps": bad,
        "final_q": theta[-1].tolist(), "final_x": final_points[-1].tolist(),
        "final_points": {a.name: final_points[i].tolist() for i, a in enumerate(system.arms)},
        "end_point_errors": {a.name: float(error[i]) for i, a in enumerate(system.arms)},
        "final_speed": float(np.max(np.abs(trajectory.group("dtheta")[-1]))),
        "H_initial": float(H[0]), "H_final": float(H[-1]),
        "H_largest_rise": rise, "H_tolerance": H_tol,
        "H_nonincreasing": bool(rise <= H_tol),
        "joint_travel": (np.max(theta, axis=0) - np.min(theta, axis=0)).tolist(),
        "cases": {c.configuration: c.case for c in cases},
    }


def _round(values, digits: int = 6) -> list:
    return np.round(values, digits).tolist()


def simulation_text(result: dict) -> str:
    lines = [f"FAIL state finite: {result['bad_steps']} of {result['samples']} samples not finite"] \
        if result["bad_steps"] else []
    lines += [f"final q = {_round(result['final_q'])}, end-effector {_round(result['final_x'])}"]
    lines += [f"  {name}: end-point error {e:.4g} m" for name, e in result["end_point_errors"].items()]
    lines.append(f"H {result['H_initial']:.6g} -> {result['H_final']:.6g}, largest rise "
                 f"{result['H_largest_rise']:.3g} (non-increasing: {result['H_nonincreasing']})")
    return "\n".join(lines)


def simulation_run(system: VarmSystem, cases, trajectory: Trajectory):
    """The :class:`~fmcc.scheme.SimulationRun` of either engine's trajectory."""
    from fmcc.scheme import SimulationRun
    result = figures(system, cases, trajectory)
    joints = range(1, system.m + 1)
    names, table = trajectory.table({"t": ["t"], "theta": [f"theta{k}" for k in joints],
                                     "dtheta": [f"dtheta{k}" for k in joints], "s": ["s"], "H": ["H"]})

    def draw(path):
        from fmcc.schemes.virtual_arms.engines.plot import plot
        plot(system, trajectory, path)
    # H must fall where the goals stand still (eq. 20); moving goals feed energy in
    passed = result["bad_steps"] == 0 and (result["H_nonincreasing"] or not system.desired_constant)
    return SimulationRun(result, passed, simulation_text(result), names, table, draw)
