"""Symbolic derivation of the multilayer coordinate transformation (eq. 7).

From the IR we build, with CasADi SX:

* q_v = vTr q_r; x_a = FK(q_v); aTv = ∂x_a/∂q_v (eqs. 21–24);
  aTr = aTv·vTr (used by eq. 14 and for forces by virtual work);
* for every declared task function its position x_f = fTa x_a and its row of
  fTr = fTa·aTv·vTr (eq. 7);
* for every limit its variable and row: e_k (eq. 12), row k of vTr (eq. 13),
  row k of aTr (eq. 14);
* for the simulation plant, :mod:`fmcc.schemes.function_modes.derive.plant`.

Where the kinematics is linear the same products are also kept exact in SymPy
(``fTr_exact``), so that the rank condition (eq. 9) is decided exactly.

Each CasADi function carries its own name, input and output names; code
generation and the C callers read them from the function itself
(:func:`fmcc.codegen.casadi_c.emitted_call`), so they are written once.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from fmcc.schemes.function_modes.derive.plant import plant_forces, plant_functions, plant_truth
from fmcc.schemes.function_modes.derive.structure import Structure, structure_of
from fmcc.schemes.function_modes.ir import SystemIR
from fmcc.spec import expr


@dataclass(frozen=True)
class DerivedSystem:
    """The IR with its derived symbolic and exact forms."""
    ir: SystemIR
    #: q_r → (x_F[F], T_F[F×M], x_L[L], T_L[L×M], aTr[M×M])
    kinematics: ca.Function
    #: (P, dP, current, t) → (P, dP) one sample later (simulation only,
    #: :mod:`fmcc.schemes.function_modes.derive.plant`)
    plant_step: ca.Function | None
    #: t → ref[F]: scripted references over time (simulation only)
    scenario: ca.Function | None
    #: fTa rows of every task function (F×M), as floats
    fTa: np.ndarray
    #: aTr exact where the kinematics is linear, else None
    aTr_exact: sp.ImmutableMatrix | None
    #: fTr = fTa·aTv·vTr in factors (eq. 7), or None: the step stays dense
    structure: Structure | None = None
    #: q_r → (x_F[F], x_L[L], blocks, tau_grav[M]): what the structured step
    #: needs; ``blocks`` holds each aTv block row-major, one after the other
    step_kinematics: ca.Function | None = None
    #: (P, t) → (motor_force[M], body_force[3·bodies]): the scenario's forces
    #: for another simulator's plant (simulation only; derive/plant.py)
    plant_forces: ca.Function | None = None
    #: (P, dP, t, theta) → (tau_env[M], contact_force[C], touching[C]): the
    #: plant's true environment torque and contacts (simulation only;
    #: derive/plant.py, plant_truth)
    plant_truth: ca.Function | None = None

    def fTr_exact(self, rows: list[int]) -> sp.ImmutableMatrix | None:
        """fTr of the given task functions, exact, or None if it depends on q."""
        if self.aTr_exact is None:
            return None
        return sp.ImmutableMatrix(self.ir.fTa_all[rows, :] * self.aTr_exact)

    def limit_row_exact(self, limit_index: int) -> sp.ImmutableMatrix | None:
        """A limit's row of fTr (1×M), exact, or None if it depends on q."""
        limit = self.ir.limits[limit_index]
        M = self.ir.M
        if limit.kind == "motor_velocity":
            return sp.ImmutableMatrix(1, M, lambda i, j: 1 if j == limit.target_index else 0)
        if limit.kind == "virtual_position":
            return sp.ImmutableMatrix(self.ir.vTr[limit.target_index, :])
        if self.aTr_exact is None:
            return None
        return sp.ImmutableMatrix(self.aTr_exact[limit.target_index, :])


def _arm_kinematics(ir: SystemIR, q_r: ca.SX):
    """q_v, x_a and aTr as CasADi SX of the real motor angles."""
    vTr = ca.DM(np.array(ir.vTr.tolist(), dtype=float))
    v = ca.SX.sym("q_v", ir.M)
    env = {name: v[i] for i, name in enumerate(ir.v_names)}
    memo: dict = {}   # shared subtrees converted once (a URDF arm's FK is a DAG)
    fk = ca.vertcat(*[expr.to_casadi(node, env, memo) for node in ir.fk])
    arm = ca.Function("arm", [v], [fk, ca.jacobian(fk, v)])   # FK and aTv (eqs. 21–24)
    q_v = ca.mtimes(vTr, q_r)
    x_a, aTv = arm(q_v)
    aTr = ca.mtimes(aTv, vTr)
    return q_v, x_a, aTv, aTr


def _exact_aTr(ir: SystemIR) -> sp.ImmutableMatrix | None:
    """aTr = aTv·vTr exactly, when aTv does not depend on the configuration."""
    # CasADi answers "does aTv depend on q" without SymPy's slow Jacobian
    v = ca.SX.sym("q_v", ir.M)
    env = {name: v[i] for i, name in enumerate(ir.v_names)}
    memo: dict = {}   # shared subtrees converted once (a URDF arm's FK is a DAG)
    fk = ca.vertcat(*[expr.to_casadi(node, env, memo) for node in ir.fk])
    if ca.depends_on(ca.jacobian(fk, v), v):
        return None
    symbols = [sp.Symbol(n) for n in ir.v_names]
    env = dict(zip(ir.v_names, symbols))
    memo: dict = {}   # shared subtrees converted once (a URDF arm's FK is a DAG)
    x_a = sp.Matrix([expr.to_sympy(node, env, memo) for node in ir.fk])
    aTv = x_a.jacobian(symbols)
    if aTv.free_symbols:
        return None
    return sp.ImmutableMatrix(aTv * ir.vTr)


def _pattern(aTv: ca.SX) -> list[list[bool]]:
    """Structural nonzeros of aTv (CasADi's sparsity, no numbers involved)."""
    sparsity = aTv.sparsity()
    pattern = [[False] * aTv.size2() for _ in range(aTv.size1())]
    for i, j in zip(*sparsity.get_triplet()):
        pattern[i][j] = True
    return pattern


def _kinematics(ir: SystemIR, fTa: np.ndarray) -> tuple[ca.Function, ca.Function | None,
                                                         Structure | None]:
    """The dense kinematics (every matrix, for analysis and the dense step)
    and, where eq. 7's structure holds, the structured step's."""
    M = ir.M
    q_r = ca.SX.sym("q_r", M)
    q_v, x_a, aTv, aTr = _arm_kinematics(ir, q_r)
    F = ca.DM(fTa) if fTa.size else ca.DM(0, M)
    x_F = ca.mtimes(F, x_a)
    T_F = ca.mtimes(F, aTr)                # eq. 7, one row per task function
    x_L, T_L = [], []
    for limit in ir.limits:
        k = limit.target_index
        if limit.kind == "motor_velocity":          # eq. 12
            x_L.append(q_r[k])
            row = ca.SX(1, M)
            row[0, k] = 1
            T_L.append(row)
        elif limit.kind == "virtual_position":      # eq. 13
            x_L.append(q_v[k])
            T_L.append(ca.SX(ca.DM(np.array(ir.vTr[k, :].tolist(), dtype=float))))
        else:                                       # eq. 14
            x_L.append(x_a[k])
            T_L.append(aTr[k, :])
    x_L = ca.vertcat(*x_L) if x_L else ca.SX(0, 1)
    T_L = ca.vertcat(*T_L) if T_L else ca.SX(0, M)
    # the links' gravity torque on the real motors, removed by the RFOB
    potential = ca.SX(0)
    if ir.observers.gravity > 0:
        env = {name: q_v[i] for i, name in enumerate(ir.v_names)}
        for link in ir.links:
            potential += link.mass * ir.observers.gravity * expr.to_casadi(link.position[2], env)
    tau_grav = ca.densify(ca.gradient(potential, q_r))
    dense = ca.Function("kinematics", [q_r], [x_F, ca.densify(T_F), x_L, ca.densify(T_L),
                                              ca.densify(aTr), tau_grav],
                        ["q_r"], ["x_F", "T_F", "x_L", "T_L", "aTr", "tau_grav"], {"cse": True})
    structure = structure_of(ir, _pattern(aTv))
    if structure is None:
        return dense, None, None
    entries = [aTv[i, j] for b in structure.blocks for i in b.rows for j in b.cols]
    blocks = ca.densify(ca.vertcat(*entries))
    lean = ca.Function("step_kinematics", [q_r], [x_F, x_L, blocks, tau_grav],
                       ["q_r"], ["x_F", "x_L", "blocks", "tau_grav"], {"cse": True})
    return dense, lean, structure


def _scenario(ir: SystemIR) -> ca.Function | None:
    sim = ir.simulation
    if sim is None:
        return None
    t = ca.SX.sym("t")
    refs = [expr.to_casadi(node, {"t": t}) if node is not None else ca.SX(f.reference)
            for f, node in zip(ir.functions, sim.references)]
    return ca.Function("scenario", [t], [ca.vertcat(*refs)], ["t"], ["ref"], {"cse": True})


def derive(ir: SystemIR) -> DerivedSystem:
    """Derive the CasADi functions and exact matrices of a resolved system."""
    fTa = np.array(ir.fTa_all.tolist(), dtype=float).reshape(len(ir.functions), ir.M)
    dense, lean, structure = _kinematics(ir, fTa)
    return DerivedSystem(ir, dense, plant_functions(ir), _scenario(ir), fTa, _exact_aTr(ir),
                         structure, lean, plant_forces(ir), plant_truth(ir))
