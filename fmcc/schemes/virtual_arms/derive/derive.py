"""Derive the virtual-arm system with CasADi: every virtual arm's forward
kinematics and Jacobian (eq. 1), ∂Q/∂θ (eqs. 25–27, the manipulability
gradient symbolic), each subsystem's torque τⁱ (eqs. 9–10), and for the
simulation M(θ), h(θ, θ̇) + g(θ) (eq. 4, from the Lagrangian) and H (eq. 11).

Every output is dense (``ca.densify``): CasADi stores only structural
non-zeros, and a virtual arm on joint k has structurally zero δⁱ entries for
the joints beyond it, which the generated C reads as a full vector.
The functions, their inputs and outputs, are listed once in
:data:`SUBSYSTEM_IO` / :func:`derive`; the C generator and the header read
sizes from the CasADi functions themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from fmcc.spec import expr
from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.schemes.virtual_arms.ir import joint_names

#: inputs and outputs of every subsystem function (one per virtual arm)
SUBSYSTEM_IO = (("theta", "dtheta", "xdes", "lambda"), ("tau", "delta", "x"))


@dataclass(frozen=True)
class DerivedVarm:
    system: VarmSystem
    #: one per virtual arm, ``tau_<name>``: (θ, θ̇, X^{i*}, λ) → (τⁱ, δⁱ, X^i)
    subsystems: tuple[ca.Function, ...]
    #: θ → Q(θ)
    potential: ca.Function
    #: t → X_v^* of every arm (2n)
    desired: ca.Function
    #: θ → M(θ)
    mass: ca.Function
    #: (θ, θ̇) → h(θ, θ̇) + g(θ)
    bias: ca.Function
    #: (θ, θ̇, λ, X_v^*) → H
    energy: ca.Function
    #: θ → concatenated J_v (2n × m), for the rank analysis
    jacobian: ca.Function


def point(system: VarmSystem, theta: ca.SX, link: int, distance: float) -> ca.SX:
    """Position of the point at ``distance`` along ``link`` (planar FK)."""
    x, y, phi = 0, 0, 0
    for j in range(link + 1):
        phi = phi + theta[j]
        reach = system.links[j].length if j < link else distance
        x, y = x + reach * ca.cos(phi), y + reach * ca.sin(phi)
    return ca.vertcat(x, y)


def potential_expression(system: VarmSystem, theta: ca.SX) -> ca.SX:
    """Q(θ) (eqs. 25–27 or the spec's expression)."""
    pot = system.potential
    if pot.kind == "none":
        return ca.SX(pot.epsilon)
    if pot.kind == "joint_displacement":
        d = ca.DM(pot.reference) - theta
        return 0.5 * ca.dot(d, d) + pot.epsilon
    if pot.kind == "manipulability":
        arm = system.arms[pot.arm]
        J = ca.jacobian(point(system, theta, arm.link, arm.distance), theta)
        return ca.sqrt(ca.det(J @ J.T)) + pot.epsilon
    env = {name: theta[k] for k, name in enumerate(joint_names(system.m))}
    return expr.to_casadi(pot.expression, env) + pot.epsilon


def _lagrangian_terms(system: VarmSystem, theta: ca.SX, dtheta: ca.SX):
    """M(θ), and h + g = d/dt(∂T/∂θ̇) − ∂T/∂θ at θ̈ = 0, plus ∂U/∂θ."""
    m = system.m
    M = ca.SX.zeros(m, m)
    U = 0
    for j, link in enumerate(system.links):
        c = point(system, theta, j, link.center_of_mass)
        Jc = ca.jacobian(c, theta)
        a = ca.DM([1.0] * (j + 1) + [0.0] * (m - j - 1))
        M = M + link.mass * (Jc.T @ Jc) + link.inertia * (a @ a.T)
        U = U + link.mass * system.gravity * c[1]
    kinetic = 0.5 * ca.dot(dtheta, M @ dtheta)
    # Ṁθ̇ − ∂T/∂θ: the Coriolis and centrifugal term h of eq. 4
    h = ca.jacobian(M @ dtheta, theta) @ dtheta - ca.gradient(kinetic, theta)
    g = ca.gradient(U, theta) if system.gravity else ca.SX.zeros(m)
    return M, h, g


def derive(system: VarmSystem) -> DerivedVarm:
    m, n = system.m, system.n
    theta, dtheta = ca.SX.sym("theta", m), ca.SX.sym("dtheta", m)
    lam, t = ca.SX.sym("lambda"), ca.SX.sym("t")
    M, h, g = _lagrangian_terms(system, theta, dtheta)
    Q = potential_expression(system, theta)
    dQ = ca.gradient(Q, theta)
    sigma = system.potential.sign
    subsystems, jacobians, points = [], [], []
    xdes_all = ca.SX.sym("xdes", 2 * n)
    for arm in system.arms:
        xdes = ca.SX.sym("xdes", 2)
        x = point(system, theta, arm.link, arm.distance)
        J = ca.jacobian(x, theta)
        delta = J.T @ (ca.DM(arm.W) * (xdes - x))
        tau = delta - sigma * lam * dQ - ca.DM(arm.B) * dtheta + arm.gravity_share * g
        subsystems.append(ca.Function(f"tau_{arm.name}", [theta, dtheta, xdes, lam],
                                      [ca.densify(tau), ca.densify(delta), ca.densify(x)], list(SUBSYSTEM_IO[0]), list(SUBSYSTEM_IO[1])))
        jacobians.append(J)
        points.append(x)
    E = 0
    for i, (arm, x) in enumerate(zip(system.arms, points)):
        e = xdes_all[2 * i:2 * i + 2] - x
        E = E + 0.5 * ca.dot(e, ca.DM(arm.W) * e)
    H = 0.5 * ca.dot(dtheta, M @ dtheta) + E + n * lam * (system.potential.ceiling + sigma * Q)
    env = {"t": t}
    desired = ca.vertcat(*[expr.to_casadi(node, env) if expr.names_in(node) else
                           ca.SX(float(expr.evaluate(node, {}, expr.casadi_ops(),
                                                     lambda v: float(v.value))))
                           for arm in system.arms for node in arm.desired])
    return DerivedVarm(
        system=system, subsystems=tuple(subsystems),
        potential=ca.Function("potential", [theta], [ca.densify(Q)], ["theta"], ["Q"]),
        desired=ca.Function("desired", [t], [ca.densify(desired)], ["t"], ["xdes"]),
        mass=ca.Function("mass", [theta], [ca.densify(M)], ["theta"], ["M"]),
        bias=ca.Function("bias", [theta, dtheta], [ca.densify(h + g)], ["theta", "dtheta"], ["bias"]),
        energy=ca.Function("energy", [theta, dtheta, lam, xdes_all], [ca.densify(H)],
                           ["theta", "dtheta", "lambda", "xdes"], ["H"]),
        jacobian=ca.Function("jacobian", [theta], [ca.vertcat(*jacobians)], ["theta"], ["J_v"]))
