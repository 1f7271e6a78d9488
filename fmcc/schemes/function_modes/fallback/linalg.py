"""Gaussian elimination with partial pivoting and a relative pivot test, and
the fallback's rank test: the definitions that the NumPy reference, the
compile-time fallback table and (as generated C) the run-time step share."""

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


def substitution_passes(A: np.ndarray, slot: int, tolerance: float) -> bool:
    """The fallback's rank test (eq. 9) for a matrix whose row ``slot`` was
    just substituted: the sine of the angle between that row and the span of
    the other rows exceeds ``tolerance``. The sine is 1 / (‖A_slot‖ ‖A⁻¹ e_slot‖),
    since A⁻¹ e_slot is orthogonal to every other row and has A_slot · A⁻¹ e_slot
    = 1. In the rank-one form the run-time step uses, with the matrix before
    the substitution B, c = B⁻¹ e_slot and its Sherman–Morrison denominator
    d = A_slot · c: A⁻¹ e_slot = c / d, so the test reads |d| > tolerance ‖A_slot‖ ‖c‖.
    Invariant to the scale of each row (rows of fTr have different units)."""
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or not 0 <= slot < A.shape[0]:
        return False
    e = np.zeros(A.shape[0])
    e[slot] = 1.0
    # LAPACK's LU stops only at an exactly zero pivot (as the C's zero
    # threshold); a matrix singular to rounding gives a huge column instead,
    # which fails the test below
    try:
        column = np.linalg.solve(A, e)
    except np.linalg.LinAlgError:
        return False
    return bool(np.all(np.isfinite(column))
                and tolerance * np.linalg.norm(A[slot]) * np.linalg.norm(column) < 1.0)


#: the 1-norm condition number of B up to which :func:`first_substitution`
#: trusts B⁻¹: c_s then carries a relative error of about cond × 2.2e-16,
#: at most 2e-8; for a tiny tolerance the limit is lower still, so that the
#: error stays below 1e-3 × tolerance. Beyond it each trial is solved alone
CONDITION_LIMIT = 1e8


#: what :func:`first_substitution` knows of B before it looks at a row:
#: (B⁻¹, the norms of its columns) where it trusts B⁻¹, else None
TrustedInverse = tuple[np.ndarray, np.ndarray] | None


def trusted_inverse(B: np.ndarray, tolerance: float) -> TrustedInverse:
    """B⁻¹ and its columns' norms, where B is invertible and its 1-norm
    condition number is below ``CONDITION_LIMIT`` (or less, for a tiny
    ``tolerance``); else None. The part of :func:`first_substitution` that
    depends on B alone: the table computes it once per matrix."""
    B = np.asarray(B, dtype=float)
    try:
        inverse = np.linalg.inv(B)
    except np.linalg.LinAlgError:
        return None
    # the 1-norm condition number, max column sum of |B| times that of |B⁻¹|
    # (NaN in an overflowed inverse fails the comparison)
    limit = min(CONDITION_LIMIT, 1e-3 * tolerance / np.finfo(float).eps)
    if not np.abs(B).sum(axis=0).max() * np.abs(inverse).sum(axis=0).max() < limit:
        return None
    return inverse, np.sqrt(np.einsum("ij,ij->j", inverse, inverse))


def first_substitution(B: np.ndarray, row: np.ndarray, candidates, tolerance: float,
                       trusted: TrustedInverse | bool = True) -> int | None:
    """The first of ``candidates`` whose row of B (an array, or its rows) can
    be replaced by ``row`` so that :func:`substitution_passes` holds, or None.
    All candidates at once from B⁻¹, in the rank-one form (c_s = B⁻¹ e_s,
    d_s = row · c_s; passes iff |d_s| > tolerance ‖row‖ ‖c_s‖), as the
    run-time step does; one inverse instead of a solve per candidate. Where B
    is singular or its condition number exceeds ``CONDITION_LIMIT`` (or less,
    for a tiny ``tolerance``), each trial matrix is tested alone.
    ``trusted`` is :func:`trusted_inverse` of B where the caller has it
    (True: compute it here)."""
    B = np.asarray(B, dtype=float)
    row = np.asarray(row, dtype=float)
    if B.size == 0:
        return None
    if trusted is True:
        trusted = trusted_inverse(B, tolerance)
    if trusted is not None:
        inverse, column_norms = trusted
        d = row @ inverse
        passes = np.abs(d) > tolerance * np.sqrt(row @ row) * column_norms
        return next((s for s in candidates if passes[s]), None)
    for s in candidates:
        trial = B.copy()
        trial[s] = row
        if substitution_passes(trial, s, tolerance):
            return s
    return None
