"""Frequency responses and damping ratios of discrete-time state-space
systems, in NumPy (issue 30: "commands that answer").

python-control computed these before; its import alone took seconds, and its
Horner evaluation solves one linear system per frequency in a Python loop,
which made it most of ``fmcc check``'s time on grasp18 (32 s of 86 s under a
profiler). Here every frequency of the grid is one stacked system for a
single batched ``numpy.linalg.solve``. python-control stays the oracle in
tests/function_modes/test_frequency.py.
"""

from __future__ import annotations

import numpy as np


def frequency_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                       T: float, omega: np.ndarray) -> np.ndarray:
    """H(e^{jωT}) = C (e^{jωT} I − A)⁻¹ B + D at each ω of ``omega`` (rad/s)
    for the system x⁺ = A x + B u, y = C x + D u sampled at ``T``: an array
    (len(omega), outputs, inputs)."""
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    n = A.shape[0]
    z = np.exp(1j * np.asarray(omega, dtype=float) * T)
    stacked = z[:, None, None] * np.eye(n) - A
    X = np.linalg.solve(stacked, np.broadcast_to(B.astype(complex), (len(z),) + B.shape))
    return C @ X + D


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
