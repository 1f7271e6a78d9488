"""The function-mode scheme's closed loop run by the generated C
(:mod:`fmcc.engine`): the harness's trajectory file as a
:class:`~fmcc.schemes.function_modes.reference.trajectory.Trajectory`, the same
record the NumPy reference makes, so that one :func:`measure` gives the
figures of either engine."""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from fmcc.engine import FigurePlan, recorded_run
from fmcc.schemes.function_modes.reference.trajectory import Trajectory
from fmcc.trajectory import TrajectoryFile, TrajectoryFileError


def trajectory_of(ir, recorded: TrajectoryFile) -> Trajectory:
    """The columns of the harness's ``--trajectory`` file (emit/harness.py, _columns)."""
    if recorded.scheme != "function_modes":
        raise TrajectoryFileError(f"a {recorded.scheme} trajectory, not a function_modes one")
    M, sim = ir.M, ir.simulation
    plant = recorded.group("plant:")
    if plant.shape[1] != sim.plant_size or recorded.group("current:").shape[1] != M:
        raise TrajectoryFileError("the trajectory's columns do not match the spec")
    as_int = lambda values: np.rint(values).astype(int)  # noqa: E731
    return Trajectory(recorded.column("t"), plant[:, :M], plant[:, M:], recorded.group("current:"),
                      recorded.group("x:"), recorded.group("f:"), recorded.group("ref:"),
                      recorded.group("limit:"), as_int(recorded.column("status")),
                      as_int(recorded.column("role")), as_int(recorded.group("slot:")))


def figure_view(ir):
    """The IR without its exact matrices (vTr): what the figures, the CSV
    and the plot read, pickled into the cache entry (a warm run loads
    neither the spec nor SymPy)."""
    return dataclasses.replace(ir, vTr=None)


def figure_plan(ir) -> FigurePlan:
    from fmcc.codegen.fingerprint import file_digest
    return FigurePlan(f"{__name__}:run_of", figure_view(ir),
                      int(round(ir.simulation.duration / ir.sample_time)), f"{ir.name} (generated C)",
                      tuple((path, file_digest(path)) for path in ir.sources))


def run_of(ir, recorded: TrajectoryFile):
    """The :class:`~fmcc.scheme.SimulationRun` of a C run's trajectory."""
    from fmcc.schemes.function_modes.engines.measure import simulation_run
    return simulation_run(ir, trajectory_of(ir, recorded), "generated C")


def c_trajectory(loaded, analyse: Callable[[], object]) -> Trajectory:
    """The scenario run by the generated controller against the generated
    plant, from the cache (compiled and built on a miss, from the analysis
    ``analyse()`` returns)."""
    plan, recorded = recorded_run(loaded.path, loaded.overrides, lambda: entry_of(analyse()))
    return trajectory_of(plan.plan, recorded)


def entry_of(analysed):
    """The cache entry of an analysed spec: its generated files and figure
    plan. A spec whose modes fail the stability analysis is simulated all
    the same (to see what it does), with the analysis' lines as a warning."""
    import sys
    from fmcc.scheme import compile_files
    from fmcc.schemes.function_modes.analysis.verdicts import located_stability_errors
    for line in located_stability_errors(analysed):
        print(f"warning: {line}", file=sys.stderr)
    return compile_files(analysed, verify=False), figure_plan(analysed.ir)
