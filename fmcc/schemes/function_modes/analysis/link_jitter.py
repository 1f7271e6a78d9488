"""A sufficient stability test for a link whose delay varies (docs/bilateral.md,
"Delay").

With ``delay_jitter`` each message takes d to d + J samples each way, and a
side uses the newest that has arrived, so the message it reads at sample k is
a(k) samples old, d ≤ a(k) ≤ d + J, in any sequence. The loop at each constant
delay in that range being stable is necessary, not sufficient: switching
between stable delays can make it grow. This is the sufficient test, the
small-gain argument of Kao and Lincoln (Automatica 40, 2004, for a delay that
varies in continuous time) in discrete time:

- The received message is the one of the shortest delay plus an error,
  v(k − a(k)) = v(k − d) + y(k), where v is what a side sends. The error is
  a sum of at most J of the sent signal's differences w(k) = v(k) − v(k − 1):
  y(k) = −Σ_{i=d}^{a(k)−1} w(k − i), so |y(k)| ≤ Σ_{i=d}^{d+J−1} |w(k − i)| and,
  by Minkowski's inequality, ‖y‖₂ ≤ J ‖w‖₂ for every sequence a(k).
- The rest of the loop is linear and time-invariant: the loop at the shortest
  delay d, from y (added where a side reads the other's message) to w,
  (1 − z⁻¹) H(z).
- By the small-gain theorem the loop is stable for every sequence of delays
  in [d, d + J] when the loop at d is and J ‖(1 − z⁻¹) H‖∞ < 1. A side's
  message ages as one, so a constant invertible matrix on each side's
  signals commutes with the delay and may be chosen freely: the figure is
  the least found over such scalings, and any scaling's is a valid bound.
- The norm is the peak over a grid: log-spaced from 1e-6 of the Nyquist
  frequency to it, with every pole's frequency added (a lightly damped
  resonance is not missed between points) and refined around the peak.

The test is sufficient only: a gain ≥ 1 proves nothing, and is reported, not
refused (the check still refuses a loop unstable at the longest delay).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from fmcc.schemes.function_modes.analysis.closed_loop import (NEUTRAL_RATE, Linearisation, LoopParts, RoleLoop,
                                                              growth_rates, hold, linked, loop_parts, sampled_loop)
from fmcc.schemes.function_modes.analysis.frequency import modal_frequency_response

#: frequencies of the grid, log-spaced from 1e-6 of the Nyquist frequency to it
POINTS = 1500
#: frequencies the peak is refined on, between its grid neighbours
REFINED = 400
#: at most this many rounds of choosing the scalings on the frequencies
#: where the bound is largest, adding the grid's worst each round
ROUNDS = 30
#: a link sending more signals than give this many scalings' entries is
#: judged at the Perron scaling alone (Nelder–Mead's simplex would be too slow)
MOST_PARAMETERS = 60
#: at most this many restarts of Nelder–Mead a round
RESTARTS = 10
#: a round's scalings stand when the whole grid's peak is within this of the chosen frequencies'
AGREES = 1.01
#: the largest |log| of a scaling's diagonal entry, so that D and D⁻¹ stay
#: far from overflow and underflow (a Perron entry at its floor, 1e-300,
#: would start a log-scale near -345)
LOG_SCALE = 25.0


def jitter_tested(linear: Linearisation, loops: tuple[RoleLoop, ...]) -> tuple[RoleLoop, ...]:
    """``loops`` (closed_loop.closed_loops), each stable one of a spec whose
    link's delay varies with its :func:`jitter_gain`."""
    link = linear.ir.communication
    if link is None or not link.jitter:
        return loops
    return tuple(dataclasses.replace(loop, jitter_tested=True, jitter_gain=jitter_gain(
        loop_parts(linear, loop.point).unlinked, link.samples, link.jitter, link.sites))
                 if loop.point.usable and loop.stable else loop for loop in loops)


def jitter_gain(unlinked: LoopParts, samples: int, jitter: int, sites: tuple[int, ...]) -> float | None:
    """J ‖D (1 − z⁻¹) H D⁻¹‖∞ (the module docstring) of the loop ``unlinked``
    split across a link of ``samples`` each way whose messages may take
    ``jitter`` samples longer, at the best scaling D found; 0 without
    jitter; None where the loop at the shortest delay is not decaying
    (nothing is proven)."""
    if jitter == 0:
        return 0.0
    parts = linked(unlinked, samples, sites)
    A = sampled_loop(parts)
    eigenvalues = np.linalg.eigvals(A)
    if float(np.max(growth_rates(eigenvalues, parts.T))) > -NEUTRAL_RATE:
        return None
    B, C = channels(parts, samples)
    T, nyquist = parts.T, math.pi / parts.T
    poles = np.abs(np.angle(eigenvalues)) / T
    omega = np.unique(np.concatenate([np.geomspace(1e-6 * nyquist, nyquist, POINTS),
                                      poles[(poles > 1e-6 * nyquist) & (poles <= nyquist)]]))

    def response(w):      # (1 − z⁻¹) H(z) on the grid w
        H = modal_frequency_response(A, B, C, np.zeros((C.shape[0], B.shape[1])), T, w)
        return H * (1 - np.exp(-1j * w * T))[:, None, None]
    H = response(omega)
    M = unlinked.G_q.shape[0]
    side = np.array(sites)[np.array(parts.sent) % M]
    scaling = _Scaling([np.flatnonzero(side == k) for k in (0, 1)], H.shape[1])
    p = scaling.chosen(H)
    # the peak refined between the grid's neighbours of the largest point
    k = int(np.argmax(scaling.worst(p, H)))
    near = np.linspace(omega[max(k - 1, 0)], omega[min(k + 1, len(omega) - 1)], REFINED)
    return jitter * max(scaling.peak(p, H), scaling.peak(p, response(near)))


def channels(parts: LoopParts, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """(B, C) of the loop ``parts`` (sampled_loop's state: P, Ṗ, the
    filters with the link's copies): B adds y to the copy of the other side's
    message the controller reads (the d-th), C gives what the sides send
    now, v(k): the sent filters and motor angles."""
    f = 3 * parts.G_q.shape[0]
    sent = np.array(parts.sent)
    width = len(sent)
    copy = slice(f + (samples - 1) * width, f + samples * width)
    A_c, B_c = parts.continuous()
    n = A_c.shape[0]
    Bd = hold(A_c, B_c, parts.T, parts.what)[1]
    B = np.vstack([Bd @ parts.G_s[:, copy], parts.H_s[:, copy]])
    C = np.zeros((width, n + parts.H_s.shape[0]))
    for row, column in enumerate(sent):
        C[row, n + column if column < f else column - f] = 1.0    # a filter, or a motor's angle (P's first M)
    return B, C


def _perron(P: np.ndarray) -> np.ndarray:
    """The Perron vector of a positive matrix (its largest eigenvalue's)."""
    values, vectors = np.linalg.eig(P)
    return np.maximum(np.abs(vectors[:, np.argmax(values.real)].real), 1e-300)


class _Scaling:
    """The scalings D: per side, any invertible matrix on that side's signals
    (a side's message ages as one, so D commutes with the delay's error),
    parametrised as diag(e^d)(I + L) with L strictly lower-triangular: each
    off-diagonal entry relative to its row's diagonal, so that a search
    step means the same whatever the row's scale."""

    def __init__(self, sides: list[np.ndarray], width: int):
        self.width = width
        self.sides = [s for s in sides if len(s)]
        # each parameter's entry of D (flat), whether it is a log-diagonal,
        # and the parameter of its row's diagonal
        positions, diagonal, row_of = [], [], []
        for ix in self.sides:
            first = len(positions)
            rows, cols = np.tril_indices(len(ix))
            diagonal_at = {r: first + k for k, (r, c) in enumerate(zip(rows, cols)) if r == c}
            for r, c in zip(rows, cols):
                positions.append(ix[r] * width + ix[c])
                diagonal.append(r == c)
                row_of.append(diagonal_at[r])
        self.positions, self.diagonal, self.row_of = np.array(positions), np.array(diagonal), np.array(row_of)

    def matrix(self, p: np.ndarray) -> np.ndarray:
        D = np.zeros(self.width * self.width)
        p = np.asarray(p, dtype=float)
        # each entry times its row's scale: the diagonal's e^d, and L's off it
        row_scale = np.exp(np.clip(p[self.row_of], -LOG_SCALE, LOG_SCALE))
        D[self.positions] = np.where(self.diagonal, 1.0, p) * row_scale
        return D.reshape(self.width, self.width)

    def peak(self, p: np.ndarray, H: np.ndarray) -> float:
        """max over the grid of σ̄(D H D⁻¹)."""
        return float(np.max(self.worst(p, H)))

    def chosen(self, H: np.ndarray) -> np.ndarray:
        """The scalings: the best on the whole grid of two searches, one from
        the Perron scaling of the grid's largest magnitudes (diagonal, exact
        for a nonnegative matrix), one from no scaling (D = I). Each refines
        its start by Nelder–Mead on the frequencies where the bound is
        largest, the grid's worst added each round until the whole grid's
        peak is theirs. Any scaling's figure is a bound: two starts make the
        least found less dependent on where one search stalls (from the
        Perron start alone, bilateral_1d's 0.4 ms link with 0.2 ms of jitter
        gave 0.24 or 6.2, depending on the loop matrix's last bits)."""
        P = np.max(np.abs(H), axis=0)
        P = P + 1e-12 * max(float(P.max()), 1e-300)     # irreducible: the Perron vectors positive
        right, left = (_perron(m) for m in (P, P.T))
        log_d = np.clip(0.5 * np.log(left / right), -LOG_SCALE, LOG_SCALE)
        starts = [np.concatenate([np.diag(log_d[ix])[np.tril_indices(len(ix))] for ix in self.sides])]
        if len(starts[0]) > MOST_PARAMETERS:
            return starts[0]
        starts.append(np.zeros_like(starts[0]))
        found = [self._refined(p, H) for p in starts]
        return min(found, key=lambda pair: pair[1])[0]

    def _refined(self, p: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, float]:
        """The best on the whole grid of the rounds of Nelder–Mead from
        ``p``, with its peak there."""
        best, best_peak = p, self.peak(p, H)
        active = list(np.argsort(self.worst(p, H))[-4:])
        for _ in range(ROUNDS):
            grid = H[sorted(set(active))]
            p = self._descended(p, grid)
            worst = self.worst(p, H)
            if worst.max() < best_peak:
                best, best_peak = p, float(worst.max())
            if worst.max() <= AGREES * self.peak(p, grid):
                break
            active.append(int(np.argmax(worst)))
        return best, best_peak

    def _descended(self, p: np.ndarray, grid: np.ndarray) -> np.ndarray:
        """Nelder–Mead on the peak over ``grid``, restarted from where it
        stops (a fresh simplex of unit steps: the scalings span decades)
        while a restart lowers it by more than 1 %."""
        import scipy.optimize      # 0.3 s to import, for a jittered link only
        value = self.peak(p, grid)
        for _ in range(RESTARTS):
            simplex = p + np.vstack([np.zeros(len(p)), np.eye(len(p))])
            found = scipy.optimize.minimize(lambda x: math.log(self.peak(x, grid)), p, method="Nelder-Mead",
                                            options={"maxiter": 200 * len(p), "xatol": 1e-3, "fatol": 1e-3,
                                                     "initial_simplex": simplex})
            lower = self.peak(found.x, grid)
            improved = lower < value / AGREES
            if lower < value:
                p, value = found.x, lower
            if not improved:
                break
        return p

    def worst(self, p: np.ndarray, H: np.ndarray) -> np.ndarray:
        """σ̄(D H D⁻¹) at each frequency of the grid."""
        D = self.matrix(p)
        return np.linalg.svd(D[None] @ H @ np.linalg.inv(D)[None], compute_uv=False)[:, 0]
