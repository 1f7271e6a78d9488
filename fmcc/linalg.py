"""Gaussian elimination with partial pivoting and a relative pivot test: the
one definition that the NumPy reference, the compile-time fallback table and
(as generated C) the run-time step share."""

from __future__ import annotations

import numpy as np


def lu_solve(A: np.ndarray, b: np.ndarray, tolerance: float) -> np.ndarray | None:
    """Solve A x = b, or None when a pivot is at most ``tolerance`` × the
    largest |entry| of A (then nothing is divided by almost zero)."""
    A = np.array(A, dtype=float)
    x = np.array(b, dtype=float)
    n = len(x)
    scale = np.max(np.abs(A)) if A.size else 0.0
    if not scale > 0:
        return None
    threshold = tolerance * scale
    for k in range(n):
        p = k + int(np.argmax(np.abs(A[k:, k])))
        if not abs(A[p, k]) > threshold:
            return None
        if p != k:
            A[[k, p]] = A[[p, k]]
            x[[k, p]] = x[[p, k]]
        # the same operations as the C loop, row by row, done at once
        factors = A[k + 1:, k] / A[k, k]
        A[k + 1:, k:] -= np.outer(factors, A[k, k:])
        x[k + 1:] -= factors * x[k]
    for k in range(n - 1, -1, -1):
        x[k] = (x[k] - A[k, k + 1:] @ x[k + 1:]) / A[k, k]
    return x


def pivots_pass(A: np.ndarray, tolerance: float) -> bool:
    """The fallback's rank test: every pivot of :func:`lu_solve`'s
    elimination above ``tolerance`` × max |entry|."""
    A = np.asarray(A, dtype=float)
    return A.ndim == 2 and A.shape[0] == A.shape[1] and \
        lu_solve(A, np.zeros(A.shape[0]), tolerance) is not None
