"""Frequency responses and damping ratios of discrete-time state-space
systems, in NumPy (issue 30: "commands that answer").

python-control computed these before; its import alone took seconds, and its
Horner evaluation solves one linear system per frequency in a Python loop,
which made it most of ``fmcc check``'s time on grasp18 (32 s of 86 s under a
profiler). Here the grid's frequencies are stacked systems for batched
``numpy.linalg.solve`` calls (one per chunk of at most ``STACK_BYTES``). python-control stays the oracle in
tests/function_modes/test_frequency.py.
"""

from __future__ import annotations

import numpy as np


#: the stacked systems solved at once are at most this many bytes (a
#: 300-state loop's 600 frequencies would take 860 MB in one stack)
STACK_BYTES = 32 << 20


def frequency_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                       T: float, omega: np.ndarray) -> np.ndarray:
    """H(e^{jωT}) = C (e^{jωT} I − A)⁻¹ B + D at each ω of ``omega`` (rad/s)
    for the system x⁺ = A x + B u, y = C x + D u sampled at ``T``: an array
    (len(omega), outputs, inputs). Where e^{jωT} is a pole of the system,
    that frequency's response is infinite (as python-control gives it)."""
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    n = A.shape[0]
    z = np.exp(1j * np.asarray(omega, dtype=float) * T)
    chunk = max(1, STACK_BYTES // (16 * n * n + 1))
    return np.concatenate([_response(A, B, C, D, z[k:k + chunk]) for k in range(0, len(z), chunk)]
                          or [np.zeros((0,) + D.shape, dtype=complex)])


#: the eigenvector matrix's condition number up to which
#: :func:`modal_frequency_response` trusts the eigendecomposition
MODAL_CONDITION = 1e6


def modal_frequency_response(A, B, C, D, T: float, omega: np.ndarray) -> np.ndarray:
    """:func:`frequency_response` through the eigendecomposition A = V Λ V⁻¹:
    H = (C V) diag(1/(z − λ)) (V⁻¹ B) + D, one decomposition for the whole
    grid instead of a solve a frequency (a 100-state loop with 18 inputs:
    0.02 s against 0.2 s). Where V is ill-conditioned (a defective or nearly
    defective A: repeated poles of neutral modes), it is
    :func:`frequency_response`."""
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    poles, V = np.linalg.eig(A)
    if not np.isfinite(poles).all() or np.linalg.cond(V) > MODAL_CONDITION:
        return frequency_response(A, B, C, D, T, omega)
    left, right = C @ V, np.linalg.solve(V, B)
    z = np.exp(1j * np.asarray(omega, dtype=float) * T)
    with np.errstate(divide="ignore", invalid="ignore"):
        gains = 1.0 / (z[:, None] - poles[None, :])
    return np.einsum("ik,wk,kj->wij", left, gains, right) + D


def _response(A, B, C, D, z: np.ndarray) -> np.ndarray:
    n = A.shape[0]
    stacked = z[:, None, None] * np.eye(n) - A
    rhs = np.broadcast_to(B.astype(complex), (len(z),) + B.shape)
    try:
        return C @ np.linalg.solve(stacked, rhs) + D
    except np.linalg.LinAlgError:       # a pole on the grid: that frequency alone is infinite
        out = np.empty((len(z),) + D.shape, dtype=complex)
        for k in range(len(z)):
            try:
                out[k] = C @ np.linalg.solve(stacked[k], rhs[k]) + D
            except np.linalg.LinAlgError:
                out[k] = np.inf
        return out


def siso_response(A, B, C, D, T: float, omega: np.ndarray) -> np.ndarray:
    """:func:`frequency_response` of a one-input one-output system, flat."""
    return frequency_response(A, B, C, D, T, omega)[:, 0, 0]


def damping_ratios(poles: np.ndarray, T: float) -> np.ndarray:
    """The damping ratio ζ = −Re(s)/|s| of each discrete pole z, with
    s = ln(z)/T its continuous equivalent (as python-control's ``damp``);
    a pole at z = 0 gives NaN."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(np.asarray(poles, dtype=complex)) / T
        return -s.real / np.abs(s)
