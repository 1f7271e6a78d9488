"""The virtual-arm closed loop run by the generated C (:mod:`fmcc.engine`):
the harness's RK4 run, read back as the
:class:`~fmcc.schemes.virtual_arms.simulate.Trajectory` the NumPy
reference records, so that one :func:`figures` measures either engine."""

from __future__ import annotations

from typing import Callable

import numpy as np

from fmcc.engine import cached_harness, run_trajectory
from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.schemes.virtual_arms.simulate import Trajectory, end_points
from fmcc.trajectory import TrajectoryFile, TrajectoryFileError


def trajectory_of(system: VarmSystem, recorded: TrajectoryFile) -> Trajectory:
    """The columns of the harness's ``--trajectory`` file (harness.c.jinja);
    the end points are the forward kinematics of the recorded θ."""
    if recorded.scheme != "virtual_arms":
        raise TrajectoryFileError(f"a {recorded.scheme} trajectory, not a virtual_arms one")
    m, n = system.m, system.n
    theta, dtheta = recorded.group("theta:"), recorded.group("dtheta:")
    desired = recorded.group("desired:")
    if theta.shape[1] != m or desired.shape[1] != 2 * n:
        raise TrajectoryFileError("the trajectory's columns do not match the spec")
    state = np.column_stack([theta, dtheta, recorded.column("s")])
    points = np.array([end_points(system, row) for row in theta])
    return Trajectory(recorded.column("t"), state, recorded.column("H"), points,
                      desired.reshape(-1, n, 2))


def c_trajectory(loaded, system: VarmSystem, compile_files: Callable[[], dict[str, str]]) -> Trajectory:
    harness, _ = cached_harness(loaded, compile_files)
    steps = int(round(system.duration / system.step))
    recorded, _ = run_trajectory(harness, steps // system.record_every + 1, f"{system.name} (generated C)")
    return trajectory_of(system, recorded)
