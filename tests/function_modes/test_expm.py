"""The analysis' matrix exponential (fmcc/schemes/function_modes/analysis/expm.py)
against SciPy's and, on stiff holds, against mpmath's at 40 digits."""

import mpmath
import numpy as np
import pytest
import scipy.linalg

from fmcc.schemes.function_modes.analysis.expm import expm


def _relative(E, reference):
    return float(np.abs(E - reference).max() / np.abs(reference).max())


@pytest.mark.parametrize("n", [1, 2, 3, 7, 30, 120])
@pytest.mark.parametrize("scale", [0.0, 1e-4, 1e-2, 0.2, 1.0, 5.0, 30.0])
def test_random_matrices_as_scipy(n, scale):
    # every Padé degree (3 to 13) and squarings from none to several
    A = np.random.default_rng(n).standard_normal((n, n)) * scale
    assert _relative(expm(A), scipy.linalg.expm(A)) < 1e-12


def _stiff_hold(h: float) -> np.ndarray:
    """The block [[A, B], [0, 0]]·h of a 6-motor plant's zero-order hold
    (closed_loop.py, ``hold``): springs from 1e2 to 1e6 per unit inertia,
    coupled, and damping to 1e3."""
    rng = np.random.default_rng(1)
    m = 6
    AP = -np.diag(rng.uniform(1e2, 1e6, m)) + 1e3 * rng.standard_normal((m, m))
    AV = -np.diag(rng.uniform(1.0, 1e3, m))
    block = np.zeros((3 * m, 3 * m))
    block[:m, m:2 * m], block[m:2 * m, :m], block[m:2 * m, m:2 * m] = np.eye(m), AP, AV
    block[m:2 * m, 2 * m:] = rng.standard_normal((m, m))
    return block * h


@pytest.mark.parametrize("h", [1e-5, 5e-4, 1e-3, 1e-2])
def test_stiff_holds_to_the_roundoff(h):
    # scaling by ‖A‖₁ alone (Higham 2005) is 6e-11 off at 10 ms: the
    # powers' norms keep it at the roundoff, as SciPy's
    X = _stiff_hold(h)
    mpmath.mp.dps = 40
    exact = np.array(mpmath.expm(mpmath.matrix(X.tolist())).tolist(), dtype=float)
    assert _relative(expm(X), exact) < 2e-14


def test_edge_cases():
    assert expm(np.zeros((0, 0))).shape == (0, 0)
    assert expm(np.zeros((3, 3))).tolist() == np.eye(3).tolist()
    assert expm(np.array([[2.0]]))[0, 0] == pytest.approx(np.exp(2.0), rel=1e-15)
    nilpotent = np.triu(np.random.default_rng(0).standard_normal((6, 6)), 1)
    assert _relative(expm(nilpotent), scipy.linalg.expm(nilpotent)) < 1e-14
    # a hold that overflows is not finite, for the callers' check
    with np.errstate(all="ignore"):
        assert not np.isfinite(expm(np.array([[800.0, 1.0], [0.0, 1.0]]))).all()
        assert not np.isfinite(expm(np.array([[1e300, 1.0], [0.0, 1.0]]))).all()
        assert not np.isfinite(expm(np.array([[np.nan, 0.0], [0.0, 1.0]]))).all()
