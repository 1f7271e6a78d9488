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
from fmcc.analysis.rank import evaluate_kinematics, sample_configurations
from fmcc.linalg import substitution_passes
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
    #: other answers found where the limit is reached across the sampled
    #: workspace: (displaced functions, the virtual motor configuration)
    alternatives: tuple[tuple[tuple[str, ...], tuple[float, ...]], ...] = ()


def _exact_rows(derived: DerivedSystem, role, limits):
    """The role's and the limits' rows as exact SymPy rows, or None."""
    rows = derived.fTr_exact(list(role.functions))
    limit_rows = [derived.limit_row_exact(i) for i in limits]
    if rows is None or any(r is None for r in limit_rows):
        return None
    return [rows[i, :] for i in range(rows.rows)], limit_rows


def _exact_full_rank(rows, slot: int) -> bool:
    matrix = sp.Matrix.vstack(*rows)
    return matrix.rows == matrix.cols and matrix.rank() == matrix.cols


def _numeric_full_rank(derived: DerivedSystem):
    """The run-time test itself: :func:`fmcc.linalg.substitution_passes`.
    Pairs of limits retry the same matrices as single ones: remember them."""
    tolerance = derived.ir.fallback_tolerance
    known: dict[bytes, bool] = {}

    def full_rank(rows, slot: int) -> bool:
        matrix = np.array(rows)
        key = matrix.tobytes() + bytes([slot])
        if key not in known:
            known[key] = substitution_passes(matrix, slot, tolerance)
        return known[key]
    return full_rank


#: sampled configurations per single limit where fTr depends on q
WORKSPACE_SAMPLES = 8


def _limit_configurations(derived: DerivedSystem, limit, samples: int) -> np.ndarray:
    """Virtual motor configurations in the limited joints' box with this
    limit's own coordinate at its bounds (alternately upper and lower)."""
    configurations = sample_configurations(derived, samples + 1, seed=limit.index + 1)[1:]
    if limit.kind == "virtual_position":
        configurations[:, limit.target_index] = [limit.upper if i % 2 == 0 else limit.lower
                                                 for i in range(samples)]
    return configurations


def fallback_table(derived: DerivedSystem, depth: int = 2,
                   samples: int = WORKSPACE_SAMPLES) -> list[FallbackEntry]:
    """Fallbacks for every role and every combination of up to ``depth``
    limits, at the nominal configuration; for single limits also where the
    limit is reached across the workspace (``alternatives``)."""
    ir = derived.ir
    numeric = _numeric_full_rank(derived)
    vTr_inv = np.linalg.inv(np.array(ir.vTr.tolist(), dtype=float))

    def rows_at(q_r):
        kin = evaluate_kinematics(derived, q_r)
        return (kin["T_F"].reshape(len(ir.functions), ir.M),
                kin["T_L"].reshape(len(ir.limits), ir.M))

    T_F, T_L = rows_at(ir.nominal_q_r)
    sampled = {}
    if derived.aTr_exact is None:
        for limit in ir.limits:
            configurations = _limit_configurations(derived, limit, samples)
            sampled[limit.index] = [(tuple(q_v), rows_at(vTr_inv @ q_v)) for q_v in configurations]
    entries = []
    for role in ir.roles:
        functions = list(role.functions)
        name_of = lambda result: tuple(ir.functions[functions[s.slot]].name for s in result.substitutions)
        for count in range(1, min(depth, len(ir.limits)) + 1):
            for limits in combinations(range(len(ir.limits)), count):
                exact = _exact_rows(derived, role, limits)
                if exact is not None:
                    result = run_fallback(*exact, limits, _exact_full_rank)
                else:
                    result = run_fallback(list(T_F[functions, :]), [T_L[i] for i in limits], limits, numeric)
                displaced = name_of(result)
                alternatives = []
                if exact is None and count == 1:
                    seen = {displaced}
                    for q_v, (F_rows, L_rows) in sampled.get(limits[0], []):
                        other = run_fallback(list(F_rows[functions, :]), [L_rows[limits[0]]], limits, numeric)
                        answer = name_of(other) if other.ok else ()
                        if answer not in seen:
                            seen.add(answer)
                            alternatives.append((answer, q_v))
                entries.append(FallbackEntry(
                    role.name, tuple(ir.limits[i].name for i in limits), displaced, result.ok,
                    exact is not None,
                    None if result.ok else ir.limits[result.failed_limit].name, tuple(alternatives)))
    return entries
