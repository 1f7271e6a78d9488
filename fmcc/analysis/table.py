"""The compile-time fallback table: every role × every set of up to ``depth``
simultaneous limit activations, run through :func:`run_fallback`.

Where fTr and the limit rows are constant the substituted matrices are tested
exactly (SymPy); otherwise numerically at the nominal configuration.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
import sympy as sp

from fmcc.analysis.fallback import run_fallback
from fmcc.analysis.rank import evaluate_kinematics
from fmcc.linalg import pivots_pass
from fmcc.derive import DerivedSystem


@dataclass(frozen=True)
class FallbackEntry:
    role: str
    exceptions: tuple[str, ...]
    #: displaced function per exception, in the order of ``exceptions``
    displaced: tuple[str, ...]
    rank_ok: bool
    exact: bool
    #: the limit for which no function could make room, if any
    failed: str | None


def _exact_rows(derived: DerivedSystem, role, limits):
    """The role's and the limits' rows as exact SymPy rows, or None."""
    rows = derived.fTr_exact(list(role.functions))
    limit_rows = [derived.limit_row_exact(i) for i in limits]
    if rows is None or any(r is None for r in limit_rows):
        return None
    return [rows[i, :] for i in range(rows.rows)], limit_rows


def _exact_full_rank(rows) -> bool:
    matrix = sp.Matrix.vstack(*rows)
    return matrix.rows == matrix.cols and matrix.rank() == matrix.cols


def _numeric_full_rank(derived: DerivedSystem):
    """The run-time test itself: LU pivots above ``fallback_tolerance``."""
    tolerance = derived.ir.fallback_tolerance
    return lambda rows: pivots_pass(np.array(rows), tolerance)


def fallback_table(derived: DerivedSystem, depth: int = 2) -> list[FallbackEntry]:
    """Fallbacks for every role and every combination of up to ``depth`` limits."""
    ir = derived.ir
    kin = evaluate_kinematics(derived, ir.nominal_q_r)
    T_F = kin["T_F"].reshape(len(ir.functions), ir.M)
    T_L = kin["T_L"].reshape(len(ir.limits), ir.M)
    numeric = _numeric_full_rank(derived)
    entries = []
    for role in ir.roles:
        task_rows = T_F[list(role.functions), :]
        for count in range(1, min(depth, len(ir.limits)) + 1):
            for limits in combinations(range(len(ir.limits)), count):
                exact = _exact_rows(derived, role, limits)
                if exact is not None:
                    result = run_fallback(*exact, limits, _exact_full_rank)
                else:
                    result = run_fallback(list(task_rows), [T_L[i] for i in limits], limits, numeric)
                displaced = tuple(ir.functions[role.functions[s.slot]].name
                                  for s in result.substitutions)
                entries.append(FallbackEntry(
                    role.name, tuple(ir.limits[i].name for i in limits), displaced, result.ok,
                    exact is not None,
                    None if result.ok else ir.limits[result.failed_limit].name))
    return entries
