"""Closed-loop simulation of a virtual-arm system with the NumPy reference.

Fixed-step classical Runge–Kutta (RK4) on the state (θ, θ̇, s) with the spec's
step; the generated harness integrates the same way, so their trajectories
agree to rounding. Every ``record_every`` steps a sample is kept.
"""

from __future__ import annotations

import numpy as np

from fmcc.progress import progress_bar
from fmcc.schemes.virtual_arms.reference import step as ref
from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.trajectory import Trajectory


def rk4_step(system: VarmSystem, t: float, state: np.ndarray, h: float) -> np.ndarray:
    k1 = ref.derivative(system, t, state)
    k2 = ref.derivative(system, t + h / 2, state + h / 2 * k1)
    k3 = ref.derivative(system, t + h / 2, state + h / 2 * k2)
    k4 = ref.derivative(system, t + h, state + h * k3)
    return state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def initial_state(system: VarmSystem) -> np.ndarray:
    return np.concatenate([system.q0, system.dq0, [system.s0]])


def end_points(system: VarmSystem, theta: np.ndarray) -> np.ndarray:
    """Every virtual end point (n × 2) at the joint angles ``theta``: the
    forward kinematics of a recorded sample, computed where a figure or a
    plot needs it (the trajectory records θ, not the points)."""
    p = ref.pose(system, theta)
    return np.array([ref.point(p, a.link, a.distance) for a in system.arms])


def goals(system: VarmSystem, trajectory: Trajectory) -> np.ndarray:
    """Each sample's goal X*ᵢ(t) of every virtual arm (samples × n × 2)."""
    return trajectory.group("desired").reshape(-1, system.n, 2)


def simulate(system: VarmSystem, progress: bool = False) -> Trajectory:
    """RK4 with the reference controller (``progress``: a bar on a
    terminal's stderr, :mod:`fmcc.progress`)."""
    steps = int(round(system.duration / system.step))
    bar = progress_bar(steps, f"{system.name} (NumPy reference)") if progress else None
    state = initial_state(system)
    t_rec, states, H, desired = [], [], [], []

    def record(k: int, state: np.ndarray):
        t = k * system.step
        m = system.m
        xdes = ref.desired(system, t)
        t_rec.append(t)
        states.append(state.copy())
        H.append(ref.energy(system, state[:m], state[m:2 * m], state[2 * m], xdes))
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
    m, states = system.m, np.array(states)
    column = lambda values: np.array(values).reshape(-1, 1)  # noqa: E731
    # the groups of the harness's trajectory file (engines/c.py, GROUPS)
    return Trajectory("virtual_arms", {
        "t": column(t_rec), "theta": states[:, :m], "dtheta": states[:, m:2 * m],
        "s": states[:, 2 * m:], "H": column(H), "desired": np.array(desired).reshape(len(t_rec), -1)})
