"""Margins where an engineer reads them: at the plant input, the motors'
currents (issue 29; docs/stability.md, "Margins at the plant input").

The per-mode margins (stability.py) break the loop at the function
controller's output, with the DOB on the plant's side: a DOB loop can show
25 dB there and still go unstable with a rotor inertia 15 % below nominal,
because the DOB's own loop is not broken. Here the loop is broken where a
current enters the plant, with the DOB, the reaction-force observer and the
velocity filter inside the controller, on a role's whole loop linearised at
its rest point (closed_loop.py's LoopParts):

* the input sensitivity S(z), from a disturbance current d added at the
  plant input to the total current the plant receives: with the plant
  x⁺ = A_d x + B_d (I + d) and the controller I = G_x x + G_s s,
  s⁺ = H_q q + H_s s, it is S = [G_x G_s](zI − A)⁻¹[B_d; 0] + I;
* **per motor, loop at a time**: Sᵢᵢ is the sensitivity of motor i's loop
  broken at its current with the other motors' loops closed, so
  Lᵢ = 1/Sᵢᵢ − 1. Its peak Ms, the complementary peak Mt = max |1 − Sᵢᵢ|, the
  phase margin at Lᵢ's gain crossovers and the delay margin (the phase
  margin over its crossover frequency, in seconds and samples);
* **all motors at once**: σ̄(S), whose peak bounds the simultaneous
  perturbation the loop tolerates at every input (the disk margin α =
  1/σ̄max: any gains in [1/(1+α), 1/(1−α)] with phases within
  ±2 asin(α/2) at every motor together; Seiler, Packard and Gahinet, "An
  introduction to disk margins", IEEE Control Systems 40(5), 2020).

The frequency grid runs from ``LOWEST_HZ`` to just below Nyquist: the free
positions of modes no law holds (velocity functions) are poles at z = 1,
where S is not defined.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmcc.schemes.function_modes.analysis.closed_loop import LoopParts, hold, sampled_loop
from fmcc.schemes.function_modes.analysis.frequency import frequency_response
from fmcc.schemes.function_modes.analysis.stability import gain_crossings

#: the grid: log-spaced from this frequency (Hz) to just below Nyquist
LOWEST_HZ = 0.05
POINTS = 200


@dataclass(frozen=True)
class MotorMargins:
    """One motor's loop broken at its current, the others closed."""
    motor: str
    sensitivity_peak: float          # Ms
    sensitivity_peak_hz: float
    complementary_peak: float        # Mt
    phase_margin_deg: float | None   # None: |L| never crosses 1
    crossover_hz: float | None
    delay_margin_s: float | None


@dataclass(frozen=True)
class InputMargins:
    """A role's margins at the motor currents (see the module docstring)."""
    role: int
    sample_time: float
    motors: tuple[MotorMargins, ...]
    #: σ̄ of the input sensitivity, its peak and where
    singular_peak: float
    singular_peak_hz: float

    @property
    def worst(self) -> MotorMargins:
        """The first motor, in the spec's order, with the largest sensitivity
        peak to 6 digits: symmetric motors tie, and the last bits of a tie
        vary with the BLAS."""
        top = max(m.sensitivity_peak for m in self.motors)
        return next(m for m in self.motors if m.sensitivity_peak >= top * (1 - 1e-6))

    @property
    def disk_margin(self) -> float:
        """α = 1/σ̄max(S): the simultaneous disk margin at every motor input."""
        return 1.0 / self.singular_peak

    def as_json(self, ir) -> dict:
        def short(v):
            return None if v is None or not math.isfinite(v) else float(f"{v:.4g}")
        alpha = self.disk_margin
        return {"role": ir.roles[self.role].name,
                "sensitivity_peak": short(self.worst.sensitivity_peak),
                "sensitivity_peak_motor": self.worst.motor,
                "singular_sensitivity_peak": short(self.singular_peak),
                "singular_sensitivity_peak_hz": short(self.singular_peak_hz),
                "disk_margin": short(alpha),
                "disk_gain_range": [short(1 / (1 + alpha)), short(1 / (1 - alpha)) if alpha < 1 else None],
                "disk_phase_margin_deg": short(math.degrees(2 * math.asin(min(alpha, 2.0) / 2))),
                "motors": [{"motor": m.motor, "sensitivity_peak": short(m.sensitivity_peak),
                            "sensitivity_peak_hz": short(m.sensitivity_peak_hz),
                            "complementary_peak": short(m.complementary_peak),
                            "phase_margin_deg": short(m.phase_margin_deg),
                            "crossover_hz": short(m.crossover_hz),
                            "delay_margin_s": short(m.delay_margin_s),
                            "delay_margin_samples": short(None if m.delay_margin_s is None
                                                          else m.delay_margin_s / self.sample_time)}
                           for m in self.motors]}


def input_sensitivity(parts: LoopParts, omega: np.ndarray) -> np.ndarray:
    """S(e^{jωT}) at each ω (rad/s): an array (len(omega), M, M)."""
    T, M = parts.T, parts.G_q.shape[0]
    A_c, B_c = parts.continuous()
    _, B_d = hold(A_c, B_c, T, parts.what)
    A = sampled_loop(parts, A_c, B_c)
    n, size = A_c.shape[0], A.shape[0]
    C_q = np.zeros((M, n))
    C_q[:, :M] = np.eye(M)
    C = np.hstack([parts.G_q @ C_q, parts.G_s])
    B = np.vstack([B_d, np.zeros((size - n, M))])
    return frequency_response(A, B, C, np.eye(M), T, omega)


def _phase_margin(L: np.ndarray, omega: np.ndarray) -> tuple[float | None, float | None, float | None]:
    """(the smallest phase margin over L's gain crossovers, deg; the
    crossover frequency of the smallest delay margin, Hz; that delay
    margin, s) from L on the grid; (None, None, None) without a crossover.
    A delay turns L clockwise, so a crossover's delay margin is its phase
    margin taken in [0°, 360°): one of −87.8° (L at +92.2°, a phase lead)
    needs 272.2° of lag to reach −1, not none."""
    found = gain_crossings(L, omega)
    if not found:
        return None, None, None
    delay, w = min((margin % 360.0 * math.pi / 180.0 / w, w) for margin, w in found)
    return float(min(margin for margin, _ in found)), float(w / (2 * math.pi)), float(delay)


def input_margins(parts: LoopParts, role: int, motors: tuple[str, ...]) -> InputMargins:
    """The margins at the motor currents of one role's loop (module docstring)."""
    T = parts.T
    omega = np.logspace(math.log10(2 * math.pi * LOWEST_HZ), math.log10(math.pi / T * 0.999), POINTS)
    S = input_sensitivity(parts, omega)
    hz = omega / (2 * math.pi)
    found = []
    for i, name in enumerate(motors):
        S_ii = S[:, i, i]
        peak = int(np.argmax(np.abs(S_ii)))
        with np.errstate(divide="ignore", invalid="ignore"):
            L = 1.0 / S_ii - 1.0
        pm, crossover, delay = _phase_margin(L, omega) if np.all(np.isfinite(L)) else (None, None, None)
        found.append(MotorMargins(name, float(abs(S_ii[peak])), float(hz[peak]),
                                  float(np.max(np.abs(1.0 - S_ii))), pm, crossover, delay))
    singular = np.linalg.svd(S, compute_uv=False)[:, 0]
    top = int(np.argmax(singular))
    return InputMargins(role, T, tuple(found), float(singular[top]), float(hz[top]))
