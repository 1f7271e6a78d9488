"""The MuJoCo model (MJCF) of a function-scheme spec's simulated plant
(issue 17; docs/mujoco.md): physics nobody here wrote, to grade the
generated controller against.

* **Arms** are their chains (resolve/chain.py): a URDF arm's joints, or a
  hand-written arm's ``chain:`` block. A body per movable joint; the arm's
  links (the URDF's rigid bodies, or the spec's point masses) and points are
  put in the body in which the spec's own expressions keep them fixed, found
  by evaluating both at sampled configurations (an expression fixed in no
  body is an error: the chain and the expressions disagree).
* **Motors.** A chain joint whose angle is one real motor's is that motor:
  its rotor inertia (the true one, ``plant.motors``) is the joint's
  ``armature``, its viscous and Coulomb friction the joint's ``damping`` and
  ``frictionloss`` (MuJoCo's dry friction, not fmcc's tanh). Any other joint
  (a twin drive's differential, a parallelogram's forearm) is driven by
  rotors: each such motor is a rotor body of its own inertia on a hinge, and
  the joint's angle is tied to the rotors' by a tendon equality constraint
  (angle − coupling · q_r = offset), MuJoCo's soft constraint with a time
  constant of :data:`COUPLING_TIME_STEPS` steps. The actuators are
  ``motor``s with gear K_t, one per real motor in the spec's order, so
  ``ctrl`` is the current.
* **Objects.** A free body is a body on a free joint (a body without an
  inertia in the spec keeps its orientation: three slide joints) with the
  spec's mass and inertia and its ``shape``. Each contact is a sphere of
  radius :data:`PAD_RADIUS` about the arm's point, paired with the object's
  geom in MuJoCo's own soft contact (solref from the contact's stiffness and
  damping, elliptic friction cone, the contact's friction). The object's geom
  is the shape less the pad's radius, so that pad and object touch where the
  point reaches the shape's surface, as fmcc's contact does.
* **Surfaces** (issue 28) are world geoms (a plane, a box, a cylinder,
  shrunk by the pads' radius), each touching point a pad as a contact's,
  in a contact pair: solref from the surface's stiffness and damping per
  unit of the arm's effective mass at the point (:func:`surface_mass`, not
  MuJoCo's own, which the text cannot state), the surface's Coulomb
  coefficient, and the normal's solref for the friction too (the pads'
  stiff friction made the tool stick and slip by ±4 N along a slide).
* **Springs** on arm coordinates that are linear in the motors are fixed
  tendons: a one-sided spring is the tendon's lower limit (solreflimit from
  its stiffness and damping), a two-sided one the tendon's spring. A
  Hunt–Crossley tissue is a tendon that only measures: its law is in the
  tendon's user data (``TISSUE_USER``), and the C plant applies its push
  each substep (fmcc_mujoco_plant.c). A spring on any other mode (a URDF tip's height) has no model here:
  :func:`unavailable` says so, and ``compile`` writes a note in the
  model's place (issue 28).
* **Forces** of the scenario (``external_forces`` on arm coordinates,
  ``body_forces`` on objects) are not in the model: the harness computes
  them each sample and the loop applies them (mujoco_loop.py).

**Built with MuJoCo's own ``mujoco.MjSpec``** (not text), and written with
``MjSpec.to_xml`` into the generated directory as ``NAME.xml``, which the
loops load: the plant simulated is the file a user opens in MuJoCo's viewer.
Every number is first rounded to 12 significant digits (:func:`number`), so
that the last bits of a machine's libm cannot reach the file; MuJoCo's
writer then keeps 6 (docs/mujoco.md, "The model file"). A URDF arm is built
from its resolved chain, not by ``MjSpec.from_file``: the bodies must be
fmcc's (fixed joints merged, the spec's true rotor inertias and friction on
the motors' joints, the plant's link-mass factor), where MuJoCo's importer
makes choices of its own (inertia from geoms where a link has none, the
URDF's damping, its limits, fused static bodies).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from fmcc.errors import SpecError
from fmcc.schemes.function_modes.contacts import surface_bodies, surface_pairs
from fmcc.schemes.function_modes.derive.plant import arm_coordinates, link_dynamics, surface_distance
from fmcc.schemes.function_modes.mujoco.joints import MUJOCO_SUBSTEPS, motor_joints, own_joints
from fmcc.schemes.function_modes.resolve.chain import motor_ratio, virtual_symbols
from fmcc.schemes.function_modes.ir import SystemIR
from fmcc.spec import expr

#: the fingertip pads' radius (m)
PAD_RADIUS = 0.01
#: a rotor coupling's time constant, in MuJoCo steps (MuJoCo asks for ≥ 2)
COUPLING_TIME_STEPS = 4
#: a Hunt–Crossley tissue's law in its tendon's user data, in this order
#: (fmcc_mujoco_plant.c's TISSUE_* reads them): k, λ, n, and the tendon's
#: length where the tissue starts to press
TISSUE_USER = ("stiffness", "damping", "exponent", "rest_length")
#: torsional friction of a pad contact (m), so two pads hold a box's turn
TORSION = 0.005
#: the contacts' impedance d (solimp). MuJoCo's soft contact obeys, along
#: its normal, a1 + d·(b·v + k·r) = (1 − d)·a0 in the contact's acceleration
#: (a0 without the contact, r the penetration): a spring of stiffness
#: m·k·d/(1 − d) against the forces that press, m the contact's mass. At
#: d = 1/2 it is m·k, so k = K/m gives the spec's stiffness K
CONTACT_IMPEDANCE = (0.5, 0.5, 0.001)
#: MuJoCo's friction is a velocity-level soft constraint: under a steady
#: tangential load a held object creeps at v = (1 − d_f)·a0/(d_f·b). A stiff
#: reference for the friction alone (solreffriction, a time constant of
#: FRICTION_TIME_STEPS MuJoCo steps, so a large b) makes that creep
#: millimetres over a run, where the normal's soft solref gave 6 cm/s
FRICTION_TIME_STEPS = 10
#: sampled configurations (rad about the nominal) that place points in bodies
PLACEMENT_SPREAD = 0.3
PLACEMENT_SAMPLES = 4
PLACEMENT_TOLERANCE = 1e-9
#: links drawn as capsules of this radius (visual only)
DRAWN_RADIUS = 0.012


def number(value: float) -> float:
    """12 significant digits: the model's numbers come from sin, cos and
    3 × 3 products, whose last bits may differ between machines' libm and
    BLAS; the golden directory may not."""
    value = float(value)
    return 0.0 if abs(value) < 1e-13 else float(f"{value:.12g}")


def vector(values) -> list[float]:
    return [number(v) for v in values]


def quaternion(R: np.ndarray) -> list[float]:
    """A rotation matrix's unit quaternion (w, x, y, z), w ≥ 0, by MuJoCo's
    own ``mju_mat2Quat``, its digits as :func:`number`'s."""
    import mujoco
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return vector(q if q[0] >= 0 else -q)


def _axis_rotation(axis, angle: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    axis = np.asarray(axis, dtype=float)
    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_matrix()


def _origin(xyz, rpy) -> tuple[np.ndarray, np.ndarray]:
    from fmcc.robots.kinematics import rpy_matrix
    return np.array(rpy_matrix(*rpy), dtype=float), np.array(xyz, dtype=float)


@dataclass(frozen=True)
class Body:
    """A chain's body: the movable joint at its origin, its pose in its
    parent's frame (the parent body's, or the world's for the first)."""
    name: str
    arm: int
    joint: int              # index in the chain's joints
    parent: int | None      # index in the bodies, None: the world
    R: np.ndarray
    p: np.ndarray


def chain_bodies(ir: SystemIR) -> list[Body]:
    """The bodies of every chain, in order, each after its parent."""
    bodies: list[Body] = []
    for a, chain in enumerate(ir.chains):
        R, p = np.array(chain.R, dtype=float), np.array(chain.p, dtype=float)
        parent = None
        for j, joint in enumerate(chain.joints):
            R_o, p_o = _origin(joint.xyz, joint.rpy)
            R, p = R @ R_o, p + R @ p_o
            if joint.type == "fixed":
                continue
            bodies.append(Body(f"{joint.name}_{chain.arm}", a, j, parent, R, p))
            parent = len(bodies) - 1
            R, p = np.eye(3), np.zeros(3)
    return bodies


def body_frames(ir: SystemIR, bodies: list[Body], q_r: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each body's frame in the world at the real motors ``q_r``."""
    frames = []
    for body in bodies:
        joint = ir.chains[body.arm].joints[body.joint]
        angle = float(np.dot(joint.coupling, q_r)) + joint.offset
        if body.parent is None:
            R0, p0 = np.eye(3), np.zeros(3)
        else:
            R0, p0 = frames[body.parent]
        R, p = R0 @ body.R, p0 + R0 @ body.p
        if joint.type == "revolute":
            R = R @ _axis_rotation(joint.axis, angle)
        else:
            p = p + R @ (np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis) * angle)
        frames.append((R, p))
    return frames


def _evaluator(ir: SystemIR, vectors: list[tuple]) -> ca.Function:
    """q_r → every vector of ``vectors`` (tuples of ASTs over v_names)."""
    q = ca.SX.sym("q", ir.M)
    q_v = ca.mtimes(ca.DM(np.array(ir.vTr.tolist(), dtype=float)), q)
    env = {name: q_v[i] for i, name in enumerate(ir.v_names)}
    memo: dict = {}
    out = [ca.vertcat(*[expr.to_casadi(n, env, memo) for n in nodes]) for nodes in vectors] or [ca.SX(0)]
    return ca.Function("placed", [q], out)


def _samples(ir: SystemIR) -> list[np.ndarray]:
    rng = np.random.default_rng(17)
    q0 = np.array(ir.nominal_q_r, dtype=float)
    return [q0] + [q0 + rng.uniform(-PLACEMENT_SPREAD, PLACEMENT_SPREAD, ir.M)
                   for _ in range(PLACEMENT_SAMPLES - 1)]


@dataclass(frozen=True)
class Placed:
    """A link or point in a body (None: the world), in the body's frame."""
    body: int | None
    p: np.ndarray
    R: np.ndarray | None = None     # a rigid link's frame in the body's


def place(ir: SystemIR, bodies: list[Body], vectors: list[tuple], rotations: list[tuple | None],
          what: list[str]) -> list[Placed]:
    """The body in which each vector (and rotation, 9 entries row-major)
    stays fixed over the sampled configurations."""
    if not vectors:
        return []
    evaluate = _evaluator(ir, vectors + [r for r in rotations if r is not None])
    samples = _samples(ir)
    values = [[np.array(v, dtype=float).ravel() for v in evaluate.call([ca.DM(q)])] for q in samples]
    frames = [body_frames(ir, bodies, q) for q in samples]
    placed = []
    for k, name in enumerate(what):
        extra = sum(r is not None for r in rotations[:k])
        rotation = len(vectors) + extra if rotations[k] is not None else None
        found = None
        # the last body first: a point on the axis of the joint after its
        # body (a Panda's hand on joint 7's) is fixed in both
        for b in list(reversed(range(len(bodies)))) + [None]:
            local, turned = [], []
            for s in range(len(samples)):
                R, p = (np.eye(3), np.zeros(3)) if b is None else frames[s][b]
                local.append(R.T @ (values[s][k] - p))
                if rotation is not None:
                    turned.append(R.T @ values[s][rotation].reshape(3, 3))
            if (np.ptp(local, axis=0).max() < PLACEMENT_TOLERANCE
                    and (not turned or np.ptp(turned, axis=0).max() < PLACEMENT_TOLERANCE)):
                found = Placed(b, local[0], turned[0] if turned else None)
                break
        if found is None:
            raise SpecError(("arms",), f"{name} is fixed in no body of the arms' chains: the "
                            "chain (chain: or the URDF) and the expressions place it differently")
        placed.append(found)
    return placed


def _linear_row(ir: SystemIR, mode) -> tuple[tuple[float, ...], float] | None:
    """A spring's mode c·x_a as coupling · q_r + offset, None where it is
    not linear in the motors."""
    symbols = virtual_symbols(ir.v_names)
    env = dict(zip(ir.v_names, symbols))
    value = sum(sp.Rational(c.numerator, c.denominator) * expr.to_sympy(ir.fk[i], env)
                for i, c in enumerate(mode) if c)
    return motor_ratio(value, symbols, ir.vTr)


def _contact_radii(sim) -> dict[int, float]:
    """Each free body's largest contact radius (0.05 m without a contact)."""
    return {b: max([c.radius for c in sim.contacts if c.body == b] or [0.05]) for b in range(len(sim.bodies))}


def _less_pad(kind: str, size) -> list[float]:
    """A shape's sizes less the pad's radius; a cylinder is touched on its
    side, so its half-height stays."""
    return [size[0] - PAD_RADIUS, size[1]] if kind == "cylinder" else [s - PAD_RADIUS for s in size]


def _shape(body, radius: float) -> tuple[str, list[float]]:
    """The object's geom: its shape (or a sphere of the contacts' largest
    radius) less the pad's radius (positive: :func:`unavailable` checked)."""
    kind, size = body.shape if body.shape else ("sphere", (radius,))
    return kind, _less_pad(kind, size)


def unavailable(ir: SystemIR) -> SpecError | None:
    """Why the MuJoCo plant cannot represent the spec's plant, as an error
    at the spec's node (None where it can). A limitation of this one plant:
    ``compile`` leaves the model out and says why in
    ``NAME.mujoco-unavailable.txt``, and only ``--plant mujoco`` refuses
    the spec with it (issue 28); fmcc's own plant runs it still."""
    sim = ir.simulation
    if sim is None:
        return SpecError(("simulation",), "the MuJoCo plant needs a simulation section")
    with_chain = {c.arm for c in ir.chains}
    for arm in dict.fromkeys(ir.a_arms):
        if arm not in with_chain:
            return SpecError(("arms",), f"arm '{arm}' has no chain: the MuJoCo plant needs its bodies "
                             "(a urdf: block, or a chain: block, docs/mujoco.md)")
    for i, spring in enumerate(sim.springs):
        if _linear_row(ir, spring.mode) is None:
            # a tip's height (a table under a URDF arm's tool) is such a
            # mode. A contact with a world-fixed plane would carry it, but
            # MuJoCo's contact stiffness is per unit of the mass MuJoCo
            # itself assigns the tip (body_invweight0, computed when the
            # model is compiled, at qpos0): the model's text could not
            # state the spec's N/m (docs/mujoco.md, "Springs")
            return SpecError(("simulation", "plant", "springs", i, "mode"),
                             f"spring '{spring.name}' is on a mode that is not linear in the motors: "
                             "the MuJoCo plant has springs only as tendons over the motors' joints "
                             "(fmcc's own plant, --plant fmcc, simulates it; docs/mujoco.md)")
    for i, surface in enumerate(sim.surfaces):
        small = (surface.half_sizes if surface.shape == "box" else
                 (surface.radius, surface.half_height) if surface.shape == "cylinder" else (1.0,))
        if min(small) <= PAD_RADIUS:
            return SpecError(("simulation", "plant", "surfaces", i),
                             f"surface '{surface.name}' is not larger than the MuJoCo plant's fingertip "
                             f"pads ({PAD_RADIUS} m)")
    radius = _contact_radii(sim)
    for b, free in enumerate(sim.bodies):
        kind, size = free.shape if free.shape else ("sphere", (radius[b],))
        if min(_less_pad(kind, size)) <= 0:
            return SpecError(("simulation", "plant", "free_bodies", b),
                             f"free body '{free.name}' is smaller than the MuJoCo plant's fingertip "
                             f"pads ({PAD_RADIUS} m)")
    return None


def has_model(ir: SystemIR) -> bool:
    """Whether the MuJoCo plant can represent the spec (:func:`unavailable`)."""
    return unavailable(ir) is None


def require_model(ir: SystemIR) -> None:
    """Raise why the spec has no MuJoCo model, as an error at the spec's
    node (:func:`unavailable`); nothing where it has one."""
    reason = unavailable(ir)
    if reason is not None:
        raise reason


def _leading(element, field: str, value: float) -> None:
    """Set an element's coefficient: a number in older MuJoCo, the first of
    a polynomial's coefficients in newer (4.x: a tendon's stiffness and
    damping), as the XML's single value sets it."""
    if isinstance(getattr(element, field), np.ndarray):
        coefficients = np.zeros_like(getattr(element, field))
        coefficients[0] = value
        value = coefficients
    setattr(element, field, value)


def _solimp(values) -> list[float]:
    """MuJoCo's five solimp numbers with the first three set (the rest its defaults)."""
    return list(values) + [0.5, 2.0][len(values) - 3:]


def model_spec(ir: SystemIR, comment: str = ""):
    """The spec's plant as a ``mujoco.MjSpec`` (module docstring); ``comment``
    is the file's first comment."""
    import mujoco
    require_model(ir)
    sim = ir.simulation
    step = ir.sample_time / MUJOCO_SUBSTEPS
    bodies = chain_bodies(ir)
    joints_of = motor_joints(ir)
    link_places = place(ir, bodies, [l.position for l in ir.links], [l.rotation for l in ir.links],
                        [f"link '{l.name}'" for l in ir.links])
    point_nodes = {c.point_name: c.point for c in sim.contacts}
    point_nodes.update((name, nodes) for _, name, nodes in surface_pairs(sim))
    point_names = list(point_nodes)
    point_places = dict(zip(point_names, place(ir, bodies, [point_nodes[n] for n in point_names],
                                               [None] * len(point_names),
                                               [f"point '{n}'" for n in point_names])))
    spec = mujoco.MjSpec()
    spec.modelname = ir.name
    spec.comment = comment.replace("--", "- -")   # XML comments may not hold "--"
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.autolimits = True
    spec.compiler.saveinertial = True   # the writer drops an inertial it did not compute
    spec.option.timestep = number(step)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.gravity = [0.0, 0.0, number(-sim.gravity)]
    spec.default.geom.contype = spec.default.geom.conaffinity = 0
    spec.default.geom.mass = 0.0
    spec.default.geom.rgba = [0.55, 0.6, 0.7, 1.0]
    world = spec.worldbody
    world.add_light(pos=[0.0, 0.0, 3.0], dir=[0.0, 0.0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    bodies_z = [b.p[2] for b in bodies if b.parent is None] + [free.initial[2] for free in sim.bodies]
    floor = min([0.0] + [z - 3 * DRAWN_RADIUS for z in bodies_z])
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[0.0, 0.0, number(floor)],
                   size=[2.0, 2.0, 0.01], rgba=[0.9, 0.9, 0.88, 1.0])
    _surface_geoms(world, sim)
    children: dict[int | None, list[int]] = {}
    for i, body in enumerate(bodies):
        children.setdefault(body.parent, []).append(i)
    true_inertia = sim.plant_inertia
    #: the chain joints that are a motor's own, and the motor
    own_motor = {name: r for r, name in own_joints(ir.chains).items()}
    sphere, box, capsule = mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CAPSULE

    def add(i: int, parent) -> None:
        body = bodies[i]
        joint = ir.chains[body.arm].joints[body.joint]
        element = parent.add_body(name=body.name, pos=vector(body.p), quat=quaternion(body.R))
        kind = mujoco.mjtJoint.mjJNT_HINGE if joint.type == "revolute" else mujoco.mjtJoint.mjJNT_SLIDE
        motor = own_motor.get(body.name)
        friction = {} if motor is None else dict(armature=number(true_inertia[motor]),
                                                  damping=number(sim.plant_viscous[motor]),
                                                  frictionloss=number(sim.plant_coulomb[motor]))
        element.add_joint(name=body.name, type=kind, axis=vector(joint.axis), **friction)
        own = [k for k, placed in enumerate(link_places) if placed.body == i]
        if not children.get(i) and not any(p.body == i for p in point_places.values()):
            # drawn: a carriage for a body with nothing after it (a linear motor's)
            element.add_geom(type=box, size=[2 * DRAWN_RADIUS] * 3)
        if own:
            _inertial(element, ir, own, link_places)
        else:
            _inertia(element, 1e-06, [0.0] * 3, inertia=[1e-09] * 3)
        # drawn: a link from the joint to each joint and pad after it
        ends = [bodies[child].p for child in children.get(i, [])]
        ends += [placed.p for placed in point_places.values() if placed.body == i]
        for end in ends:
            if np.linalg.norm(end) > 1e-9:
                element.add_geom(type=capsule, size=[DRAWN_RADIUS, 0.0, 0.0], fromto=[0.0, 0.0, 0.0] + vector(end))
        for name, placed in point_places.items():
            if placed.body == i:
                element.add_geom(name=f"pad_{name}", type=sphere, size=[PAD_RADIUS, 0.0, 0.0],
                                 pos=vector(placed.p), rgba=[0.85, 0.45, 0.2, 1.0])
        for child in children.get(i, []):
            add(child, element)

    for i in children.get(None, []):
        base = bodies[i].p
        if base[2] > 1e-9:   # drawn: a post from the floor to the arm's first joint
            world.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[2 * DRAWN_RADIUS, 0.0, 0.0],
                           fromto=vector([base[0], base[1], 0.0]) + vector(base), rgba=[0.4, 0.4, 0.45, 1.0])
        add(i, world)
    for r, (name, own) in enumerate(joints_of):
        if not own:
            rotor = world.add_body(name=name)
            _inertia(rotor, 0.1, [0.0] * 3, inertia=[number(true_inertia[r])] * 3)
            rotor.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0],
                            damping=number(sim.plant_viscous[r]), frictionloss=number(sim.plant_coulomb[r]))
    radius = _contact_radii(sim)
    shapes = {"sphere": sphere, "box": box, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER}
    for b, free in enumerate(sim.bodies):
        kind, size = _shape(free, radius[b])
        inertia = free.inertia or tuple(0.4 * free.mass * radius[b] ** 2 for _ in range(3))
        element = world.add_body(name=free.name, pos=vector(free.initial))
        _inertia(element, number(free.mass), [0.0] * 3, inertia=vector(inertia))
        if free.inertia is None:
            for axis, direction in zip("xyz", np.eye(3)):
                element.add_joint(name=f"{free.name}_{axis}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=direction)
        else:
            element.add_freejoint(name=free.name)
        element.add_geom(name=free.name, type=shapes[kind], size=(vector(size) + [0.0, 0.0])[:3],
                         rgba=[0.3, 0.55, 0.85, 1.0])
    for chain in ir.chains:
        for joint in chain.joints:
            name = f"{joint.name}_{chain.arm}"
            if joint.type == "fixed" or name in own_motor:
                continue
            tendon = spec.add_tendon(name=f"couple_{name}")
            tendon.wrap_joint(name, 1.0)
            for r, c in enumerate(joint.coupling):
                if c:
                    tendon.wrap_joint(joints_of[r][0], number(-c))
            coupling = spec.add_equality(name=f"couple_{name}", type=mujoco.mjtEq.mjEQ_TENDON,
                                         name1=f"couple_{name}",
                                         solref=[number(COUPLING_TIME_STEPS * step), 1.0])
            coupling.data[:5] = [number(joint.offset), 0.0, 0.0, 0.0, 0.0]
    if any(spring.law == "hunt_crossley" for spring in sim.springs):
        spec.nuser_tendon = len(TISSUE_USER)
    for spring in sim.springs:
        coupling, offset = _linear_row(ir, spring.mode)   # linear: require_model checked
        tendon = spec.add_tendon(name=f"spring_{spring.name}")
        if spring.law == "hunt_crossley":
            # MuJoCo has no such spring: the tendon measures, and the C plant
            # pushes by the law in its user data (fmcc_mujoco_plant.c, tissue_push)
            tendon.userdata = [number(spring.stiffness), number(spring.damping), number(spring.exponent),
                               number(spring.rest - offset)]
        elif spring.one_sided:
            # the limit is mass-normalised as a contact is (CONTACT_IMPEDANCE),
            # on the tendon's mass through the motors' rotors
            mass = 1 / sum(c * c / true_inertia[r] for r, c in enumerate(coupling) if c)
            tendon.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            tendon.range = [number(spring.rest - offset), 1000000.0]
            tendon.solref_limit = [number(-spring.stiffness / mass), number(-spring.damping / mass)]
            tendon.solimp_limit = _solimp(CONTACT_IMPEDANCE)
        else:
            _leading(tendon, "stiffness", number(spring.stiffness))
            _leading(tendon, "damping", number(spring.damping))
            tendon.springlength = [number(spring.rest - offset)] * 2
        for r, c in enumerate(coupling):
            if c:
                tendon.wrap_joint(joints_of[r][0], number(c))
    for c in sim.contacts:
        # MuJoCo's contact is mass-normalised: its stiffness is an
        # acceleration per metre, on the contact's effective mass, which
        # is about the object's where the arms are heavier at the tips
        mass = sim.bodies[c.body].mass
        spec.add_pair(geomname1=f"pad_{c.point_name}", geomname2=sim.bodies[c.body].name, condim=4,
                      friction=vector([c.friction, c.friction, TORSION, 0.0, 0.0]),
                      solref=[number(-c.stiffness / mass), number(-c.damping / mass)],
                      solreffriction=[number(FRICTION_TIME_STEPS * step), 1.0], solimp=_solimp(CONTACT_IMPEDANCE))
    _surface_pairs(spec, ir, step)
    for r, motor in enumerate(ir.motors):
        # the true torque constant: the controller divides by its nominal one
        actuator = spec.add_actuator(name=motor.name, target=joints_of[r][0], trntype=mujoco.mjtTrn.mjTRN_JOINT,
                                     gear=[number(sim.plant_torque_constant[r]), 0.0, 0.0, 0.0, 0.0, 0.0])
        actuator.set_to_motor()
    return spec


def mjcf(ir: SystemIR, preamble: str = "") -> str:
    """The MJCF text of the spec's plant (:func:`model_spec`, MuJoCo's
    writer); ``preamble`` becomes its first comment. A model MuJoCo's
    compiler refuses (two of its elements of one kind with one name: a
    free body named as a chain's body) is a SpecError at the simulation
    section, with MuJoCo's reason."""
    try:
        # MjSpec checks a name as the element is added, the rest as to_xml compiles
        return model_spec(ir, preamble).to_xml()
    except SpecError:
        raise                             # the spec's own (a ValueError too)
    except ValueError as refused:
        reason = str(refused).strip().splitlines()[0].removeprefix("Error: ")
        raise SpecError(("simulation",), f"MuJoCo refuses the plant's model: {reason} "
                        "(the model's names are the spec's: docs/mujoco.md)") from None


def _turn_z_to(direction) -> np.ndarray:
    """A rotation whose third column is the unit ``direction`` (a plane's or
    a cylinder's z axis, in MuJoCo's geoms)."""
    z = np.asarray(direction, dtype=float)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _surface_geoms(world, sim) -> None:
    """Each surface as a world geom, shrunk by the pads' radius (as an
    object's geom is) so that a pad touches it where its point reaches the
    spec's surface, as fmcc's contact starts."""
    import mujoco
    brown = [0.6, 0.45, 0.3, 1.0]
    for surface in sim.surfaces:
        name = f"surface_{surface.name}"
        if surface.shape == "plane":   # drawn 1 m square; MuJoCo's plane is infinite
            n = np.array(surface.normal)
            world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_PLANE,
                           pos=vector(np.array(surface.position) - PAD_RADIUS * n),
                           quat=quaternion(_turn_z_to(n)), size=[0.5, 0.5, 0.01], rgba=[0.6, 0.45, 0.3, 0.6])
        elif surface.shape == "box":
            world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=vector(surface.position),
                           quat=quaternion(np.reshape(surface.rotation, (3, 3))),
                           size=vector(np.array(surface.half_sizes) - PAD_RADIUS), rgba=brown)
        else:
            world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CYLINDER, pos=vector(surface.position),
                           quat=quaternion(_turn_z_to(surface.axis)),
                           size=vector([surface.radius - PAD_RADIUS, surface.half_height - PAD_RADIUS, 0.0]),
                           rgba=brown)


def surface_mass(ir: SystemIR, surface, nodes) -> float:
    """The arm's effective mass at a surface's point along its normal,
    1/(nᵀ J M⁻¹ Jᵀ n) with fmcc's M(q) and the point's Jacobian J at the
    initial configuration: the mass the writer normalises the contact's
    stiffness by (CONTACT_IMPEDANCE). MuJoCo's own (body_invweight0, of the
    point's body, at qpos0) it cannot state: the spec's N/m holds to their
    ratio (docs/mujoco.md, "Surfaces")."""
    q, dq = ca.SX.sym("q", ir.M), ca.SX.sym("dq", ir.M)
    env, _ = arm_coordinates(ir, q)
    mass, _, _ = link_dynamics(ir, q, dq, env)
    point = ca.vertcat(*[expr.to_casadi(node, env) for node in nodes])
    _, normal = surface_distance(surface, point)
    row = ca.mtimes(normal.T, ca.jacobian(point, q))
    inverse = ca.Function("inverse_mass", [q], [ca.mtimes([row, ca.inv(mass), row.T])])
    return 1.0 / float(inverse(np.asarray(ir.simulation.initial_q_r, dtype=float)))


def _surface_pairs(spec, ir: SystemIR, step: float) -> None:
    """A contact pair per surface and pad: the spec's stiffness and damping
    per unit of the arm's effective mass there (:func:`surface_mass`), the
    spec's Coulomb coefficient, friction held stiff as the pads' is."""
    sim = ir.simulation
    # an arm's pad, or a free body's sphere (its geom less the pad's radius,
    # the surface's less it too: a margin of both radii, so that the force
    # starts where the sphere reaches the spec's surface), on its own mass
    touching = [(f"pad_{name}", surface, surface_mass(ir, surface, nodes), 0.0)
                for surface, name, nodes in surface_pairs(sim)]
    touching += [(sim.bodies[b].name, surface, sim.bodies[b].mass, number(2 * PAD_RADIUS))
                 for surface, b, _ in surface_bodies(sim)]
    for geom, surface, mass, margin in touching:
        mu = max(surface.friction, 1e-9)   # MuJoCo wants it positive; condim 1 ignores it
        spec.add_pair(geomname1=geom, geomname2=f"surface_{surface.name}", margin=margin,
                      condim=3 if surface.friction > 0 else 1, friction=vector([mu, mu, TORSION, 0.0, 0.0]),
                      solref=[number(-surface.stiffness / mass), number(-surface.damping / mass)],
                      solimp=_solimp(CONTACT_IMPEDANCE))


def _inertial(element, ir: SystemIR, own: list[int], places: list[Placed]) -> None:
    """One body's inertia: its links' masses (the plant's factor applied),
    the centre of mass, and the inertia about it (point masses and tensors
    by the parallel-axis theorem), as a full tensor."""
    factor = ir.simulation.link_mass_factor
    masses = np.array([ir.links[k].mass * factor for k in own])
    centres = np.array([places[k].p for k in own])
    mass = masses.sum()
    centre = masses @ centres / mass
    inertia = np.zeros((3, 3))
    for k, m, c in zip(own, masses, centres):
        link = ir.links[k]
        if link.inertia is not None and places[k].R is not None:
            R = places[k].R
            inertia += factor * R @ np.reshape(link.inertia, (3, 3)) @ R.T
        d = c - centre
        inertia += m * (d @ d * np.eye(3) - np.outer(d, d))
    # a point mass alone has no inertia; MuJoCo needs a positive one
    inertia += np.eye(3) * 1e-9
    _inertia(element, number(mass), vector(centre), full=vector([inertia[0, 0], inertia[1, 1], inertia[2, 2],
                                                               inertia[0, 1], inertia[0, 2], inertia[1, 2]]))


def _inertia(element, mass: float, centre, inertia=None, full=None) -> None:
    """A body's explicit inertial: its mass, centre of mass and diagonal or
    full inertia tensor, in the body's frame (the inertial's frame is set
    too: MjSpec gives it the body's pose where left unset)."""
    element.explicitinertial = True
    element.mass, element.ipos, element.iquat = mass, centre, [1.0, 0.0, 0.0, 0.0]
    if full is not None:
        element.fullinertia = full
    else:
        element.inertia = inertia
