"""The rank condition of eq. 9, rank(M_n fTr⁺) = M, per role.

M_n is diagonal and positive, so the condition is rank(fTr) = M with N = M
functions. Where fTr does not depend on the configuration the rank is exact
(SymPy rationals); otherwise it is the number of singular values above
``rank_tolerance``·σ_max at the stated configuration. σ_min is reported
either way.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from fmcc.schemes.function_modes.derive import DerivedSystem
from fmcc.schemes.function_modes.ir import RoleIR, SystemIR
from fmcc.progress import progress
from fmcc.spec import expr


@dataclass(frozen=True)
class RankReport:
    role: str
    M: int
    N: int
    rank: int
    exact: bool
    sigma_min: float
    q_r: tuple[float, ...]
    rows: np.ndarray = field(repr=False)
    #: functions whose rows add nothing to those of higher priority
    dependent: tuple[str, ...]
    #: with more functions than M: the lowest-priority ones that would be halted
    halted: tuple[str, ...]

    @property
    def rank_ok(self) -> bool:
        return self.N == self.M and self.rank == self.M


def evaluate_kinematics(derived: DerivedSystem, q_r, only: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """The kinematics function's outputs at ``q_r`` (those named in ``only``,
    or all), as NumPy arrays: the conversion costs more than the evaluation."""
    out = derived.kinematics(np.asarray(q_r, dtype=float))
    names = derived.kinematics.name_out()
    return {n: np.array(v, dtype=float) for n, v in zip(names, out) if not only or n in only}


@dataclass(frozen=True)
class NonFinite:
    """An arm coordinate whose value, or whose derivative by one virtual
    motor (an entry of aTv), is not finite at the nominal configuration."""
    coordinate: int
    #: the virtual motor of the non-finite derivative, or None: the value
    virtual: int | None
    value: float


def nonfinite_kinematics(ir: SystemIR) -> NonFinite | None:
    """The first arm coordinate whose FK value or aTv row is not finite at
    the nominal configuration (``acos`` outside its domain, ``sqrt`` at 0),
    or None. The rank of a matrix with such entries means nothing."""
    import casadi as ca
    v = ca.SX.sym("q_v", ir.M)
    env = {name: v[i] for i, name in enumerate(ir.v_names)}
    memo: dict = {}   # shared subtrees converted once (a URDF arm's FK is a DAG)
    fk = ca.vertcat(*[expr.to_casadi(node, env, memo) for node in ir.fk])
    arm = ca.Function("arm", [v], [ca.densify(fk), ca.densify(ca.jacobian(fk, v))])
    x_a, aTv = (np.array(out, dtype=float) for out in arm(np.asarray(ir.nominal_q_v, dtype=float)))
    for i in range(len(ir.fk)):
        if not np.isfinite(x_a[i, 0]):
            return NonFinite(i, None, float(x_a[i, 0]))
        for j in range(ir.M):
            if not np.isfinite(aTv[i, j]):
                return NonFinite(i, j, float(aTv[i, j]))
    return None


def numeric_rank(matrix: np.ndarray, tolerance: float) -> int:
    if matrix.size == 0:
        return 0
    sigma = np.linalg.svd(matrix, compute_uv=False)
    return int(np.sum(sigma > tolerance * max(sigma[0], 1e-300)))


def sigma_min(matrix: np.ndarray) -> float:
    if matrix.size == 0:
        return 0.0
    sigma = np.linalg.svd(matrix, compute_uv=False)
    return float(sigma[-1]) if matrix.shape[0] >= matrix.shape[1] else 0.0


def check_rank(derived: DerivedSystem, role: RoleIR, kinematics: dict) -> RankReport:
    """Decide eq. 9 for one role at the nominal configuration, whose
    kinematics outputs (:func:`evaluate_kinematics`) are ``kinematics``."""
    ir = derived.ir
    q_r = tuple(ir.nominal_q_r)
    rows = kinematics["T_F"].reshape(len(ir.functions), ir.M)[list(role.functions), :]
    exact = derived.fTr_exact(list(role.functions))
    if exact is not None:
        rank_of = lambda k: sp.Matrix(exact[:k, :]).rank()
    else:
        rank_of = lambda k: numeric_rank(rows[:k], ir.rank_tolerance)
    names = [ir.functions[i].name for i in role.functions]
    dependent, rank = [], 0
    for k in range(1, len(names) + 1):
        new_rank = rank_of(k)
        if new_rank == rank:
            dependent.append(names[k - 1])
        rank = new_rank
    halted = tuple(names[ir.M:]) if len(names) > ir.M else ()
    return RankReport(role.name, ir.M, len(names), rank, exact is not None, sigma_min(rows),
                      q_r, rows, tuple(dependent), halted)


@dataclass(frozen=True)
class WorkspaceReport:
    """σ_min of a role's fTr over a sampling of the joints' ranges."""
    role: str
    samples: int
    worst_sigma_min: float
    worst_q_v: tuple[float, ...]


def joint_box(derived: DerivedSystem) -> list[tuple[int, float, float]]:
    """The sampled ranges: each virtual motor with a position limit, within it."""
    return [(l.target_index, l.lower, l.upper) for l in derived.ir.limits
            if l.kind == "virtual_position"]


def sample_configurations(derived: DerivedSystem, samples: int, seed: int = 0) -> np.ndarray:
    """Virtual motor configurations: the limited ones uniform in their ranges,
    the others nominal; the nominal configuration is the first sample."""
    ir = derived.ir
    rng = np.random.default_rng(seed)
    q_v = np.tile(np.array(ir.nominal_q_v, dtype=float), (samples, 1))
    for k, lower, upper in joint_box(derived):
        q_v[1:, k] = rng.uniform(lower, upper, samples - 1)
    return q_v


def workspace_rank(derived: DerivedSystem, samples: int = 256, seed: int = 0) -> list[WorkspaceReport]:
    """The worst σ_min of every role over :func:`sample_configurations`."""
    ir = derived.ir
    vTr_inv = np.linalg.inv(np.array(ir.vTr.tolist(), dtype=float))
    configurations = sample_configurations(derived, samples, seed)
    rows_at = [evaluate_kinematics(derived, vTr_inv @ q_v)["T_F"].reshape(len(ir.functions), ir.M)
               for q_v in progress(configurations, "workspace sampling")]
    reports = []
    for role in ir.roles:
        sigmas = [sigma_min(T_F[list(role.functions), :]) for T_F in rows_at]
        worst = int(np.argmin(sigmas))
        reports.append(WorkspaceReport(role.name, samples, float(sigmas[worst]),
                                       tuple(float(v) for v in configurations[worst])))
    return reports
