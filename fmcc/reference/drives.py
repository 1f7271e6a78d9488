"""How the harness drives each performance limit into its bound (issue 4).

For each role and each limit the harness moves the references of the role's
functions so that the limited variable travels 1.5 times the distance to its
nearer bound, ramped over ``RAMP`` seconds, and freezes them once the limit
engages. The moves come from the linearisation at the nominal configuration:

* a position limit, when no force-controlled function would have to move:
  a joint-space move of that variable alone, dq_r = (row of the limited
  variable)⁺·Δ, mapped to every function's reference, Δx_f = t_f·dq_r (the
  latched reference of rigid and spring coupling, the caller's otherwise);
* otherwise (a velocity limit, or a move a force function would resist): the
  function the compile-time table says the limit displaces pushes alone, by
  Δ/g with g = t_L·fTr⁻¹·e_slot — Fig. 1(c), where moving carries robot B
  into its limit. For a velocity limit that function must be a velocity one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmcc.analysis.rank import evaluate_kinematics
from fmcc.analysis.table import FallbackEntry
from fmcc.derive import DerivedSystem

#: seconds over which the references move; seconds of a drive run
RAMP = 1.0
DURATION = 1.5
#: a function whose move is below this is left alone
NEGLIGIBLE = 1e-9


@dataclass(frozen=True)
class Drive:
    role: int
    limit: int
    #: (function, latched, delta): each reference's total move
    moves: tuple[tuple[int, bool, float], ...]


def _bound_distance(limit, value: float) -> float:
    bound = limit.upper if limit.upper - value <= value - limit.lower else limit.lower
    return bound - value


def plan_drives(derived: DerivedSystem, table: list[FallbackEntry]) -> list[Drive]:
    ir = derived.ir
    kin = evaluate_kinematics(derived, ir.nominal_q_r)
    T_F = kin["T_F"].reshape(len(ir.functions), ir.M)
    T_L = kin["T_L"].reshape(len(ir.limits), ir.M)
    x_L = kin["x_L"].ravel()
    displaced = {(e.role, e.exceptions[0]): e.displaced[0] for e in table
                 if len(e.exceptions) == 1 and e.rank_ok}
    drives = []
    for role in ir.roles:
        A = T_F[list(role.functions), :]
        for limit in ir.limits:
            moves = None
            if limit.kind != "motor_velocity":
                distance = 1.5 * _bound_distance(limit, float(x_L[limit.index]))
                row = T_L[limit.index]
                dq = row * distance / float(row @ row)
                dx = T_F @ dq
                forces = [f for f in role.functions if ir.functions[f].kind in ("grasping", "force")]
                if all(abs(dx[f]) < NEGLIGIBLE for f in forces):
                    moves = tuple((f, ir.functions[f].latched, float(dx[f])) for f in role.functions
                                  if ir.functions[f].kind != "velocity" and abs(dx[f]) >= NEGLIGIBLE)
            if moves is None:
                moves = _displaced_driver(ir, role, limit, A, T_L, x_L, displaced)
            if moves:
                drives.append(Drive(role.index, limit.index, moves))
    return drives


def _displaced_driver(ir, role, limit, A, T_L, x_L, displaced):
    name = displaced.get((role.name, limit.name))
    if name is None:
        return None
    f = next(f for f in role.functions if ir.functions[f].name == name)
    function = ir.functions[f]
    velocity = limit.kind == "motor_velocity"
    if function.kind in ("grasping", "force") or velocity != (function.kind == "velocity"):
        return None
    slot = list(role.functions).index(f)
    g = float(T_L[limit.index] @ np.linalg.solve(A, np.eye(ir.M)[slot]))
    if abs(g) < NEGLIGIBLE:
        return None
    distance = 1.5 * (limit.upper if velocity else _bound_distance(limit, float(x_L[limit.index])))
    return ((f, function.latched, distance / g),)
