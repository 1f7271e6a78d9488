"""The virtual-arm closed loop run by the generated C (:mod:`fmcc.engine`):
the harness's RK4 run, read back as the
:class:`~fmcc.schemes.virtual_arms.reference.simulate.Trajectory` the NumPy
reference records, so that one :func:`figures` measures either engine."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmcc.engine import FigurePlan, recorded_run
from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.schemes.virtual_arms.reference.simulate import end_points
from fmcc.schemes.virtual_arms.reference.trajectory import Trajectory
from fmcc.trajectory import TrajectoryFile, TrajectoryFileError


def trajectory_of(system: VarmSystem, recorded: TrajectoryFile) -> Trajectory:
    """The columns of the harness's ``--trajectory`` file (contexts.trajectory_columns);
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


@dataclass(frozen=True)
class VarmFigurePlan:
    """What the figures of a run read: the system (kinematics, goals) and
    the cases of Section 3.3 found by the analysis."""
    system: VarmSystem
    cases: tuple


def figure_plan(analysed) -> FigurePlan:
    system = analysed.system
    samples = int(round(system.duration / system.step)) // system.record_every + 1
    return FigurePlan(f"{__name__}:run_of", VarmFigurePlan(system, tuple(analysed.cases)), samples,
                      f"{system.name} (generated C)")


def run_of(plan: VarmFigurePlan, recorded: TrajectoryFile):
    from fmcc.schemes.virtual_arms.engines.run import simulation_run
    return simulation_run(plan.system, plan.cases, trajectory_of(plan.system, recorded))


def entry_of(analysed):
    """The cache entry of an analysed spec: its generated files and figure plan."""
    from fmcc.scheme import compile_files
    return compile_files(analysed), figure_plan(analysed)


def c_trajectory(analysed) -> Trajectory:
    """The run of the generated C for an analysed spec, from the cache."""
    loaded = analysed.loaded
    plan, recorded = recorded_run(loaded.path, loaded.overrides, lambda: entry_of(analysed))
    return trajectory_of(plan.plan.system, recorded)
