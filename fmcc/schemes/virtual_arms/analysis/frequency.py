"""Frequency responses of the virtual-arm closed loop (issue 31: "frequency
responses of every mode, both schemes where they apply").

The distributed controller (eqs. 8–10) and the arm (eq. 4) linearised about
a rest point θ_e, θ̇ = 0 with the goals X* held:

    M(θ_e) δθ̈ = ∂τ/∂θ δθ + ∂τ/∂θ̇ δθ̇ + ∂τ/∂X* δX*  −  ∂(h + g)/∂θ δθ
    δX^i = J_i(θ_e) δθ

with τ = Σ τⁱ (eq. 8; each τⁱ = J_iᵀ Wⁱ (X^{i*} − X^i) − σλ ∂Q/∂θ − Bⁱ θ̇ +
gⁱ). The channels are the virtual arms' end-point coordinates (x and y of
each): G(jω) = C (jωI − A)⁻¹ B is every end point's response to every goal.
Its diagonal is a channel's tracking response T (X^i_x to X^{i*}_x); the
sensitivity is S = 1 − T (the goal's error); the off-diagonal ratios
|G_kl / G_kk| are how much one arm's goal moves another's end point against
its own (the modal interference of the function-mode scheme,
analysis/interference.py there).

Two choices, written in docs/virtual-arms.md:

* **λ is held** at its value at the rest point. Its law (eq. 19) is driven
  by |δ|, which is not differentiable at δ = 0, and it is slow by design
  (α): it shapes where the arm comes to rest, not how it answers a small
  goal's motion.
* **The rest point** is the closed loop's own: the last sample of the
  generated C's run (θ, s and the goals there). Its speed is given with the
  responses; a run that has not come to rest is linearised all the same,
  and the report says so.

The loop is continuous (the harness integrates it with RK4, no sampling), so
the responses are of s = jω.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fmcc.schemes.virtual_arms.derive.derive import DerivedVarm

#: the grid: this many points a decade, from a hundredth of the slowest
#: pole's frequency (but not below a hundredth of a cycle over the run's
#: duration: a redundant arm's null space, held by λ alone, can be far
#: slower than anything a run shows) to a hundred times the fastest's, and
#: at most the Nyquist frequency of the harness's integration step
POINTS_PER_DECADE = 60
#: how far either side of the poles' frequencies the grid reaches (decades)
MARGIN_DECADES = 2.0
#: below this joint speed (rad/s) the run's last sample is at rest (a tenth of
#: a milliradian a second: λ's law still creeps it on, by design)
REST_SPEED = 1e-4


@dataclass(frozen=True)
class VarmResponse:
    """The closed loop at a rest point, and its responses on a grid."""
    channels: tuple[str, ...]       # "ARM.x", "ARM.y" per virtual arm
    theta: np.ndarray               # the rest point's joint angles
    lam: float                      # λ there (held)
    speed: float                    # the largest joint speed there (rad/s)
    A: np.ndarray                   # (2m, 2m) the state (δθ, δθ̇)
    B: np.ndarray                   # (2m, 2n) from the goals δX*
    C: np.ndarray                   # (2n, 2m) to the end points δX
    omega: np.ndarray               # rad/s
    G: np.ndarray                   # (len(omega), 2n, 2n)

    @property
    def at_rest(self) -> bool:
        return self.speed < REST_SPEED

    def tracking(self, k: int) -> np.ndarray:
        """T of channel k: its end point's response to its own goal."""
        return self.G[:, k, k]

    def sensitivity(self, k: int) -> np.ndarray:
        """S = 1 − T of channel k: its goal's error's response to its goal."""
        return 1.0 - self.G[:, k, k]

    def ratios(self) -> np.ndarray:
        """|G_kl / G_kk| (len(omega), 2n, 2n), NaN on the diagonal and where
        a channel does not answer its own goal (G_kk = 0)."""
        diagonal = np.abs(np.einsum("wkk->wk", self.G))
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.abs(self.G) / diagonal[:, :, None]
        out[:, np.arange(len(self.channels)), np.arange(len(self.channels))] = np.nan
        out[~np.isfinite(out)] = np.nan
        return out

    def peak(self) -> tuple[float, float, int, int] | None:
        """The largest |G_kl/G_kk|, k ≠ l, over the grid: (ratio, Hz, k, l)."""
        ratios = self.ratios()
        if len(self.channels) < 2 or np.all(np.isnan(ratios)):
            return None
        w, k, l = np.unravel_index(np.nanargmax(ratios), ratios.shape)
        return float(ratios[w, k, l]), float(self.omega[w] / (2 * math.pi)), int(k), int(l)


def linearised(derived: DerivedVarm, theta: np.ndarray, lam: float, goals: np.ndarray):
    """(A, B, C) of the closed loop about (θ, θ̇ = 0) with the goals
    ``goals`` (2n) and λ held (the module docstring)."""
    system = derived.system
    m, n = system.m, system.n
    q, dq, xdes = ca.SX.sym("q", m), ca.SX.sym("dq", m), ca.SX.sym("xdes", 2 * n)
    tau = ca.SX.zeros(m)
    for i, subsystem in enumerate(derived.subsystems):
        tau += subsystem(q, dq, xdes[2 * i:2 * i + 2], lam)[0]
    ddq = ca.solve(derived.mass(q), tau - derived.bias(q, dq))
    state = ca.vertcat(q, dq)
    jacobians = ca.Function("closed_loop_jacobians", [q, dq, xdes],
                            [ca.jacobian(ddq, state), ca.jacobian(ddq, xdes)])
    d_state, d_goal = (np.array(v, dtype=float) for v in jacobians(theta, np.zeros(m), goals))
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:] = d_state
    B = np.vstack([np.zeros((m, 2 * n)), d_goal])
    C = np.hstack([np.array(derived.jacobian(theta), dtype=float), np.zeros((2 * n, m))])
    return A, B, C


def continuous_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """C (jωI − A)⁻¹ B at each ω (len(omega), outputs, inputs)."""
    stacked = 1j * omega[:, None, None] * np.eye(A.shape[0]) - A
    return C @ np.linalg.solve(stacked, np.broadcast_to(B.astype(complex), (len(omega),) + B.shape))


def grid(A: np.ndarray, step: float, duration: float) -> np.ndarray:
    """The frequencies (rad/s) the responses are drawn on: MARGIN_DECADES
    either side of the poles' (0.01 to 100 rad/s without any), from 0.01
    cycle over ``duration`` up to π/step (what the harness's RK4 step of
    ``step`` seconds can show)."""
    magnitudes = np.abs(np.linalg.eigvals(A))
    magnitudes = magnitudes[magnitudes > 1e-9]
    low, high = (magnitudes.min(), magnitudes.max()) if magnitudes.size else (1.0, 1.0)
    low = max(np.log10(low) - MARGIN_DECADES, np.log10(0.02 * math.pi / duration))
    high = min(np.log10(high) + MARGIN_DECADES, np.log10(math.pi / step))
    low = min(low, high - 1.0)
    return np.logspace(low, high, int(math.ceil((high - low) * POINTS_PER_DECADE)) + 1)


def rest_response(derived: DerivedVarm, trajectory) -> VarmResponse:
    """The responses about the run's last sample (a trajectory of
    engines/c.py's groups)."""
    from fmcc.schemes.virtual_arms.reference.step import lambda_of
    system = derived.system
    theta = trajectory.group("theta")[-1]
    lam, _ = lambda_of(system, float(trajectory.column("s")[-1]))
    goals = trajectory.group("desired")[-1]
    A, B, C = linearised(derived, theta, lam, goals)
    omega = grid(A, system.step, system.duration)
    channels = tuple(f"{arm.name}.{axis}" for arm in system.arms for axis in "xy")
    return VarmResponse(channels, theta, lam, float(np.max(np.abs(trajectory.group("dtheta")[-1]))),
                        A, B, C, omega, continuous_response(A, B, C, omega))
