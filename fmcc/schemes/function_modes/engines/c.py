"""The function-mode scheme's closed loop run by the generated C
(:mod:`fmcc.engine`): the harness's trajectory file read back as a
:class:`fmcc.trajectory.Trajectory` with the groups the NumPy reference
records, so that one :func:`measure` gives the figures of either engine."""

from __future__ import annotations

import dataclasses
import os
from typing import Callable

import numpy as np

from fmcc.engine import FigurePlan, recorded_run
from fmcc.plan_json import module_types
from fmcc.schemes.function_modes import ir as ir_module
from fmcc.spec import expr
from fmcc.trajectory import Trajectory, TrajectoryFileError

#: the groups of a function-mode run, in the order of the harness's file
#: (emit/harness.py, _columns; docs/trajectory-format.md)
GROUPS = ("t", "role", "status", "plant", "current", "x", "f", "ref", "limit", "slot",
          "plant_rate", "f_true", "contact", "touching", "tau_env")
#: the plant's truth (issue 28): its coordinates' rates, each function's
#: true force, each contact's force and whether it touches, and the
#: environment's torque on each motor (what a force sensor in its drive reads)
TRUTH_GROUPS = ("plant_rate", "f_true", "contact", "touching", "tau_env")
#: the groups that hold whole numbers (a role's index, the status word, per
#: role slot a limit's index or −1), which the file stores as doubles
INTEGER_GROUPS = ("role", "status", "slot")


def trajectory_of(ir, recorded: Trajectory) -> Trajectory:
    """The harness's ``--trajectory`` file checked against the spec ``ir``:
    the groups of :data:`GROUPS`, their whole numbers as integers, as the
    reference records them."""
    if recorded.scheme != "function_modes":
        raise TrajectoryFileError(f"a {recorded.scheme} trajectory, not a function_modes one")
    # a group of no columns (a spec without limits) has no column in the file
    empty = np.zeros((len(recorded.t), 0))
    groups = {name: recorded.groups.get(name, empty) for name in GROUPS}
    widths = {name: values.shape[1] for name, values in groups.items()}
    # the plant's truth (TRUTH_GROUPS) is checked where the file has it: a
    # file of a harness before issue 28 reads back without it (no columns)
    if (widths["plant"] != ir.simulation.plant_size or widths["current"] != ir.M
            or widths["role"] != 1 or widths["status"] != 1
            or widths["plant_rate"] not in (0, ir.simulation.plant_size)
            or (widths["f_true"] and widths["f_true"] != len(ir.functions))
            or widths["contact"] != widths["touching"]
            or widths["tau_env"] not in (0, ir.M)):
        raise TrajectoryFileError("the trajectory's columns do not match the spec")
    for name in INTEGER_GROUPS:
        groups[name] = np.rint(groups[name]).astype(int)
    return Trajectory(recorded.scheme, groups)


#: the types a figure plan of this scheme holds (:mod:`fmcc.plan_json`):
#: the IR's and the expressions' dataclasses, and no other
FIGURE_TYPES = tuple(module_types(ir_module, expr))


def figure_view(ir):
    """What the figures, the CSV, the plot and the MuJoCo loop read of the
    IR, written into the cache entry as JSON (a warm run loads neither the
    spec nor SymPy): the IR without its exact matrices (vTr) and its links'
    dynamics (links), with each kinematics row (fk) cut to the names it
    moves with, which is all relied_contacts reads. A URDF arm's fk and
    links are expression trees of tens of MB (the Panda pair's: 39 of its
    41 MB, 12 s to decode on every warm run)."""
    return dataclasses.replace(ir, vTr=None, links=(), fk=tuple(_moved_by(node) for node in ir.fk))


def _moved_by(node: expr.Node) -> expr.Node:
    """An expression over the names ``node`` refers to, and no others (their
    sum, in sorted order): :func:`fmcc.spec.expr.names_in` of it is that of
    ``node``, its value is nobody's."""
    names = sorted(expr.names_in(node))
    if not names:
        return expr.Number("0")
    skeleton: expr.Node = expr.Name(names[0])
    for name in names[1:]:
        skeleton = expr.Binary("+", skeleton, expr.Name(name))
    return skeleton


def figure_plan(ir) -> FigurePlan:
    """The figure plan of a cache entry (:mod:`fmcc.engine`; ``function_modes``
    is its row of ``PLANS``), with each URDF the IR read by its absolute
    resolved path and SHA-256."""
    from fmcc.codegen.fingerprint import file_digest
    sources = sorted({os.path.realpath(path) for path in ir.sources})
    return FigurePlan("function_modes", figure_view(ir),
                      int(round(ir.simulation.duration / ir.sample_time)), f"{ir.name} (generated C)",
                      tuple((path, file_digest(path)) for path in sources))


def run_of(ir, recorded: Trajectory):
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
