"""The structure fTr = fTa·aTv(q)·vTr (paper 1, eq. 7) that the generated
step solves with, instead of a dense M×M elimination.

fTa (per role: the role's rows, an M×M matrix C) and vTr are constant: their
inverses are computed here, exactly, with rationals. aTv depends on the
configuration but is block diagonal: each group of arm coordinates that
shares virtual motors is one small square block (grasp18: the three sum
motors of an arm pass through as 1×1 blocks, the arm's d, θ, z over q1…q3
form a 3×3 block). At run time only those blocks are factored:

    fTr x = u   ⇔   x = vTr⁻¹ · aTv⁻¹ · C⁻¹ u,
    aTrᵀ f = τ  ⇔   aTvᵀ f = vTr⁻ᵀ τ.

A spec has this structure when every role's C and vTr are invertible and
every block of aTv's sparsity is square; otherwise :func:`structure_of`
returns None and the generated step keeps the dense path.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from fmcc.schemes.function_modes.ir import SystemIR

#: a sparse constant matrix: per row, (column, value) pairs in column order
SparseRows = tuple[tuple[tuple[int, Fraction], ...], ...]


@dataclass(frozen=True)
class Block:
    """One square block of aTv: its arm coordinates (rows) and virtual
    motors (columns), each in increasing order."""
    rows: tuple[int, ...]
    cols: tuple[int, ...]


@dataclass(frozen=True)
class Structure:
    blocks: tuple[Block, ...]
    #: C⁻¹ of every role, C = the role's rows of fTa (exact)
    role_inverses: tuple[SparseRows, ...]
    vTr: SparseRows
    vTr_inverse: SparseRows
    #: vTr⁻ᵀ, for the force solve
    vTr_inverse_T: SparseRows


def connected_blocks(pattern: list[list[bool]]) -> list[tuple[list[int], list[int]]]:
    """Groups of rows and columns connected through nonzero entries, in
    order of their first row."""
    rows = len(pattern)
    cols = len(pattern[0]) if rows else 0
    parent = list(range(rows + cols))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    for i in range(rows):
        for j in range(cols):
            if pattern[i][j]:
                parent[find(i)] = find(rows + j)
    groups: dict[int, tuple[list[int], list[int]]] = {}
    for i in range(rows):
        groups.setdefault(find(i), ([], []))[0].append(i)
    for j in range(cols):
        groups.setdefault(find(rows + j), ([], []))[1].append(j)
    return sorted(groups.values())


def _invert_dense(block: list[list[Fraction]]) -> list[list[Fraction]] | None:
    """Gauss–Jordan in exact rationals; None when singular."""
    n = len(block)
    a = [row[:] + [Fraction(int(i == j)) for j in range(n)] for i, row in enumerate(block)]
    for k in range(n):
        p = next((i for i in range(k, n) if a[i][k] != 0), None)
        if p is None:
            return None
        a[k], a[p] = a[p], a[k]
        pivot = a[k][k]
        a[k] = [v / pivot for v in a[k]]
        for i in range(n):
            if i != k and a[i][k] != 0:
                factor = a[i][k]
                a[i] = [v - factor * w for v, w in zip(a[i], a[k])]
    return [row[n:] for row in a]


def exact_inverse(matrix: list[list[Fraction]]) -> SparseRows | None:
    """The inverse of a square rational matrix, block by block (its
    connected blocks), as sparse rows; None when singular or not square."""
    n = len(matrix)
    if any(len(row) != n for row in matrix):
        return None
    inverse: list[dict[int, Fraction]] = [{} for _ in range(n)]
    for rows, cols in connected_blocks([[v != 0 for v in row] for row in matrix]):
        if len(rows) != len(cols):
            return None
        block_inverse = _invert_dense([[matrix[i][j] for j in cols] for i in rows])
        if block_inverse is None:
            return None
        # (A[rows, cols])⁻¹ maps the rows' space back onto the columns
        for a, j in enumerate(cols):
            for b, i in enumerate(rows):
                if block_inverse[a][b] != 0:
                    inverse[j][i] = block_inverse[a][b]
    return tuple(tuple(sorted(row.items())) for row in inverse)


def sparse_rows(matrix: list[list[Fraction]]) -> SparseRows:
    return tuple(tuple((j, v) for j, v in enumerate(row) if v != 0) for row in matrix)


def transpose(rows: SparseRows, n: int) -> SparseRows:
    columns: list[list[tuple[int, Fraction]]] = [[] for _ in range(n)]
    for i, row in enumerate(rows):
        for j, v in row:
            columns[j].append((i, v))
    return tuple(tuple(c) for c in columns)


def _rationals(matrix: sp.MatrixBase) -> list[list[Fraction]]:
    return [[Fraction(int(sp.fraction(v)[0]), int(sp.fraction(v)[1])) for v in matrix.row(i)]
            for i in range(matrix.rows)]


def structure_of(ir: SystemIR, aTv_pattern: list[list[bool]]) -> Structure | None:
    """The structure of eq. 7 for this system, or None (dense path)."""
    M = ir.M
    blocks = []
    for rows, cols in connected_blocks(aTv_pattern):
        if len(rows) != len(cols):
            return None
        blocks.append(Block(tuple(rows), tuple(cols)))
    fTa = _rationals(ir.fTa_all)
    role_inverses = []
    for role in ir.roles:
        if len(role.functions) != M:
            return None
        inverse = exact_inverse([fTa[f] for f in role.functions])
        if inverse is None:
            return None
        role_inverses.append(inverse)
    vTr = _rationals(ir.vTr)
    vTr_inverse = exact_inverse(vTr)
    if vTr_inverse is None:
        return None
    return Structure(tuple(blocks), tuple(role_inverses), sparse_rows(vTr), vTr_inverse,
                     transpose(vTr_inverse, M))
