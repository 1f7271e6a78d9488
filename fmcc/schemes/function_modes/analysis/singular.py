"""The singular set of fTr, symbolically (issue 4).

fTr = fTa·aTv·vTr with fTa and vTr constant and invertible for a full-rank
role, so fTr is singular exactly where aTv is. aTv is block diagonal (one
block per group of arm coordinates that share virtual motors); the singular
set is where some block's determinant vanishes. Each block's determinant is
computed once per shape, with its symbols renamed canonically, so the three
identical arms of grasp18 cost one determinant.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from sympy.matrices.utilities import dotprodsimp

from fmcc.schemes.function_modes.analysis.rank import numeric_rank
from fmcc.schemes.function_modes.derive.structure import connected_blocks
from fmcc.schemes.function_modes.ir import SystemIR
from fmcc.spec import expr

#: blocks larger than this are not expanded symbolically
MAX_BLOCK = 4


@dataclass(frozen=True)
class SingularBlock:
    coordinates: tuple[str, ...]      # arm coordinates of the block
    motors: tuple[str, ...]           # virtual motors of the block
    determinant: str | None           # None: too large to expand
    factors: tuple[str, ...]          # the factors whose zeros are singular
    #: the same factors as SymPy expressions of the virtual motors
    expressions: tuple[sp.Basic, ...] = field(default=(), compare=False, repr=False)


def _large_blocks(ir: SystemIR) -> list[SingularBlock] | None:
    """The blocks of aTv by CasADi's structural pattern when one of them is
    larger than :data:`MAX_BLOCK` (a URDF arm's 7×7), else None. SymPy's
    Jacobian of a 7-joint chain takes tens of seconds and its determinant is
    not expanded anyway, so such a system is partitioned without SymPy and
    its large blocks are reported unexpanded; CasADi's pattern may keep an
    entry SymPy would simplify to zero, so a block here can be coarser than
    SymPy's, never finer."""
    import casadi as ca
    v = ca.SX.sym("q_v", ir.M)
    env = {name: v[i] for i, name in enumerate(ir.v_names)}
    memo: dict = {}
    fk = ca.vertcat(*[expr.to_casadi(node, env, memo) for node in ir.fk])
    aTv = ca.jacobian(fk, v)
    pattern = [[False] * ir.M for _ in range(ir.M)]
    for i, j in zip(*aTv.sparsity().get_triplet()):
        pattern[i][j] = True
    blocks = connected_blocks(pattern)
    if all(len(rows) <= MAX_BLOCK and len(cols) <= MAX_BLOCK for rows, cols in blocks):
        return None
    found = []
    for rows, cols in blocks:
        coordinates = tuple(ir.a_names[i] for i in rows)
        motors = tuple(ir.v_names[j] for j in cols)
        block = ca.vertcat(*[aTv[i, j] for i in rows for j in cols])
        if not ca.depends_on(block, v):
            continue    # a constant block: never singular if the rank is full
        if len(rows) != len(cols) or len(rows) > MAX_BLOCK:
            found.append(SingularBlock(coordinates, motors, None, ()))
            continue
        found.extend(_expanded(ir, rows, cols))
    return found


def _expanded(ir: SystemIR, rows: list[int], cols: list[int]) -> list[SingularBlock]:
    """The singular set of the aTv block (rows, cols) in SymPy alone."""
    sub = dataclasses.replace(ir, fk=tuple(ir.fk[i] for i in rows),
                              a_names=tuple(ir.a_names[i] for i in rows))
    return [b for b in _sympy_singular_set(sub) if set(b.motors) <= {ir.v_names[j] for j in cols}]


def singular_set(ir: SystemIR) -> list[SingularBlock]:
    large = _large_blocks(ir)
    return _sympy_singular_set(ir) if large is None else large


def _simplified_by_factor(expression: sp.Basic) -> sp.Basic:
    """``expression`` simplified: cancelled and factored, each factor's base
    simplified on its own (sin² + cos² → 1 there), then the short product
    simplified as a whole, for identities across factors
    ((1 − sin x)(1 + sin x)/cos² x is 1, not two singular factors). The
    whole determinant's simplify at once took 1.3 s of grasp18's check."""
    factors = sp.Mul.make_args(sp.factor(sp.cancel(expression)))
    return sp.simplify(sp.Mul(*(sp.simplify(base) ** exponent
                                for base, exponent in (f.as_base_exp() for f in factors))))


def _sympy_singular_set(ir: SystemIR) -> list[SingularBlock]:
    symbols = [sp.Symbol(n) for n in ir.v_names]
    env = dict(zip(ir.v_names, symbols))
    memo: dict = {}   # shared subtrees converted once (a URDF arm's FK is a DAG)
    x_a = sp.Matrix([expr.to_sympy(node, env, memo) for node in ir.fk])
    aTv = x_a.jacobian(symbols)
    cache: dict[sp.Basic, tuple[sp.Basic, tuple[sp.Basic, ...]]] = {}
    blocks = []
    pattern = [[aTv[i, j] != 0 for j in range(aTv.cols)] for i in range(aTv.rows)]
    for rows, cols in connected_blocks(pattern):
        block = aTv.extract(rows, cols)
        motors = tuple(ir.v_names[j] for j in cols)
        coordinates = tuple(ir.a_names[i] for i in rows)
        if not block.free_symbols:
            continue    # a constant block: never singular if the rank is full
        if len(rows) != len(cols) or len(rows) > MAX_BLOCK:
            blocks.append(SingularBlock(coordinates, motors, None, ()))
            continue
        canonical = {s: sp.Symbol(f"_v{k}") for k, s in enumerate(symbols[j] for j in cols)}
        key = sp.ImmutableMatrix(block.xreplace(canonical))
        if key not in cache:
            # each entry's fraction cancelled first, then the cofactor
            # expansion unsimplified (at most 4 × 4): simplify and factor
            # once at the end. SymPy's default det simplifies every product
            # on the way (dotprodsimp), 3.6 s of grasp18's check against 0.8 s
            with dotprodsimp(False):
                expanded = key.applyfunc(sp.cancel).det(method="laplace")
            determinant = sp.factor(_simplified_by_factor(expanded))
            numerator, _ = sp.fraction(sp.together(determinant))
            factors = tuple(f for f in sp.Mul.make_args(sp.factor(numerator)) if f.free_symbols)
            cache[key] = (determinant, factors)
        determinant, factors = cache[key]
        back = {v: k for k, v in canonical.items()}
        expressions = tuple(f.xreplace(back) for f in factors)
        blocks.append(SingularBlock(coordinates, motors, str(determinant.xreplace(back)),
                                    tuple(str(f) for f in expressions), expressions))
    return blocks


@dataclass(frozen=True)
class SingularAt:
    """A block of aTv that loses rank at a configuration, and the factor of
    its determinant nearest zero there (None: the block is not expanded)."""
    block: SingularBlock
    factor: str | None
    value: float


def singular_at_nominal(ir: SystemIR, aTr: np.ndarray) -> list[SingularAt]:
    """The blocks of aTv that lose rank at the nominal configuration.

    aTv = aTr·vTr⁻¹ there is judged with the rank test of eq. 9 (numeric,
    ``rank_tolerance``); the factor named is the one of least magnitude at
    ``ir.nominal_q_v``."""
    aTv = np.asarray(aTr, dtype=float).reshape(ir.M, ir.M) @ np.linalg.inv(
        np.array(ir.vTr.tolist(), dtype=float))
    at = {sp.Symbol(n): sp.Float(q) for n, q in zip(ir.v_names, ir.nominal_q_v)}
    found = []
    for block in singular_set(ir):
        rows = [ir.a_names.index(c) for c in block.coordinates]
        cols = [ir.v_names.index(v) for v in block.motors]
        if numeric_rank(aTv[np.ix_(rows, cols)], ir.rank_tolerance) == min(len(rows), len(cols)):
            continue
        values = [abs(complex(sp.N(f.xreplace(at)))) for f in block.expressions]
        if values:
            k = int(np.argmin(values))
            found.append(SingularAt(block, block.factors[k], values[k]))
        else:
            found.append(SingularAt(block, None, 0.0))
    return found
