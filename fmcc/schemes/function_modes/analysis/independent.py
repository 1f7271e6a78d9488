"""Independent blocks of the fallback: the connected components of the
bipartite graph of fTr's and the limit rows' nonzero entries (rows ↔ motors),
where a set of limits in different blocks has the union of their answers.

The graph also joins a row to every real motor coordinate it depends on, and
a real motor to every virtual coordinate that vTr or vTr⁻¹ couples it with,
so a block's rows depend on the block's own coordinates only (the sampled
configurations are virtual). K independent cells give K blocks.

Claim. Let a role's rows (fTr of its functions, N = M) split into blocks
whose rows have nonzeros in their own motors only, each block with as many
rows as motors, and let the role's matrix B be nonsingular at the
configuration. Then for limits l_1 … l_n (in limit-priority order) in
different blocks, :func:`fmcc.schemes.function_modes.fallback.search.run_fallback` displaces, for
each limit, the function it displaces when it is the only limit of its block
that is exceeded, and fails for exactly the limits that fail on their own.

Proof. Order rows and columns by block: the matrix A the procedure holds is
block diagonal with square blocks A_c. (i) Invariant: A stays nonsingular —
it starts as B, and a substitution is kept only when the rank test passes,
which needs a nonsingular trial matrix (exactly: rank M; numerically:
LAPACK's LU finds no zero pivot). (ii) A candidate slot s of a block d other
than the limit's block c always fails: the trial matrix has n_c + 1 rows
with nonzeros only in c's n_c columns, so its rank is below M. Numerically
the LU finds an exactly zero pivot too: rows of other blocks hold exact
zeros in d's columns, elimination by a pivot of another block subtracts
exact zeros from them, and d's n_d − 1 remaining rows are used up as
pivots before d's last column, whose pivot is then exactly zero (LinAlgError,
so :func:`fmcc.schemes.function_modes.fallback.linalg.substitution_passes` is False). (iii) For a slot s in
c, the test depends on A_c alone: exactly, rank A = Σ rank A_d with every
other A_d nonsingular by (i); numerically, the test is the sine
1 / (‖A_s‖ ‖A⁻¹ e_s‖), and A⁻¹ e_s is nonzero only in c's coordinates, where it
equals A_c⁻¹ e_s (LU with partial pivoting never mixes blocks: exact zeros
stay exact, and a row outside c is never a pivot in c's columns). (iv) So
the candidates that pass for a limit of c, and the one chosen (the first in
the same lowest-priority-first order, restricted to c), depend only on A_c;
and A_c changes only by the substitutions of c's own limits. With one limit
per block, A_c is B_c when its limit is tried, as when the limit is the only
one exceeded. With several limits in a block, the same holds for that
block's subset: the block's answer is the answer of that subset alone. ∎

So the fallback table computes sets within one block, and derives every
set that spans blocks from its per-block subsets (:func:`combine`). The
claim needs B nonsingular at the configuration; :func:`role_blocks` checks
it at the nominal configuration, and a sampled configuration where some
other block is exactly singular (a set of measure zero) would make every
candidate fail there instead.
"""

from __future__ import annotations

from itertools import product

import casadi as ca
import numpy as np

from fmcc.schemes.function_modes.derive import DerivedSystem
from fmcc.schemes.function_modes.ir import RoleIR


class _Partition:
    """Union–find over node indices."""

    def __init__(self, n: int):
        self.parent = list(range(n))

    def find(self, i: int) -> int:
        while self.parent[i] != i:
            self.parent[i] = self.parent[self.parent[i]]
            i = self.parent[i]
        return i

    def join(self, i: int, j: int) -> None:
        self.parent[self.find(i)] = self.find(j)


def _structural(matrix: ca.SX) -> list[tuple[int, int]]:
    """(row, column) of the entries of an SX matrix that are not exactly zero."""
    return [(i, j) for i in range(matrix.size1()) for j in range(matrix.size2())
            if not matrix[i, j].is_zero()]


def row_blocks(derived: DerivedSystem) -> tuple[list[int], list[int], list[int], list[int]]:
    """The block of every function row, every limit row, every real motor
    and every virtual coordinate (as the representative node of its
    component)."""
    ir = derived.ir
    M, F, L = ir.M, len(ir.functions), len(ir.limits)
    q_r = ca.SX.sym("q_r", M)
    out = derived.kinematics.call({"q_r": q_r})
    rows = ca.vertcat(out["T_F"], out["T_L"]) if F + L else ca.SX(0, M)
    # nodes: F + L rows, then M real motors, then M virtual coordinates
    partition = _Partition(F + L + 2 * M)
    motor, virtual = F + L, F + L + M
    for i, j in _structural(rows):
        partition.join(i, motor + j)
    dependence = ca.jacobian(ca.vec(rows), q_r).sparsity()
    for k, j in zip(*dependence.get_triplet()):
        # vec is column-major: entry k is row k mod (F + L)
        partition.join(k % (F + L), motor + j)
    vTr = np.array(ir.vTr.tolist(), dtype=float)
    coupled = (vTr != 0) | (np.linalg.inv(vTr).T != 0)
    for k, j in zip(*np.nonzero(coupled)):
        partition.join(virtual + int(k), motor + int(j))
    find = partition.find
    return ([find(i) for i in range(F)], [find(F + i) for i in range(L)],
            [find(motor + j) for j in range(M)], [find(virtual + k) for k in range(M)])


def role_blocks(derived: DerivedSystem, role: RoleIR, blocks, B: np.ndarray) -> list[int] | None:
    """The block of each limit, if the claim's conditions hold for ``role``:
    every block has as many of the role's rows as motors, and the role's
    matrix ``B`` (at the nominal configuration) is nonsingular; else None."""
    of_function, of_limit, motors, _ = blocks
    rows = [of_function[f] for f in role.functions]
    if len(rows) != len(motors) or any(rows.count(b) != motors.count(b) for b in set(motors)):
        return None
    if len(set(motors)) < 2 or np.linalg.matrix_rank(B) < len(motors):
        return None
    return of_limit


def combine(parts, limits: tuple[int, ...], nominal: tuple[float, ...], coordinates: list[int], of_limit):
    """The answer of ``limits`` from the answers of its per-block subsets.

    ``parts`` maps each subset (a tuple of limit indices) to its
    (substitutions, failed, alternatives): substitutions as (limit, function
    name) pairs, failed limit indices, alternatives as (names, q_v). Returns
    the same triple for ``limits``. An alternative of the set takes one
    answer per block (the nominal one or one of the block's alternatives),
    at the configuration that is nominal but in each block's coordinates,
    which come from that block's answer's configuration (a block's rows
    depend on its own coordinates only)."""
    groups: dict[int, list[int]] = {}
    for i in limits:
        groups.setdefault(of_limit[i], []).append(i)
    subsets = [tuple(g) for g in groups.values()]
    substitutions = tuple(sorted(s for subset in subsets for s in parts[subset][0]))
    failed = tuple(sorted(i for subset in subsets for i in parts[subset][1]))
    displaced = tuple(name for _, name in substitutions)
    options = []
    for subset in subsets:
        own, fails, alternatives = parts[subset]
        by_limit = [dict(own)] if not fails else [None]
        configurations = [None]
        for names, q_v in alternatives:
            by_limit.append(dict(zip(subset, names)) if names else None)
            configurations.append(q_v)
        options.append([(b, q, of_limit[subset[0]]) for b, q in zip(by_limit, configurations)])
    seen, found = {displaced}, []
    for choice in product(*options):
        if all(q is None for _, q, _ in choice):
            continue
        names = () if any(b is None for b, _, _ in choice) else \
            tuple({k: v for b, _, _ in choice for k, v in b.items()}[i] for i in limits)
        if names in seen:
            continue
        seen.add(names)
        q_v = list(nominal)
        for _, q, block in choice:
            if q is not None:
                for k, b in enumerate(coordinates):
                    if b == block:
                        q_v[k] = q[k]
        found.append((names, tuple(q_v)))
    return substitutions, failed, tuple(found)
