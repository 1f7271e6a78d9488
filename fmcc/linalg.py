"""Gaussian elimination with partial pivoting on the row-equilibrated system
and a pivot test: the one definition that the NumPy reference, the
compile-time fallback table and (as generated C) the run-time step share.

Each row of A (and b) is first divided by its largest |entry|. The rows of
fTr are in different units (metres, radians, motor angles), and so are the
limit rows that replace them; equilibrated, a pivot's size says how far the
rows are from dependent whatever the units, so one threshold fits all."""

from __future__ import annotations

import numpy as np


def _eliminate(A: np.ndarray, x: np.ndarray | None, tolerance: float) -> bool:
    """Forward elimination in place on the equilibrated A (and x); False
    when a pivot is at most ``tolerance``. The same operations as the C
    loop, row by row, done a column at a time."""
    n = len(A)
    for k in range(n):
        column = np.abs(A[k:, k])
        p = k + int(column.argmax())
        if not column[p - k] > tolerance:
            return False
        if p != k:
            A[k], A[p] = A[p].copy(), A[k].copy()
            if x is not None:
                x[k], x[p] = x[p], x[k]
        factors = A[k + 1:, k] / A[k, k]
        A[k + 1:, k:] -= factors[:, None] * A[k, k:]
        if x is not None:
            x[k + 1:] -= factors * x[k]
    return True


def _equilibrated(A) -> tuple[np.ndarray, np.ndarray] | None:
    """A copy of square A with every row divided by its largest |entry|, and
    the scales; None when A is empty, not square or has a zero row."""
    A = np.array(A, dtype=float)
    if A.ndim != 2 or not A.size or A.shape[0] != A.shape[1]:
        return None
    scale = np.abs(A).max(axis=1)
    if not (scale > 0).all():
        return None
    A /= scale[:, None]
    return A, scale


def lu_solve(A: np.ndarray, b: np.ndarray, tolerance: float) -> np.ndarray | None:
    """Solve A x = b, or None when, with every row scaled to a largest
    |entry| of 1, a pivot is at most ``tolerance`` (then nothing is divided
    by almost zero)."""
    scaled = _equilibrated(A)
    if scaled is None:
        return None
    A, scale = scaled
    x = np.array(b, dtype=float) / scale
    if not _eliminate(A, x, tolerance):
        return None
    for k in range(len(x) - 1, -1, -1):
        x[k] = (x[k] - A[k, k + 1:] @ x[k + 1:]) / A[k, k]
    return x


def pivots_pass(A: np.ndarray, tolerance: float) -> bool:
    """The fallback's rank test: every pivot of :func:`lu_solve`'s
    equilibrated elimination above ``tolerance``."""
    scaled = _equilibrated(A)
    return scaled is not None and _eliminate(scaled[0], None, tolerance)
