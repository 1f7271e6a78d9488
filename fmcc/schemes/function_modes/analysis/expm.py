"""The matrix exponential, in NumPy (issue 30).

The analysis needs e^{A h} for its zero-order holds (the mode loops' plant,
the whole loop's plant and its hold). SciPy's ``scipy.linalg.expm`` was its one
use of SciPy in ``fmcc check`` and ``compile``, and importing ``scipy.linalg``
takes 0.3 s, a fifth of a small spec's whole check (its array-API layer
imports all of NumPy's submodules). This is SciPy's method: scaling and squaring with
diagonal Padé approximants of degree 3 to 13, chosen from the norms of A's
powers ‖A^k‖₁^{1/k} rather than from ‖A‖₁, with the bound ℓ that keeps the
Padé error at the unit roundoff (A. H. Al-Mohy and N. J. Higham, "A new
scaling and squaring algorithm for the matrix exponential", SIAM J. Matrix
Anal. Appl. 31(3), 2009, Algorithm 5.1, with exact norms). Scaling by ‖A‖₁
alone (Higham 2005) overscales the stiff plants' holds: 6e-11 of relative
error against 4e-15 on a 10 ms hold of a 6-motor plant.
tests/function_modes/test_expm.py holds it to SciPy's and to mpmath's.
"""

from __future__ import annotations

import math

import numpy as np

#: the Padé degrees m, each with the largest η (the powers' norms) it is used for
THETA = ((3, 1.495585217958292e-2), (5, 2.539398330063230e-1), (7, 9.504178996162932e-1),
         (9, 2.097847961257068e0))
#: degree 13's bound, of the 2009 algorithm (4.25, not 2005's 5.37)
THETA_13 = 4.25
#: the coefficients b_0 … b_m of the degree-m Padé approximant's numerator
PADE = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0,
        110880.0, 3960.0, 90.0, 1.0),
    13: (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
         129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
         40840800.0, 960960.0, 16380.0, 182.0, 1.0),
}
#: 1/|c_{2m+1}|, the leading coefficient of the degree-m approximant's
#: backward error (Higham 2005, eqs. 2.2 and 2.6)
ERROR_COEFFICIENT = {3: 100800.0, 5: 10059033600.0, 7: 4487938430976000.0,
                     9: 5914384781877411840000.0, 13: 113250775606021113483283660800000000.0}
#: IEEE double's unit roundoff
UNIT_ROUNDOFF = 2.0 ** -53


def _norm(A: np.ndarray) -> float:
    return float(np.abs(A).sum(axis=0).max())


def expm(A: np.ndarray) -> np.ndarray:
    """e^A of a square real matrix. A matrix too large for the squarings
    gives inf or NaN entries (the callers check them)."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if n == 0:
        return np.eye(0)
    if not np.isfinite(A).all():
        return np.full((n, n), np.nan)
    powers = {1: A, 2: A @ A}
    powers[4] = powers[2] @ powers[2]
    powers[6] = powers[4] @ powers[2]
    d = {k: _norm(powers[k]) ** (1.0 / k) for k in (4, 6)}
    eta = max(d[4], d[6])
    for m, theta in THETA[:2]:
        if eta <= theta and _ell(A, m) == 0:
            return _pade(powers, m)
    powers[8] = powers[4] @ powers[4]
    d[8] = _norm(powers[8]) ** (1.0 / 8)
    eta = max(d[6], d[8])
    for m, theta in THETA[2:]:
        if eta <= theta and _ell(A, m) == 0:
            return _pade(powers, m)
    d[10] = _norm(powers[4] @ powers[6]) ** (1.0 / 10)
    eta = min(eta, max(d[8], d[10]))
    if not math.isfinite(eta):
        return np.full((n, n), np.nan)    # A's powers overflow: so would e^A's squarings
    squarings = 0 if eta == 0 else max(0, math.ceil(math.log2(eta / THETA_13)))
    squarings += _ell(A / 2.0 ** squarings, 13)
    scaled = {k: powers[k] / 2.0 ** (k * squarings) for k in (1, 2, 4, 6)}
    E = _pade(scaled, 13)
    for _ in range(squarings):
        E = E @ E
    return E


def _ell(A: np.ndarray, m: int) -> int:
    """The extra squarings that keep the degree-m approximant's backward
    error at the unit roundoff (Al-Mohy and Higham 2009, eq. 5.1):
    ‖|A|^{2m+1}‖₁, exact, from 1ᵀ|A| multiplied 2m + 1 times."""
    norm = _norm(A)
    if norm == 0:
        return 0
    magnitude = np.abs(A)
    row = np.ones(A.shape[0])
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(2 * m + 1):
            row = row @ magnitude
        alpha = float(row.max()) / (norm * ERROR_COEFFICIENT[m])
    if not alpha > 0 or not math.isfinite(alpha):
        return 0    # the bound overflows: the norms' squarings stand
    return max(0, math.ceil(math.log2(alpha / UNIT_ROUNDOFF) / (2 * m)))


def _pade(powers: dict[int, np.ndarray], m: int) -> np.ndarray:
    """The degree-m diagonal Padé approximant of e^A, (V − U)⁻¹(V + U), with
    U its odd part and V its even part; ``powers`` holds A, A², A⁴, A⁶ (and
    A⁸ for degree 9)."""
    b = PADE[m]
    A, A2 = powers[1], powers[2]
    identity = np.eye(A.shape[0])
    if m == 13:
        A4, A6 = powers[4], powers[6]
        U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2)
                 + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * identity)
        V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * identity
    else:
        odd, even = b[1] * identity, b[0] * identity
        for k in range(2, m + 1, 2):
            odd, even = odd + b[k + 1] * powers[k], even + b[k] * powers[k]
        U, V = A @ odd, even
    return np.linalg.solve(V - U, V + U)
