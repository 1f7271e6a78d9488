"""NumPy reference of the virtual-arm controller and the arm it drives.

Independent of the CasADi derivation that feeds the generated C: the
kinematics are written out for the planar arm (Jacobian columns and their
derivatives in closed form), the Coriolis term comes from the Christoffel
symbols of M(θ), and an expression potential is differentiated with dual
numbers (:mod:`fmcc.dual`). The generated C is compared with this
module (tests/virtual_arms/test_virtual_arms.py).

Planar geometry: φ_j = θ_1 + … + θ_j is link j's absolute angle, o_j its
proximal joint, and a point at distance d along link j is p = o_j + d·e(φ_j).
Joint i rotates every point distal to it, so ∂p/∂θ_i = R (p − o_i) for i ≤ j
(R the 90° rotation) and, differentiating once more,
∂²p/∂θ_i∂θ_k = −(p − o_max(i,k)).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from fmcc.dual import value_and_jacobian
from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.schemes.virtual_arms.ir import joint_names

_R = np.array([[0.0, -1.0], [1.0, 0.0]])


@dataclass(frozen=True)
class Pose:
    """Absolute link angles φ and proximal joint positions o (m × 2)."""
    phi: np.ndarray
    joints: np.ndarray


def pose(system: VarmSystem, theta: np.ndarray) -> Pose:
    phi = np.cumsum(theta)
    lengths = np.array([l.length for l in system.links])
    steps = lengths[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    joints = np.vstack([np.zeros(2), np.cumsum(steps, axis=0)[:-1]])
    return Pose(phi, joints)


def point(p: Pose, link: int, distance: float) -> np.ndarray:
    """Position of the point at ``distance`` along ``link`` (eq. 1)."""
    return p.joints[link] + distance * np.array([np.cos(p.phi[link]), np.sin(p.phi[link])])


def jacobian(p: Pose, link: int, distance: float) -> tuple[np.ndarray, np.ndarray]:
    """The point's position and its Jacobian J = ∂X/∂θ (2 × m)."""
    x = point(p, link, distance)
    J = np.zeros((2, len(p.phi)))
    J[:, :link + 1] = _R @ (x - p.joints[:link + 1]).T
    return x, J


def jacobian_derivatives(p: Pose, link: int, distance: float) -> np.ndarray:
    """∂J/∂θ_k for every k (m × 2 × m): −(p − o_max(i,k)) for i, k ≤ link."""
    x = point(p, link, distance)
    m = len(p.phi)
    first = np.arange(link + 1)
    later = np.maximum.outer(first, first)  # later[k, i] = max(i, k)
    dJ = np.zeros((m, 2, m))
    dJ[:link + 1, :, :link + 1] = -(x - p.joints[later]).transpose(0, 2, 1)
    return dJ


def dynamics_terms(system: VarmSystem, theta: np.ndarray, dtheta: np.ndarray):
    """M(θ), h(θ, θ̇) and g(θ) of eq. 4."""
    p = pose(system, theta)
    m = system.m
    M = np.zeros((m, m))
    dM = np.zeros((m, m, m))  # dM[k] = ∂M/∂θ_k
    for j, link in enumerate(system.links):
        _, Jc = jacobian(p, j, link.center_of_mass)
        dJc = jacobian_derivatives(p, j, link.center_of_mass)
        a = np.zeros(m)
        a[:j + 1] = 1.0
        M += link.mass * Jc.T @ Jc + link.inertia * np.outer(a, a)
        JtdJ = np.einsum("ai,kaj->kij", Jc, dJc)
        dM += link.mass * (JtdJ + JtdJ.transpose(0, 2, 1))
    # h_i = Σ_jk (∂M_ij/∂θ_k − ½ ∂M_jk/∂θ_i) θ̇_j θ̇_k
    Mdot = np.tensordot(dtheta, dM, axes=1)
    h = Mdot @ dtheta - 0.5 * np.einsum("j,ijk,k->i", dtheta, dM, dtheta)
    return M, h, gravity(system, p)


def gravity(system: VarmSystem, p: Pose) -> np.ndarray:
    """g(θ) = ∂U/∂θ, U = Σ m_j g y_j (gravity along −y)."""
    g = np.zeros(system.m)
    if system.gravity:
        for j, link in enumerate(system.links):
            g += link.mass * system.gravity * jacobian(p, j, link.center_of_mass)[1][1]
    return g


def manipulability(system: VarmSystem, theta: np.ndarray, arm: int) -> tuple[float, np.ndarray]:
    """√det(J Jᵀ) of virtual arm ``arm`` (first term of eq. 27) and its
    gradient ½ w tr((J Jᵀ)⁻¹ ∂(J Jᵀ)/∂θ_k)."""
    a = system.arms[arm]
    p = pose(system, theta)
    _, J = jacobian(p, a.link, a.distance)
    dJ = jacobian_derivatives(p, a.link, a.distance)
    A = J @ J.T
    w = float(np.sqrt(max(np.linalg.det(A), 0.0)))
    A_inv = np.linalg.inv(A)
    grad = np.array([0.5 * w * np.trace(A_inv @ (dJ[k] @ J.T + J @ dJ[k].T)) for k in range(system.m)])
    return w, grad


def potential(system: VarmSystem, theta: np.ndarray) -> tuple[float, np.ndarray]:
    """Q(θ) and ∂Q/∂θ (eqs. 25–27, or the spec's expression)."""
    pot = system.potential
    if pot.kind == "none":
        return pot.epsilon, np.zeros(system.m)
    if pot.kind == "joint_displacement":
        d = theta - np.array(pot.reference)
        return 0.5 * float(d @ d) + pot.epsilon, d
    if pot.kind == "manipulability":
        w, grad = manipulability(system, theta, pot.arm)
        return w + pot.epsilon, grad
    value, jac = value_and_jacobian([pot.expression], joint_names(system.m), theta)
    return float(value[0]) + pot.epsilon, jac[0]


def desired(system: VarmSystem, t: float) -> np.ndarray:
    """X_v^* at time t, one row per virtual arm (n × 2)."""
    if system.desired_constant:
        return _constant_desired(system).copy()
    return _desired_at(system, t)


@functools.lru_cache(maxsize=64)
def _constant_desired(system: VarmSystem) -> np.ndarray:
    return _desired_at(system, 0.0)


def _desired_at(system: VarmSystem, t: float) -> np.ndarray:
    nodes = [node for arm in system.arms for node in arm.desired]
    values, _ = value_and_jacobian(nodes, ["t"], [t])
    return values.reshape(system.n, 2)


def lambda_of(system: VarmSystem, s: float) -> tuple[float, float]:
    """λ = g(s) = g_max / (1 + e^(−s)) (eq. 18) and g′(s) = λ(1 − λ/g_max)."""
    lam = system.g_max / (1.0 + np.exp(-s))
    return float(lam), float(lam * (1.0 - lam / system.g_max))


@dataclass(frozen=True)
class ControlOutput:
    """τ (eq. 8), every τⁱ (eq. 9) and δⁱ (eq. 10), ṡ (eq. 19), Q, λ."""
    tau: np.ndarray
    tau_i: np.ndarray
    delta_i: np.ndarray
    sdot: float
    Q: float
    lam: float


def control(system: VarmSystem, theta, dtheta, s: float, xdes: np.ndarray) -> ControlOutput:
    """The distributed control law: each subsystem's τⁱ, their sum, and ṡ."""
    p = pose(system, theta)
    Q, dQ = potential(system, theta)
    lam, gprime = lambda_of(system, s)
    sigma = system.potential.sign
    g = gravity(system, p)
    tau_i, delta_i = [], []
    for arm, target in zip(system.arms, xdes):
        x, J = jacobian(p, arm.link, arm.distance)
        delta = J.T @ (np.array(arm.W) * (target - x))
        delta_i.append(delta)
        tau_i.append(delta - sigma * lam * dQ - np.array(arm.B) * dtheta + arm.gravity_share * g)
    delta_norm = float(np.linalg.norm(np.sum(delta_i, axis=0)))
    alpha = system.alpha * gprime if system.alpha_scaled_by_gprime else system.alpha
    sdot = -alpha * delta_norm / (Q * gprime)  # eq. 19 as printed, also when Q is maximised
    tau_i = np.array(tau_i)
    return ControlOutput(tau_i.sum(axis=0), tau_i, np.array(delta_i), sdot, Q, lam)


def energy(system: VarmSystem, theta, dtheta, s: float, xdes: np.ndarray) -> float:
    """H = V + E + n λ (Q̄ + σ Q) (eqs. 11–13; σ = −1 and Q̄ ≥ Q when Q is
    maximised, σ = 1 and Q̄ = 0 when minimised)."""
    M, _, _ = dynamics_terms(system, theta, dtheta)
    p = pose(system, theta)
    E = 0.0
    for arm, target in zip(system.arms, xdes):
        e = target - point(p, arm.link, arm.distance)
        E += 0.5 * float(e @ (np.array(arm.W) * e))
    Q, _ = potential(system, theta)
    lam, _ = lambda_of(system, s)
    pot = system.potential
    return 0.5 * float(dtheta @ M @ dtheta) + E + system.n * lam * (pot.ceiling + pot.sign * Q)


def derivative(system: VarmSystem, t: float, state: np.ndarray) -> np.ndarray:
    """d/dt of (θ, θ̇, s) in closed loop: M θ̈ = τ − h − g (eq. 4), ṡ (eq. 19)."""
    m = system.m
    theta, dtheta, s = state[:m], state[m:2 * m], state[2 * m]
    out = control(system, theta, dtheta, s, desired(system, t))
    M, h, g = dynamics_terms(system, theta, dtheta)
    ddtheta = np.linalg.solve(M, out.tau - h - g)
    return np.concatenate([dtheta, ddtheta, [out.sdot]])
