"""Plots of a virtual-arm run: stick figures over time (Figs. 3 and 5) and
the squared joint displacement and manipulability over time (Fig. 4)."""

from __future__ import annotations

import numpy as np

from fmcc.schemes.virtual_arms.reference import step as ref
from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.schemes.virtual_arms.reference.simulate import end_points, goals
from fmcc.trajectory import Trajectory


def plot(system: VarmSystem, trajectory: Trajectory, path: str, figures: int = 12) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    m = system.m
    theta = trajectory.group("theta")
    fig, (arm_ax, disp_ax) = plt.subplots(1, 2, figsize=(11, 5))
    # postures evenly spaced along the path in joint space, not in time: the
    # motion happens in the first second or two and the rest is settling
    travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(theta, axis=0), axis=1))])
    marks = np.linspace(0.0, travelled[-1], figures)
    picks = np.unique(np.searchsorted(travelled, marks).clip(0, len(theta) - 1))
    for k, idx in enumerate(picks):
        p = ref.pose(system, theta[idx])
        chain = np.vstack([p.joints, ref.point(p, m - 1, system.links[-1].length)])
        shade = 0.25 + 0.75 * k / max(1, len(picks) - 1)
        arm_ax.plot(chain[:, 0], chain[:, 1], "-o", color=(0, 0, 0, shade), ms=2, lw=1)
        points = end_points(system, theta[idx])
        arm_ax.plot(points[:, 0], points[:, 1], "x",
                    color=(0.8, 0.1, 0.1, shade), ms=4)
    final_goals = goals(system, trajectory)[-1]
    arm_ax.plot(final_goals[:, 0], final_goals[:, 1], "*", color="tab:blue", ms=10, label="desired X*")
    arm_ax.set_aspect("equal")
    arm_ax.set_title(f"{system.name}: postures t = 0 … {trajectory.t[-1]:g} s (light → dark)")
    arm_ax.legend(loc="best")
    displacement = np.sum((theta - np.array(system.q0)) ** 2, axis=1)
    tip = system.tip_arm if system.tip_arm is not None else system.n - 1
    manip = [ref.manipulability(system, q, tip)[0] for q in theta]
    disp_ax.plot(trajectory.t, displacement, label="|θ(0) − θ(t)|² (rad²)")
    disp_ax.plot(trajectory.t, manip, label=f"√det(J Jᵀ) of '{system.arms[tip].name}' (m²)")
    disp_ax.set_xlabel("t (s)")
    disp_ax.set_title("squared joint displacement and manipulability (cf. Fig. 4)")
    disp_ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
