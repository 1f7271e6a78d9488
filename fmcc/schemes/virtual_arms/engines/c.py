"""The virtual-arm closed loop run by the generated C (:mod:`fmcc.engine`):
the harness's RK4 run, read back as a :class:`fmcc.trajectory.Trajectory`
with the groups the NumPy reference records, so that one :func:`figures`
measures either engine."""

from __future__ import annotations

from dataclasses import dataclass

from fmcc.engine import FigurePlan, recorded_run
from fmcc.plan_json import module_types
from fmcc.schemes.virtual_arms import ir as ir_module
from fmcc.schemes.virtual_arms.analysis.cases import CaseReport
from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.spec import expr
from fmcc.trajectory import Trajectory, TrajectoryFileError

#: the groups of a virtual-arm run, in the order of the harness's file
#: (emit/contexts.py, trajectory_columns; docs/trajectory-format.md); the end
#: points are not among them: they are the forward kinematics of θ
#: (reference/simulate.py, end_points)
GROUPS = ("t", "theta", "dtheta", "s", "H", "desired")


def trajectory_of(system: VarmSystem, recorded: Trajectory) -> Trajectory:
    """The harness's ``--trajectory`` file checked against the spec's system:
    the groups of :data:`GROUPS`, with the spec's joints and goals."""
    if recorded.scheme != "virtual_arms":
        raise TrajectoryFileError(f"a {recorded.scheme} trajectory, not a virtual_arms one")
    widths = {name: recorded.groups[name].shape[1] for name in GROUPS if name in recorded.groups}
    if widths != {"t": 1, "theta": system.m, "dtheta": system.m, "s": 1, "H": 1, "desired": 2 * system.n}:
        raise TrajectoryFileError("the trajectory's columns do not match the spec")
    return Trajectory(recorded.scheme, {name: recorded.groups[name] for name in GROUPS})


@dataclass(frozen=True)
class VarmFigurePlan:
    """What the figures of a run read: the system (kinematics, goals) and
    the cases of Section 3.3 found by the analysis."""
    system: VarmSystem
    cases: tuple


#: the types a figure plan of this scheme holds (:mod:`fmcc.plan_json`)
FIGURE_TYPES = (VarmFigurePlan, CaseReport, *module_types(ir_module, expr))


def figure_plan(analysed) -> FigurePlan:
    """The figure plan of a cache entry (:mod:`fmcc.engine`; ``virtual_arms``
    is its row of ``PLANS``): a virtual-arm spec names no other file."""
    system = analysed.system
    samples = int(round(system.duration / system.step)) // system.record_every + 1
    return FigurePlan("virtual_arms", VarmFigurePlan(system, tuple(analysed.cases)), samples,
                      f"{system.name} (generated C)")


def run_of(plan: VarmFigurePlan, recorded: Trajectory):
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
