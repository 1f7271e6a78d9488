"""The function-mode scheme's closed loop run by the generated C
(:mod:`fmcc.engine`): the harness's trajectory file as a
:class:`~fmcc.schemes.function_modes.reference.simulate.Trajectory`, the same
record the NumPy reference makes, so that one :func:`measure` gives the
figures of either engine."""

from __future__ import annotations

from typing import Callable

import numpy as np

from fmcc.engine import cached_harness, run_trajectory
from fmcc.schemes.function_modes.reference.simulate import Trajectory
from fmcc.trajectory import TrajectoryFile, TrajectoryFileError


def trajectory_of(ir, recorded: TrajectoryFile) -> Trajectory:
    """The columns of the harness's ``--trajectory`` file (harness.c.jinja)."""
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


def c_trajectory(loaded, ir, compile_files: Callable[[], dict[str, str]]) -> Trajectory:
    """The scenario run by the generated controller against the generated
    plant, from the cache (compiled and built on a miss)."""
    harness, _ = cached_harness(loaded, compile_files)
    samples = int(round(ir.simulation.duration / ir.sample_time))
    recorded, _ = run_trajectory(harness, samples, f"{ir.name} (generated C)")
    return trajectory_of(ir, recorded)
