"""The simulated plant of a spec's ``simulation`` section, as CasADi functions.

Plant coordinates P: the M real motor angles, then x, y, z of each free body.
Motors and the links they move (point masses on the arms, rigid bodies for
URDF links) form a Lagrangian system::

    M(q) q̈ + h(q, q̇) + g(q) = K_t I + τ_env − b q̇ − c tanh(q̇/ε)
    M(q) = diag(J) + Σ_links m J_vᵀ J_v (+ J_ωᵀ I J_ω for a URDF link's tensor)
    h    = Σ_links m J_vᵀ J̇_v q̇ (+ J_ωᵀ (I J̇_ω q̇ + ω × I ω)),  g = ∂V/∂q,  V = Σ m g z_link

where J are the true rotor inertias, so the twin drives' differential couples
the motors through the links. τ_env collects springs and forces on arm
coordinates (by virtual work, aTrᵀ f_a) and contact springs on arm points
(J_pointᵀ F). Free bodies obey m b̈ = F_contacts + F_ext − m g e_z and, when
they have an inertia, I ω̇ = Σ r × F with the rotation vector's rate taken as
ω (small rotations, no gyroscopic term: enough for an object tilted by tens
of degrees).
M(q) is solved block by block (the blocks are the groups of motors that share
links, one per arm), so no dense symbolic inverse is built.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from fmcc.schemes.function_modes.constants import theta_size
from fmcc.schemes.function_modes.contacts import contact_names, surface_bodies, surface_pairs
from fmcc.schemes.function_modes.ir import SystemIR
from fmcc.spec import expr


def _blocks(sparsity: ca.Sparsity, n: int) -> list[list[int]]:
    """Connected groups of coordinates of a symmetric sparsity pattern."""
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    for i, j in zip(*sparsity.get_triplet()):
        parent[find(i)] = find(j)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    return sorted(groups.values())


def _rotation(r: ca.SX) -> ca.SX:
    """Rotation matrix of a rotation vector (Rodrigues), smooth at r = 0."""
    angle2 = ca.dot(r, r)
    angle = ca.sqrt(angle2 + 1e-30)
    K = ca.skew(r)
    a = ca.if_else(angle2 > 1e-12, ca.sin(angle) / angle, 1 - angle2 / 6)
    b = ca.if_else(angle2 > 1e-12, (1 - ca.cos(angle)) / angle2, 0.5 - angle2 / 24)
    return ca.SX.eye(3) + a * K + b * ca.mtimes(K, K)


def _vector(nodes, env) -> ca.SX:
    memo: dict = {}   # a URDF arm's FK shares subtrees (fmcc.robots.kinematics)
    return ca.vertcat(*[expr.to_casadi(node, env, memo) for node in nodes])


def arm_coordinates(ir: SystemIR, q: ca.SX) -> tuple[dict, ca.SX]:
    """The virtual motors by name (q_v = vTr q) and the arm coordinates x_a
    (the forward kinematics) as expressions of the real motors q."""
    q_v = ca.mtimes(ca.DM(np.array(ir.vTr.tolist(), dtype=float)), q)
    env = {name: q_v[i] for i, name in enumerate(ir.v_names)}
    return env, _vector(ir.fk, env)


def _angular_jacobian(ir: SystemIR, vTr: np.ndarray, link, env: dict) -> ca.SX:
    """J_ω with ω = J_ω q̇ (real motors) for a URDF link: the geometric
    Jacobian Σ axis_j · ∂q_vj/∂q over the revolute joints that turn it
    (q_v = vTr q), its axes taken from the chain, not from R(q)'s derivative."""
    J_w = ca.SX.zeros(3, ir.M)
    for name, axis in link.axes:
        row = ca.DM(vTr[ir.v_names.index(name)]).T
        J_w += ca.mtimes(_vector(axis, env), row)
    return J_w


def link_dynamics(ir: SystemIR, q: ca.SX, dq: ca.SX, env: dict,
                  link_factor=1.0, nominal: bool = False,
                  gravity: float | None = None) -> tuple[ca.SX, ca.SX, ca.SX]:
    """M(q), the velocity terms h(q, q̇) and the potential V(q) of the motors
    and links, by Newton–Euler projected on the motors (the same equations as
    Lagrange's, with one forward derivative per link instead of M's):

    * M = diag(J) of the true rotor inertias, plus each link's m J_vᵀ J_v at
      its centre of mass and, for a rigid URDF link, J_ωᵀ I J_ω, with ω in
      the link's frame and I its tensor there (masses and tensors times
      ``link_factor``);
    * h = Σ m J_vᵀ (J̇_v q̇) + J_ωᵀ (I J̇_ω q̇ + ω × I ω), J̇ q̇ the derivative
      of J q̇ along q̇ (Euler's equations in the body's frame);
    * V = Σ m g z.

    ``nominal``: the model an engineer has instead of the plant, the
    motors' nominal inertias J_n, the links as the spec gives them (without
    the plant's ``link_mass_factor``) and the controller's gravity
    (``observers.gravity``): a computed-torque baseline's model
    (reference/baselines.py). ``gravity`` replaces the gravity constant
    (:func:`link_regressor`'s 1 m/s²)."""
    sim = ir.simulation
    M = ir.M
    rotors = [m.inertia for m in ir.motors] if nominal else list(sim.plant_inertia)
    link_factor = link_factor * (1.0 if nominal else sim.link_mass_factor)
    # the controller's gravity (its identified load's) for the model
    if gravity is None:
        gravity = ir.observers.gravity if nominal else sim.gravity
    mass = ca.diag(ca.DM(rotors))
    bias, potential = ca.SX.zeros(M), ca.SX(0)
    vTr = np.array(ir.vTr.tolist(), dtype=float)
    for link in ir.links:
        position = _vector(link.position, env)
        J_v = ca.jacobian(position, q)
        link_mass = link.mass * link_factor
        mass += link_mass * ca.mtimes(J_v.T, J_v)
        bias += link_mass * ca.mtimes(J_v.T, ca.jtimes(ca.mtimes(J_v, dq), q, dq))
        potential += link_mass * gravity * position[2]
        if link.rotation is not None and any(link.inertia):
            R = ca.reshape(_vector(link.rotation, env), 3, 3).T   # row-major entries
            J_w = ca.mtimes(R.T, _angular_jacobian(ir, vTr, link, env))   # ω in the link's frame
            tensor = link_factor * ca.DM(np.reshape(link.inertia, (3, 3)))
            omega = ca.mtimes(J_w, dq)
            mass += ca.mtimes([J_w.T, tensor, J_w])
            bias += ca.mtimes(J_w.T, ca.mtimes(tensor, ca.jtimes(omega, q, dq))
                              + ca.cross(omega, ca.mtimes(tensor, omega)))
    return mass, bias, potential


def _scenario_forces(ir: SystemIR, t: ca.SX) -> tuple[list, list]:
    """The scenario's forces at time ``t``, as the spec lists them: (arm
    coordinate, force) on the arms, and (free body, force vector) on the
    bodies; for the plant and for another simulator's (plant_forces)."""
    sim = ir.simulation
    return ([(k, expr.to_casadi(node, {"t": t})) for k, node in sim.external_forces],
            [(b, _vector(nodes, {"t": t})) for b, nodes in sim.body_forces])


def link_terms(ir: SystemIR) -> ca.Function:
    """``link_terms(q, dq) → (M, h)`` of :func:`link_dynamics` (for the tests'
    comparison with Pinocchio's CRBA and RNEA)."""
    q, dq = ca.SX.sym("q", ir.M), ca.SX.sym("dq", ir.M)
    env, _ = arm_coordinates(ir, q)
    mass, bias, _ = link_dynamics(ir, q, dq, env)
    return ca.Function("link_terms", [q, dq], [mass, bias])


def model_terms(ir: SystemIR) -> ca.Function:
    """``model_terms(q, dq) → (M̂, ĥ, ĝ)``: :func:`link_dynamics` of the
    nominal model (J_n and the spec's links) with ĝ = ∂V/∂q, for a
    computed-torque controller τ = M̂ q̈_ref + ĥ + ĝ."""
    q, dq = ca.SX.sym("q", ir.M), ca.SX.sym("dq", ir.M)
    env, _ = arm_coordinates(ir, q)
    mass, bias, potential = link_dynamics(ir, q, dq, env, nominal=True)
    return ca.Function("model_terms", [q, dq], [mass, bias, ca.gradient(potential, q)])


def link_regressor(ir: SystemIR) -> ca.Function:
    """``link_regressor(q, dq, ddq) → (inertial, gravity)``: the links'
    torque on the motors, M_L(q) q̈ + h_L(q, q̇) of :func:`link_dynamics`
    without the rotors, for the links' masses as the spec gives them; and
    ∂V/∂q for a gravity of 1 m/s². The rigid-body model is linear in a
    common factor λ on the links' masses and in γ = λ g, the two columns by
    which ``fmcc identify`` estimates them (identify.py)."""
    q, dq, ddq = ca.SX.sym("q", ir.M), ca.SX.sym("dq", ir.M), ca.SX.sym("ddq", ir.M)
    env, _ = arm_coordinates(ir, q)
    mass, bias, potential = link_dynamics(ir, q, dq, env, nominal=True, gravity=1.0)
    links = mass - ca.diag(ca.DM([m.inertia for m in ir.motors]))    # the nominal rotors taken out
    return ca.Function("link_regressor", [q, dq, ddq],
                       [ca.mtimes(links, ddq) + bias, ca.gradient(potential, q)])


def surface_distance(surface, point: ca.SX) -> tuple[ca.SX, ca.SX]:
    """A point's signed distance d from a fixed surface (< 0 inside it) and
    the surface's outward unit normal n there (the direction of d's
    gradient): for a plane n·(p − p0); inside a box the largest of
    |l_i| − h_i over its axes (l the point in the box's frame), n along the
    nearest face's axis; inside a cylinder the larger of ρ − R (ρ the
    distance from the axis) and |h| − h_half (h along it), n radial or
    along the axis. Outside a box or cylinder d is > 0 (not the distance:
    no force acts there, so only its sign matters)."""
    p0 = ca.DM(list(surface.position))
    w = point - p0
    if surface.shape == "plane":
        normal = ca.DM(list(surface.normal))
        return ca.dot(normal, w), normal
    if surface.shape == "box":
        R = ca.DM(np.reshape(surface.rotation, (3, 3)))
        local = ca.mtimes(R.T, w)
        excess = [ca.fabs(local[i]) - surface.half_sizes[i] for i in range(3)]
        faces = [R[:, i] * ca.sign(local[i]) for i in range(3)]
        d, normal = excess[0], faces[0]
        for i in (1, 2):
            normal = ca.if_else(excess[i] > d, faces[i], normal)
            d = ca.fmax(d, excess[i])
        return d, normal
    axis = ca.DM(list(surface.axis))
    along = ca.dot(axis, w)
    radial = w - along * axis
    rho = ca.sqrt(ca.dot(radial, radial) + 1e-30)
    side, cap = rho - surface.radius, ca.fabs(along) - surface.half_height
    normal = ca.if_else(side > cap, radial / rho, axis * ca.sign(along))
    return ca.fmax(side, cap), normal


def _depth_power(spring, depth, smooth: bool = False):
    """δⁿ of a Hunt–Crossley spring at ``depth``: 0 outside; ``smooth``:
    sign(δ)·|δ|ⁿ, which pulls outside as the linearisation's "as if
    touching" model does, and is C¹ at 0."""
    if smooth:
        return ca.sign(depth) * ca.power(ca.fabs(depth), spring.exponent)
    return ca.power(ca.fmax(depth, 0), spring.exponent)


def _hunt_crossley(spring, power, rate, stiffness_f=1.0, damping_f=1.0):
    """A Hunt–Crossley spring's push δⁿ (k − λ ṡ), from ``power`` = δⁿ and the
    rate ``rate`` = ṡ = −δ̇ of its mode: the law once, for the plant and, by
    its derivatives, for the analysis's tangent (:func:`environment_function`)."""
    return power * (spring.stiffness * stiffness_f - spring.damping * damping_f * rate)


def _environment(ir: SystemIR, P: ca.SX, dP: ca.SX, t: ca.SX, env: dict, x_a: ca.SX, stiffness_f=1.0,
                 damping_f=1.0, force_f=1.0, touching: bool = False,
                 friction: bool = True) -> tuple[ca.SX, list, list]:
    """The environment's generalized force Q on the plant coordinates (the
    motors' part: τ_env = aTrᵀ f_a of the springs and the external forces on
    arm coordinates, plus J_pointᵀ F of every contact; the free bodies': the
    contacts' reactions and the scenario's forces), and per contact of
    :func:`contact_names` (the springs, then the free-body contacts) its force
    (a spring's push along its mode, a contact's |F|) and whether it touches
    (1.0 or 0.0; a two-sided spring always does), then each surface
    contact's normal push (its friction, along the surface, is in Q but not
    in the figure). ``friction=False`` leaves the surfaces' friction out
    (for the linearisation, as its Coulomb). ``env`` and ``x_a``:
    :func:`arm_coordinates` of the motors P[:M]."""
    sim = ir.simulation
    M, n = ir.M, sim.plant_size
    q, dq = P[:M], dP[:M]
    aTr = ca.jacobian(x_a, q)
    dx_a = ca.mtimes(aTr, dq)
    forces, touches = [], []

    # forces on arm coordinates: springs on modes and external forces
    f_a = ca.SX.zeros(M)
    for spring in sim.springs:
        c = ca.DM([float(v) for v in spring.mode])
        s, ds = ca.dot(c, x_a), ca.dot(c, dx_a)
        penetration = spring.rest - s
        if spring.law == "hunt_crossley":
            push = _hunt_crossley(spring, _depth_power(spring, penetration, smooth=touching), ds,
                                  stiffness_f, damping_f)
        else:
            push = spring.stiffness * stiffness_f * penetration - spring.damping * damping_f * ds
        if spring.one_sided and not touching:   # a contact only pushes, and only while touching
            push = ca.if_else(penetration > 0, ca.fmax(push, 0), 0)
        f_a += c * push
        forces.append(push)
        touches.append(ca.if_else(penetration > 0, 1, 0) if spring.one_sided else ca.SX(1))
    on_arms, on_bodies = _scenario_forces(ir, t)
    for k, force in on_arms:
        f_a[k] += force_f * force
    Q = ca.vertcat(ca.mtimes(aTr.T, f_a), ca.SX.zeros(n - M))

    # contact springs between arm points and free bodies
    for contact in sim.contacts:
        point = _vector(contact.point, env)
        J_point = ca.jacobian(point, q)
        d_point = ca.mtimes(J_point, dq)
        k = sim.body_offset(contact.body)
        position, velocity = P[k:k + 3], dP[k:k + 3]
        arm = contact.radius * ca.DM(list(contact.normal))   # body centre → surface point
        if sim.bodies[contact.body].inertia is not None:
            arm = ca.mtimes(_rotation(P[k + 3:k + 6]), arm)
            velocity = velocity + ca.cross(dP[k + 3:k + 6], arm)
        anchor = position + arm
        normal = arm / contact.radius if contact.radius > 0 else ca.DM(list(contact.normal))
        pressed = ca.dot(anchor - point, normal)       # > 0: pushed into the surface
        force = (contact.stiffness * stiffness_f * (anchor - point)
                 - contact.damping * damping_f * (d_point - velocity))
        if not touching:
            force = ca.if_else(pressed > 0, force, ca.SX.zeros(3))
        Q[:M] += ca.mtimes(J_point.T, force)
        Q[k:k + 3] -= force
        if sim.bodies[contact.body].inertia is not None:
            Q[k + 3:k + 6] -= ca.cross(arm, force)
        forces.append(ca.norm_2(force))
        touches.append(ca.if_else(pressed > 0, 1, 0))

    # fixed surfaces pushing arm points and free bodies (issue 28)
    def surface_force(surface, d, normal, velocity):
        """One-sided push along the normal, Coulomb friction along the surface."""
        rate = ca.dot(normal, velocity)
        push = -surface.stiffness * stiffness_f * d - surface.damping * damping_f * rate
        if not touching:   # it only pushes, and only while the point is inside
            push = ca.if_else(d < 0, ca.fmax(push, 0), 0)
        force = push * normal
        if friction and surface.friction > 0:   # Coulomb, smoothed as the motors' is
            slip = velocity - rate * normal
            speed = ca.sqrt(ca.dot(slip, slip) + sim.coulomb_smoothing ** 2)
            force = force - surface.friction * push * slip / speed
        forces.append(push)
        touches.append(ca.if_else(d < 0, 1, 0))
        return force
    for surface, _, nodes in surface_pairs(sim):
        point = _vector(nodes, env)
        J_point = ca.jacobian(point, q)
        d, normal = surface_distance(surface, point)
        Q[:M] += ca.mtimes(J_point.T, surface_force(surface, d, normal, ca.mtimes(J_point, dq)))
    for surface, b, radius in surface_bodies(sim):   # a sphere, touching at its centre less r
        k = sim.body_offset(b)
        d, normal = surface_distance(surface, P[k:k + 3])
        arm, velocity = -radius * normal, dP[k:k + 3]
        if sim.bodies[b].inertia is not None:
            velocity = velocity + ca.cross(dP[k + 3:k + 6], arm)
        force = surface_force(surface, d - radius, normal, velocity)
        Q[k:k + 3] += force
        if sim.bodies[b].inertia is not None:
            Q[k + 3:k + 6] += ca.cross(arm, force)
    for b, force in on_bodies:
        k = sim.body_offset(b)
        Q[k:k + 3] += force_f * force
    return Q, forces, touches


def plant_dynamics(ir: SystemIR, coulomb: bool = True, touching: bool = False,
                   theta: ca.SX | None = None) -> ca.Function:
    """``plant_dynamics(P, dP, current, t) → (ddP, torque)``: the
    accelerations of the plant coordinates, and the torque on the motors
    that their inertia M(q) turns into q̈ (at rest and without current, the
    environment's and gravity's). For the linearisation (analysis/closed_loop.py):
    ``coulomb=False`` leaves the Coulomb friction out (its tanh is a step at
    rest, and it only takes energy out), and so the surfaces' Coulomb
    friction; ``touching=True`` makes every contact
    and one-sided spring act as if touching, pulling as well as pushing (a
    smooth model to start the search for a rest point from). ``theta``: the
    uncertain factors (:func:`theta_size`), an input of the function after
    ``t``; without it, the simulation section's plant."""
    sim = ir.simulation
    M, n = ir.M, sim.plant_size
    P, dP = ca.SX.sym("P", n), ca.SX.sym("dP", n)
    current, t = ca.SX.sym("current", M), ca.SX.sym("t")
    factor = [1.0] * theta_size(M) if theta is None else [theta[k] for k in range(theta_size(M))]
    inertia_f, viscous_f, coulomb_f = factor[:M], factor[M:2 * M], factor[2 * M:3 * M]
    torque_f = factor[3 * M:4 * M]
    link_f, body_f, stiffness_f, damping_f, force_f = factor[4 * M:]
    q, dq = P[:M], dP[:M]
    env, x_a = arm_coordinates(ir, q)
    Q, _, _ = _environment(ir, P, dP, t, env, x_a, stiffness_f, damping_f, force_f, touching, friction=coulomb)

    # motor and link dynamics
    mass, coriolis, potential = link_dynamics(ir, q, dq, env, link_f)
    if theta is not None:   # the rotors' inertia, per motor
        mass += ca.diag(ca.vertcat(*[J * (f - 1) for J, f in zip(sim.plant_inertia, inertia_f)]))
    gravity = ca.gradient(potential, q) if ir.links else ca.SX.zeros(M)
    K_t = ca.vertcat(*[k * f for k, f in zip(sim.plant_torque_constant, torque_f)])
    b = ca.vertcat(*[v * f for v, f in zip(sim.plant_viscous, viscous_f)])
    c = ca.vertcat(*[v * f for v, f in zip(sim.plant_coulomb, coulomb_f)])
    rhs = K_t * current + Q[:M] - b * dq
    if coulomb:
        rhs = rhs - c * ca.tanh(dq / sim.coulomb_smoothing)
    rhs = rhs - coriolis - gravity
    ddq = ca.SX.zeros(M)
    for group in _blocks(ca.sparsify(mass).sparsity(), M):
        ddq[group] = ca.solve(mass[group, group], rhs[group])
    acc = [ddq]
    for i, free in enumerate(sim.bodies):
        k = sim.body_offset(i)
        acc.append(Q[k:k + 3] / (free.mass * body_f) - ca.DM([0, 0, sim.gravity]))
        if free.inertia is not None:   # small rotations: I ω̇ = torque, no gyroscopic term
            acc.append(Q[k + 3:k + 6] / (body_f * ca.DM(list(free.inertia))))
    inputs, names = [P, dP, current, t], ["P", "dP", "current", "t"]
    if theta is not None:
        inputs, names = inputs + [theta], names + ["theta"]
    return ca.Function("plant_dynamics", inputs, [ca.vertcat(*acc), rhs], names, ["ddP", "torque"])


def plant_functions(ir: SystemIR) -> ca.Function | None:
    """``plant_step(P, dP, current, t, theta, h_scale) → (P_next, dP_next)``:
    one control sample, ``substeps`` semi-implicit Euler steps with the
    current held; ``theta`` the uncertain factors (:func:`theta_size`, ones
    for the simulation section's plant), ``h_scale`` the sample's period
    over the nominal one (1 but under ``fmcc verify``'s jitter)."""
    sim = ir.simulation
    if sim is None:
        return None
    M, n = ir.M, sim.plant_size
    P, dP = ca.SX.sym("P", n), ca.SX.sym("dP", n)
    current, t = ca.SX.sym("current", M), ca.SX.sym("t")
    theta, h_scale = ca.SX.sym("theta", theta_size(M)), ca.SX.sym("h_scale")
    ddP = plant_dynamics(ir, theta=theta)(P, dP, current, t, theta)[0]
    h = ir.sample_time / sim.substeps * h_scale
    dP_next = dP + h * ddP
    substep = ca.Function("plant_substep", [P, dP, current, t, theta, h_scale], [P + h * dP_next, dP_next],
                          {"cse": True})
    # the substeps call one function in a loop instead of unrolling its expression
    P0, dP0 = ca.MX.sym("P", n), ca.MX.sym("dP", n)
    I0, t0 = ca.MX.sym("current", M), ca.MX.sym("t")
    theta0, scale0 = ca.MX.sym("theta", theta_size(M)), ca.MX.sym("h_scale")
    P_k, dP_k = P0, dP0
    nominal = ir.sample_time / sim.substeps
    for i in range(sim.substeps):
        P_k, dP_k = substep(P_k, dP_k, I0, t0 + i * nominal * scale0, theta0, scale0)
    return ca.Function("plant_step", [P0, dP0, I0, t0, theta0, scale0], [P_k, dP_k],
                       ["P", "dP", "current", "t", "theta", "h_scale"], ["P_next", "dP_next"])


def plant_forces(ir: SystemIR) -> ca.Function | None:
    """``plant_forces(P, t) → (motor_force, body_force)``: the scenario's
    forces for a plant of another simulator (the MuJoCo plant, docs/mujoco.md),
    which has the bodies and contacts but not the scenario: the external
    forces on arm coordinates as motor torques aTrᵀ f_a, and the force on
    each free body (3 per body, world frame, at its centre)."""
    sim = ir.simulation
    if sim is None:
        return None
    M, n = ir.M, sim.plant_size
    P, t = ca.SX.sym("P", n), ca.SX.sym("t")
    _, x_a = arm_coordinates(ir, P[:M])
    on_arms, on_bodies = _scenario_forces(ir, t)
    f_a = ca.SX.zeros(M)
    for k, force in on_arms:
        f_a[k] += force
    motor_force = ca.mtimes(ca.jacobian(x_a, P[:M]).T, f_a)
    body_force = ca.SX.zeros(3 * len(sim.bodies))
    for b, force in on_bodies:
        body_force[3 * b:3 * b + 3] += force
    return ca.Function("plant_forces", [P, t], [motor_force, body_force], ["P", "t"],
                       ["motor_force", "body_force"], {"cse": True})


def plant_truth(ir: SystemIR) -> ca.Function | None:
    """``plant_truth(P, dP, t, theta) → (tau_env[M], contact_force[C],
    touching[C])``: what the plant knows and the controller estimates (issue
    28, docs/trajectory-format.md): the environment's true torque on the
    motors (:func:`_environment`: springs, contacts and external forces,
    without gravity, friction or the links' inertia), which the harness and
    the reference map onto the functions' modes as the controller maps its
    estimate (f_F = fTa aTr⁻ᵀ τ_env, eq. 4), and each contact's force and
    whether it touches (:func:`contact_names`)."""
    sim = ir.simulation
    if sim is None:
        return None
    M, n = ir.M, sim.plant_size
    P, dP = ca.SX.sym("P", n), ca.SX.sym("dP", n)
    t, theta = ca.SX.sym("t"), ca.SX.sym("theta", theta_size(M))
    stiffness_f, damping_f, force_f = theta[4 * M + 2], theta[4 * M + 3], theta[4 * M + 4]
    env, x_a = arm_coordinates(ir, P[:M])
    Q, forces, touches = _environment(ir, P, dP, t, env, x_a, stiffness_f, damping_f, force_f)
    contact_force = ca.vertcat(*forces) if forces else ca.SX(0, 1)
    touching = ca.vertcat(*touches) if touches else ca.SX(0, 1)
    return ca.Function("plant_truth", [P, dP, t, theta],
                       [ca.densify(Q[:M]), ca.densify(contact_force), ca.densify(touching)],
                       ["P", "dP", "t", "theta"], ["tau_env", "contact_force", "touching"], {"cse": True})


@dataclass(frozen=True)
class Environment:
    """The plant's environment in motor space at one configuration:
    δτ_env = −K δq − D δq̇, and the part of it that holds with no contact
    touching: the two-sided springs (an operator's hand, a tether)."""
    stiffness: np.ndarray     # K
    damping: np.ndarray       # D
    held_stiffness: np.ndarray    # K of the two-sided springs only
    held_damping: np.ndarray      # D of the two-sided springs only


def environment(ir: SystemIR, q_r) -> Environment | None:
    """:func:`environment_function` at ``q_r``."""
    at = environment_function(ir)
    return None if at is None else at(q_r)


def environment_function(ir: SystemIR):
    """``at(q_r) → Environment``: the plant's environment stiffness and
    damping in motor space at ``q_r``, built once (the per-mode analysis
    along the scenario's path evaluates it at every sample), from every spring on arm coordinates (cᵀaTr, its stiffness and
    damping), every contact spring on an arm point (J_pointᵀ J_point) and
    every surface along its normal, each as if touching, the free bodies held
    where they are (the stiff case for a force loop: a held body does not
    give way). None without a simulated plant. The per-mode analysis
    (analysis/stability.py) projects it on each mode."""
    sim = ir.simulation
    if sim is None:
        return None
    M = ir.M
    q = ca.SX.sym("q", M)
    env, x_a = arm_coordinates(ir, q)
    K, D = ca.SX.zeros(M, M), ca.SX.zeros(M, M)
    K_held, D_held = ca.SX.zeros(M, M), ca.SX.zeros(M, M)

    def add(element, row, held=False, stiffness=None, damping=None):
        nonlocal K, D, K_held, D_held
        outer = ca.mtimes(row.T, row)
        stiffness = element.stiffness if stiffness is None else stiffness
        damping = element.damping if damping is None else damping
        K += stiffness * outer
        D += damping * outer
        if held:
            K_held += stiffness * outer
            D_held += damping * outer
    for spring in sim.springs:
        s = ca.dot(ca.DM([float(v) for v in spring.mode]), x_a)
        tangent = {}
        if spring.law == "hunt_crossley":
            # a tissue's tangent at the depth q presses it to, ∂push/∂δ at
            # rest (n k δⁿ⁻¹: k itself at n = 1, where it touches or not) and
            # −∂push/∂ṡ (λ δⁿ), the depth clipped at 0 outside
            depth, rate = ca.SX.sym("depth"), ca.SX.sym("rate")
            push = _hunt_crossley(spring, ca.power(depth, spring.exponent), rate)
            at = ca.vertcat(depth, rate), ca.vertcat(ca.fmax(spring.rest - s, 0), 0)
            tangent = dict(stiffness=ca.substitute(ca.jacobian(push, depth), *at),
                           damping=ca.substitute(-ca.jacobian(push, rate), *at))
        add(spring, ca.jacobian(s, q), not spring.one_sided, **tangent)
    for contact in sim.contacts:
        add(contact, ca.jacobian(_vector(contact.point, env), q))
    for surface, _, nodes in surface_pairs(sim):   # along the normal only
        point = _vector(nodes, env)
        _, normal = surface_distance(surface, point)
        add(surface, ca.mtimes(normal.T, ca.jacobian(point, q)))
    every = ca.Function("environment", [q], [K, D, K_held, D_held])

    def at(q_r) -> Environment:
        return Environment(*(np.array(value, dtype=float) for value in every(np.asarray(q_r, dtype=float))))
    return at
