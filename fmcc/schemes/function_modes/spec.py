"""Pydantic models of the spec format (version 1).

Every model forbids unknown keys. These models check shapes, types and ranges;
cross-references (a name used before it is declared, a mode over unknown
coordinates) are checked when the spec is resolved into the IR
(:mod:`fmcc.schemes.function_modes.resolve.resolve`), where the same located errors are raised.

Units are SI throughout: a "position" is in metres or radians according to
the coordinate, an "inertia" in kg or kg·m², a force in N or N·m.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Discriminator, Field, Tag, model_validator

from fmcc.spec.types import (Expression, Flag, Name, NonNegative, NotBool, Positive, Priority, Real,
                             SampleTime, Strict)


# --- actuators -------------------------------------------------------------

class FrictionModel(Strict):
    """Identified friction, subtracted by the reaction-force observer inside
    its filter: viscous·dq + coulomb·dq/√(dq² + coulomb_speed²), which is
    coulomb·sign(dq) when ``coulomb_speed`` is 0 (docs/runtime.md, "The
    observers")."""
    viscous: NonNegative = 0.0
    coulomb: NonNegative = 0.0
    #: the speed (rad/s or m/s) below which the identified Coulomb friction
    #: fades out: a motor at rest, whose measured speed is encoder noise and
    #: whose true friction is static, is not compensated by ±coulomb
    coulomb_speed: NonNegative = 0.0


class MotorData(Strict):
    """A real motor's data: ``inertia`` is J_n, ``torque_constant`` K_tn.
    A URDF arm gives it to every joint (``urdf.motor``: URDF has no rotor
    inertia nor torque constant)."""
    inertia: Positive
    torque_constant: Positive
    current_limit: Positive
    friction: FrictionModel = FrictionModel()
    #: the fastest the motor can move (rad/s or m/s); when given, the step
    #: rejects a measurement further than max_speed * sample_time per sample
    #: from the last accepted one (status IMPLAUSIBLE_INPUT, docs/hardening.md)
    max_speed: Positive | None = None


class Motor(MotorData):
    """A real motor (layer r)."""
    name: Name


class TwinDrive(Strict):
    """Two real motors through a differential: virtual sum and differential
    motors ``sum = R + L``, ``diff = R - L`` (H2, eq. 28)."""
    name: Name
    motors: tuple[Name, Name]
    sum: Name
    diff: Name


Vector3 = Annotated[list[Expression], Field(min_length=3, max_length=3)]


class Pose(Strict):
    """A rigid placement: a translation ``xyz`` (m) and URDF's fixed-axis
    ``rpy`` (rad, R = Rz(yaw)·Ry(pitch)·Rx(roll)); expressions of the
    constants and of the arm type's parameters."""
    xyz: Vector3 = [0.0, 0.0, 0.0]
    rpy: Vector3 = [0.0, 0.0, 0.0]


class TipFrame(Pose):
    """A frame fixed in a URDF link, offset from the link's own frame."""
    link: str = Field(min_length=1)


class UrdfMotorData(MotorData):
    """The data every joint's motor of a URDF arm gets. Without
    ``current_limit`` each joint's is its URDF effort / ``torque_constant``
    (``limits.effort``); given, it is every joint's."""
    current_limit: Positive | None = None


class UrdfPositionGains(Strict):
    K_p: Positive = 100.0
    K_v: Positive = 20.0


class UrdfVelocityGains(Strict):
    K_v: Positive = 20.0


class UrdfLimitGains(Strict):
    """The gains of the limits made from the URDF, which has none:
    critically damped at 10 rad/s by default (docs/robots.md)."""
    position: UrdfPositionGains = UrdfPositionGains()
    velocity: UrdfVelocityGains = UrdfVelocityGains()


class UrdfLimits(Strict):
    """Which of the URDF's joint limits become the spec's (docs/robots.md,
    "Limits from the URDF"): ``position`` → a virtual_position limit
    JOINT_position on each revolute or prismatic joint, ``velocity`` → a
    motor_velocity limit JOINT_velocity in ±velocity (opt-in), ``effort`` → the
    motor's current_limit (effort / torque_constant). ``exclude`` names
    limits (JOINT_position, JOINT_velocity, in the block's own joint names)
    to leave out. A limit of the spec's ``limits:`` on the same kind and
    target replaces the URDF's."""
    position: Flag = True
    #: off by default; engaged with the joint's position limit, a velocity
    #: limit shares that one's slot and hold (docs/design-choices.md)
    velocity: Flag = False
    effort: Flag = True
    exclude: list[Name] = []
    gains: UrdfLimitGains = UrdfLimitGains()
    tolerance: NonNegative = 0.0


class Urdf(Strict):
    """An arm described by URDF (docs/robots.md): the chain from link
    ``base`` to link ``tip`` (or a frame fixed in a link) of the URDF at
    ``file`` (a path relative to the spec, or ``package://NAME/PATH``),
    placed in the world by ``placement``. Its movable joints are the arm's
    motors, named after them; its coordinates may use the joint variables
    and the tip's pose: tip_x, tip_y, tip_z (m, world frame) and tip_roll,
    tip_pitch, tip_yaw, the ZYX Euler angles of the tip's orientation seen
    from ``orientation_reference`` (rpy, world frame; singular where
    tip_pitch = ±π/2)."""
    file: str = Field(min_length=1)
    base: str = Field(min_length=1)
    tip: Annotated[str, Field(min_length=1)] | TipFrame
    placement: Pose = Pose()
    orientation_reference: Vector3 = [0.0, 0.0, 0.0]
    motor: UrdfMotorData
    limits: UrdfLimits = UrdfLimits()
    #: the chain's links' masses from their <inertial>, as point masses at
    #: their centres of mass, for the simulated plant and the gravity
    #: observer, as the type's own ``links:`` are (docs/robots.md)
    masses: bool = True


class ChainJoint(Strict):
    """One joint of a hand-written arm's kinematic tree (:class:`Chain`): at
    ``origin`` in the frame of the joint before it (or of the chain's
    placement), turning (``revolute``) or sliding (``prismatic``) along
    ``axis`` by ``angle``, a linear combination of the arm's virtual motors
    (``q3 - q2``: a parallelogram's forearm); ``fixed`` only places a frame."""
    name: Name
    type: Literal["revolute", "prismatic", "fixed"]
    origin: Pose = Pose()
    axis: Vector3 = [0.0, 0.0, 1.0]
    angle: Expression | None = None


class Chain(Strict):
    """A hand-written arm's bodies as a serial chain, for the MuJoCo plant
    (docs/mujoco.md): the arm's links and points are placed in its bodies
    by where the spec's expressions put them, and must stay fixed there
    (fmcc checks it). A URDF arm's chain is its URDF's."""
    placement: Pose = Pose()
    joints: list[ChainJoint] = Field(min_length=1)


class Arm(Strict):
    """A robot or arm: named arm coordinates (layer a) as expressions of the
    virtual motor coordinates (forward kinematics). With ``urdf`` its motors
    come from the URDF chain (declared at the top level under the joints'
    names) and its coordinates may use the tip's pose (:class:`Urdf`)."""
    name: Name
    coordinates: dict[Name, Expression] = Field(min_length=1)
    urdf: Urdf | None = None
    chain: Chain | None = None


class Link(Strict):
    """A link's identified mass, as a point at its centre: its position as
    expressions of the arm's virtual motors. The RFOB may remove its gravity;
    the simulated plant moves it (configuration-dependent inertia, gravity)."""
    name: Name
    mass: Positive
    position: Vector3


class ArmType(Strict):
    """An arm declared once and instanced several times (``arms: [{name,
    type, parameters}]``). Its motors, twin drives, virtual motors, arm
    coordinates, points and links have local names; an instance named ``A``
    turns ``R1`` into ``R1_A``. ``virtual_order`` fixes the order of its
    virtual motors (the permutation vSr of eq. 27); ``parameters`` are the
    per-instance constants its expressions may use."""
    name: Name
    parameters: list[Name] = []
    #: with ``urdf``, the joints' motors come from it (a motor listed here
    #: under a joint's name replaces that joint's); otherwise at least one
    motors: list[Motor] = []
    urdf: Urdf | None = None
    twin_drives: list[TwinDrive] = []
    virtual_order: list[Name] | None = None
    coordinates: dict[Name, Expression] = Field(min_length=1)
    points: dict[Name, Vector3] = {}
    links: list[Link] = []
    chain: Chain | None = None


class ArmInstance(Strict):
    """One instance of an arm type."""
    name: Name
    type: Name
    parameters: dict[Name, Real] = {}


ArmEntry = Annotated[
    Union[Annotated[Arm, Tag("plain")], Annotated[ArmInstance, Tag("instance")]],
    Discriminator(lambda v: "instance" if isinstance(v, dict) and "type" in v else "plain"),
]


# --- functions ---------------------------------------------------------------

class PositionGains(Strict):
    K_p: Positive
    K_v: Positive


class SpringGains(Strict):
    K_p: Positive
    K_v: Positive
    K_f: Positive


class VelocityGains(Strict):
    K_v: Positive


class GraspGains(Strict):
    K_f: Positive
    K_v: Positive


class ForceGains(Strict):
    K_f: Positive
    K_v: NonNegative = 0.0


class Bandwidth(Strict):
    """Gains by the closed loop a function should have (docs/stability.md,
    "Gains from bandwidth"): its −3 dB bandwidth from the reference, in Hz,
    and the damping ratio of its second-order loop; for force kinds the
    force loop in contact (the mode's contact stiffness from the plant or
    ``numerics.contact_stiffness``)."""
    bandwidth_hz: Positive
    damping: Positive


class SpringBandwidth(Bandwidth):
    """A spring coupling's position loop by bandwidth; its compliance K_f/K_p
    through K_f, given."""
    K_f: Positive


class VelocityBandwidth(Strict):
    """A velocity loop by bandwidth: first order, K_v = 2π·bandwidth_hz."""
    bandwidth_hz: Positive


def _gains_or_bandwidth(gains: type, bandwidth: type):
    """Either form of a function's gains, told apart by ``bandwidth_hz``, so
    that a mistake is reported against the form the spec meant."""
    return Annotated[
        Union[Annotated[gains, Tag("gains")], Annotated[bandwidth, Tag("bandwidth")]],
        Discriminator(lambda v: "bandwidth" if isinstance(v, dict) and "bandwidth_hz" in v
                      or isinstance(v, (Bandwidth, VelocityBandwidth)) else "gains"),
    ]


class FunctionBase(Strict):
    name: Name
    #: a linear combination of arm coordinates, e.g. ``"x_A - x_B"`` (a row of fTa)
    mode: Expression
    description: str = ""
    #: the unit of the mode's position (m, rad, …); measurements compare
    #: modes of one unit only
    unit: str = ""


class RigidCoupling(FunctionBase):
    """Holds its mode where it was when the role started (reference latched)."""
    kind: Literal["rigid_coupling"]
    gains: _gains_or_bandwidth(PositionGains, Bandwidth)


class SpringCoupling(FunctionBase):
    """A virtual spring-damper about the latched position, yielding to force."""
    kind: Literal["spring_coupling"]
    gains: _gains_or_bandwidth(SpringGains, SpringBandwidth)


class PositionFunction(FunctionBase):
    """Tracks a position reference (``reference``, in the mode's unit)."""
    kind: Literal["position"]
    gains: _gains_or_bandwidth(PositionGains, Bandwidth)
    reference: Real = 0.0


class VelocityFunction(FunctionBase):
    """Holds a velocity (``reference``, per second)."""
    kind: Literal["velocity"]
    gains: _gains_or_bandwidth(VelocityGains, VelocityBandwidth)
    reference: Real = 0.0


class GraspingFunction(FunctionBase):
    """Squeezes with force ``reference`` along the mode, damped by K_v."""
    kind: Literal["grasping"]
    gains: _gains_or_bandwidth(GraspGains, Bandwidth)
    reference: Real = 0.0


class ForceFunction(FunctionBase):
    """Applies force ``reference`` along the mode."""
    kind: Literal["force"]
    gains: _gains_or_bandwidth(ForceGains, Bandwidth)
    reference: Real = 0.0


Function = Annotated[
    Union[RigidCoupling, SpringCoupling, PositionFunction, VelocityFunction,
          GraspingFunction, ForceFunction],
    Field(discriminator="kind"),
]


class BilateralPosition(Strict):
    """A bilateral pair's position function, on its differential mode."""
    gains: _gains_or_bandwidth(PositionGains, Bandwidth)


class BilateralForce(Strict):
    """A bilateral pair's force function, on its common mode."""
    gains: _gains_or_bandwidth(ForceGains, Bandwidth)


class BilateralWindow(Strict):
    """A window of the scenario, ``start`` to ``stop`` (s), in which a
    figure of the field is measured (docs/bilateral.md, "Figures")."""
    start: NonNegative
    stop: Positive


class OperationalityWindow(BilateralWindow):
    """A free-motion window; the operationality force is given for a motion
    of the master's coordinate of ``amplitude`` (the pair's unit) at 1 Hz."""
    amplitude: Positive = 0.01


class BilateralFigures(Strict):
    """Where the spec's scenario gives the frequency-domain figures: in
    contact with the operator's force carrying a 10 Hz tone
    (``force_tracking``), and in free motion with it carrying a 1 Hz tone
    (``operationality``)."""
    force_tracking: BilateralWindow | None = None
    operationality: OperationalityWindow | None = None


class Bilateral(Strict):
    """A master–slave system in short (docs/bilateral.md): for each pair of a
    master's and a slave's coordinate, a position function on the
    differential mode, α·x_m − x_s → 0 (α ``position_scale``), and a force
    function on the common mode, f_m + β·f_s → 0 (β ``force_scale``),
    written out as ``NAME_position_MASTER`` and ``NAME_force_MASTER``."""
    name: Name
    #: master coordinate: slave coordinate, in the order of the pairs
    pairs: Annotated[dict[Name, Name], Field(min_length=1, max_length=64)]
    position_scale: Positive = 1.0
    force_scale: Positive = 1.0
    #: the unit of the pairs' positions (m, rad, …)
    unit: str = ""
    position: BilateralPosition
    force: BilateralForce
    figures: BilateralFigures = BilateralFigures()
    #: the round trip (s) of the link between the master's side and the
    #: slave's, half each way, a whole number of samples each way (0: one
    #: controller sees both sides at once; docs/bilateral.md, "Delay")
    delay: NonNegative = 0.0
    #: how much longer than half the round trip one message may take (s,
    #: a whole number of samples): each message's delay each way is drawn
    #: from the delay to the delay plus this, so that messages come late and
    #: out of order; a side uses the newest that has arrived (docs/bilateral.md)
    delay_jitter: NonNegative = 0.0


# --- performance limits --------------------------------------------------------

class LimitGains(Strict):
    K_p: Positive | None = None
    K_v: Positive


class Limit(Strict):
    """A performance-limit function (Section III-C): on a real motor's velocity
    (eq. 12), a virtual motor's position (eq. 13) or an arm coordinate's
    position (eq. 14). ``priority`` orders limits among themselves; every limit
    ranks above every task function. ``tolerance`` is how far past its bound
    the closed-loop harness accepts the variable to go."""
    name: Name
    kind: Literal["motor_velocity", "virtual_position", "arm_position"]
    #: one target, or ``targets``: one limit per target, named NAME_TARGET,
    #: with consecutive priorities from ``priority`` in the list's order;
    #: priorities are kept as written, and another limit's inside that
    #: range is refused (docs/design-choices.md, "Performance limits")
    target: Name | None = None
    targets: list[Name] = []
    lower: Real
    upper: Real
    priority: Priority
    gains: LimitGains
    tolerance: NonNegative = 0.0


class Role(Strict):
    """A system role: its task functions and their priorities (1 highest)."""
    name: Name
    functions: dict[Name, Priority] = Field(min_length=1)


# --- observers and numerics ------------------------------------------------

class DisturbanceObserver(Strict):
    enabled: Flag = True
    cutoff: Positive


class CutoffOnly(Strict):
    cutoff: Positive


class ReactionForceObserver(Strict):
    """The RFOB at cutoff G_f. With ``gravity`` > 0 it also removes the
    gravity torque of the arm types' links (their identified masses), so that
    only forces from outside reach the functions."""
    cutoff: Positive
    gravity: NonNegative = 0.0


class Observers(Strict):
    """Cutoffs in rad/s: DOB (G_dis), reaction-force observer (G_f) and the
    pseudo-derivative that estimates velocity (G_v)."""
    disturbance: DisturbanceObserver
    reaction_force: ReactionForceObserver
    velocity: CutoffOnly


class Numerics(Strict):
    """``pivot_tolerance``: a solve fails when a pivot is smaller than this
    times the largest entry of its matrix (of its aTv block, structured).
    ``rank_tolerance``: relative singular-value threshold of the compile-time
    SVD rank where fTr depends on the configuration."""
    pivot_tolerance: Annotated[float, NotBool, Field(gt=0, lt=1)] = 1e-9
    #: a limit may take a function's place when the sine of the angle
    #: between its row and the span of the other rows exceeds this (5.7°):
    #: a conditioning test, so that a substitution commands at most ten
    #: times its error (docs/design-choices.md, "Linear algebra")
    fallback_tolerance: Annotated[float, NotBool, Field(gt=0, lt=1)] = 0.1
    rank_tolerance: Annotated[float, NotBool, Field(gt=0, lt=1)] = 1e-8
    #: the position limits must keep σ_min(fTr) above this over the limited
    #: joints' box (``fmcc check`` samples it)
    min_sigma: Annotated[float, NotBool, Field(gt=0)] = 1e-2
    #: every mode's loop at the sample time must keep these margins (fmcc
    #: check, docs/stability.md): 6 dB (the loop tolerates twice its gain) and
    #: 30 degrees (unmodelled lag: a sample and a half of delay at a crossover
    #: of a tenth of the Nyquist frequency), the classical bounds
    min_gain_margin_db: Annotated[float, NotBool, Field(ge=0, le=60)] = 6.0
    min_phase_margin_deg: Annotated[float, NotBool, Field(ge=0, le=90)] = 30.0
    #: every mode's loop broken at the plant's input (the current) must keep
    #: its sensitivity peak Ms at most this: Ms = 2 (6 dB) guarantees the
    #: mode stable for any true inertia from 0.5 to 1.5 times nominal
    #: (docs/stability.md, "Margins at the plant input")
    max_sensitivity: Annotated[float, NotBool, Field(gt=1, le=1e3)] = 2.0
    #: the contact stiffness (N/m or N m/rad of the mode) every
    #: force-controlled mode is analysed against besides free space; unset,
    #: each mode's own from the simulated plant's springs and contacts
    contact_stiffness: Annotated[float, NotBool, Field(gt=0, le=1e9)] | None = None
    #: a limit's release band, as a fraction of its bounds' width (upper −
    #: lower): an active limit releases when the task pulls its variable
    #: inward and the variable is at most this far outside its bound; a
    #: released variable outside its bound re-engages beyond the band, or
    #: when neither the task pulls it nor it moves inward (docs/design-choices.md,
    #: "Performance limits")
    release_band: Annotated[float, NotBool, Field(ge=0, lt=0.5)] = 1e-3


class Configuration(Strict):
    """The nominal configuration, by virtual motor; unnamed ones are 0."""
    nominal: dict[Name, Real] = {}


# --- simulation scenario (harness and `fmcc simulate`) -------------------------

class PlantMotor(Strict):
    """The true motor: inertia off nominal, viscous and Coulomb friction,
    and its torque constant (the nominal K_tn unless given): the torque
    is K_t I."""
    inertia: Positive
    viscous: NonNegative = 0.0
    coulomb: NonNegative = 0.0
    torque_constant: Positive | None = None


class Spring(Strict):
    """A spring-damper on a linear combination of arm coordinates; with
    ``one_sided`` it only pushes (a contact): force when ``mode < rest``.
    ``law: hunt_crossley`` makes it a soft tissue (Hunt and Crossley 1975):
    with δ = rest − mode the depth, the push is δⁿ (k + λ δ̇), n the
    ``exponent``, k the ``stiffness`` (N/mⁿ) and λ the ``damping``
    (N·s/mⁿ⁺¹): no force and no stiffness at the surface, stiffer the
    deeper, and a damping that grows with the depth, so that it neither
    jumps at the touch nor pulls as the tool leaves (docs/bilateral.md,
    "Soft tissue")."""
    name: Name
    mode: Expression
    rest: Real
    stiffness: Positive
    damping: NonNegative = 0.0
    one_sided: Flag = True
    law: Literal["linear", "hunt_crossley"] = "linear"
    exponent: Annotated[float, NotBool, Field(ge=1.0, le=3.0, allow_inf_nan=False)] = 1.5


class ExternalForce(Strict):
    """A force on an arm coordinate, as an expression of time ``t``."""
    coordinate: Name
    force: Expression


class Operator(Strict):
    """An operator's hand on an arm coordinate (a bilateral master's;
    docs/bilateral.md, "An operator's hand"): the hand's impedance, a
    stiffness and a damping to the ground, driven by a position ``intent``
    x_h(t), f = stiffness·(x_h(t) − x) − damping·ẋ, or by a ``force`` profile
    F(t) of the muscles, f = F(t) − stiffness·x − damping·ẋ. It is a
    two-sided spring and an external force of the plant (so free space
    keeps it: docs/stability.md, "Situations"); the hand's mass belongs to
    the master's true inertia (``plant.motors``)."""
    name: Name
    coordinate: Name
    stiffness: Positive
    damping: NonNegative = 0.0
    intent: Expression | None = None
    force: Expression | None = None

    @model_validator(mode="after")
    def _one_drive(self):
        if (self.intent is None) == (self.force is None):
            raise ValueError("an operator has either a position intent or a force profile: give one of "
                             "intent and force")
        return self


class PlantMotorDefaults(Strict):
    """The true motor for motors not listed in ``motors``: nominal inertia
    times ``inertia_factor``, nominal torque constant times
    ``torque_constant_factor``, and friction."""
    inertia_factor: Positive = 1.0
    viscous: NonNegative = 0.0
    coulomb: NonNegative = 0.0
    torque_constant_factor: Positive = 1.0


class Shape(Strict):
    """A free body's shape in the MuJoCo plant (docs/mujoco.md), centred on
    the body, in MuJoCo's sizes: a sphere's radius; a cylinder's radius and
    half-height (its axis along z); a box's three half-sizes (m)."""
    type: Literal["sphere", "cylinder", "box"]
    size: Annotated[list[Positive], Field(min_length=1, max_length=3)]

    @model_validator(mode="after")
    def _sizes(self):
        wanted = {"sphere": 1, "cylinder": 2, "box": 3}[self.type]
        if len(self.size) != wanted:
            raise ValueError(f"a {self.type} has {wanted} size{'s' if wanted > 1 else ''}, "
                             f"not {len(self.size)}")
        return self


class FreeBody(Strict):
    """A free body (an object the arms hold), pulled down by gravity: three
    plant coordinates x, y, z, and with ``inertia`` (principal moments about
    x, y, z) three more, a rotation vector, for small rotations. ``shape``
    is for the MuJoCo plant (fmcc's own has only the contacts' surface
    points); without it, a sphere of the contacts' largest radius."""
    name: Name
    mass: Positive
    initial: Annotated[list[Real], Field(min_length=3, max_length=3)]
    inertia: Annotated[list[Positive], Field(min_length=3, max_length=3)] | None = None
    shape: Shape | None = None


class Contact(Strict):
    """A contact spring between an arm's point (``tip_A``) and a free body's
    surface point ``body + radius·normal``. It acts while the point is pressed
    into the surface (along ``normal``) and then holds in every direction, as
    a sticking contact does."""
    point: Name
    body: Name
    normal: Vector3
    radius: NonNegative
    stiffness: Positive
    damping: NonNegative = 0.0
    #: the MuJoCo plant's sliding friction coefficient (docs/mujoco.md);
    #: fmcc's own contact sticks
    friction: Positive = 1.0


class Surface(Strict):
    """A fixed surface in the world (a table, a wall, a fixture: issue 28),
    touched by named points: arm points (``tip_A``, a URDF arm's tip) and
    free bodies of a sphere shape (touching at their centre less the
    radius), which it pushes out along its outward normal while inside, with
    ``stiffness`` and ``damping`` on the depth and Coulomb ``friction``
    along it (docs/mujoco.md, "Surfaces"). A ``plane`` through ``position``
    with outward ``normal`` (its solid side is behind it); a ``box`` of
    ``half_sizes`` about ``position``, turned by ``rotation`` (roll, pitch,
    yaw, rad); a ``cylinder`` of ``radius`` and ``half_height`` about
    ``position`` along ``axis``."""
    name: Name
    shape: Literal["plane", "box", "cylinder"]
    position: Vector3
    normal: Vector3 | None = None
    half_sizes: Annotated[list[Positive], Field(min_length=3, max_length=3)] | None = None
    rotation: Vector3 | None = None
    radius: Positive | None = None
    half_height: Positive | None = None
    axis: Vector3 | None = None
    stiffness: Positive
    damping: NonNegative = 0.0
    #: the Coulomb coefficient along the surface
    friction: NonNegative = 0.5
    points: Annotated[list[Name], Field(min_length=1)]

    @model_validator(mode="after")
    def _shape_fields(self):
        wanted = {"plane": {"normal"}, "box": {"half_sizes"}, "cylinder": {"radius", "half_height", "axis"}}
        allowed = {"plane": {"normal"}, "box": {"half_sizes", "rotation"},
                   "cylinder": {"radius", "half_height", "axis"}}
        given = {k for k in ("normal", "half_sizes", "rotation", "radius", "half_height", "axis")
                 if getattr(self, k) is not None}
        missing = sorted(wanted[self.shape] - given)
        if missing:
            raise ValueError(f"a {self.shape} needs {', '.join(missing)}")
        extra = sorted(given - allowed[self.shape])
        if extra:
            raise ValueError(f"a {self.shape} has no {', '.join(extra)}")
        return self


class BodyForce(Strict):
    """A force on a free body, three expressions of time ``t`` (x, y, z)."""
    body: Name
    force: Vector3


class Plant(Strict):
    motors: dict[Name, PlantMotor] = {}
    motor_defaults: PlantMotorDefaults = PlantMotorDefaults()
    gravity: NonNegative = 0.0
    springs: list[Spring] = []
    external_forces: list[ExternalForce] = []
    operators: list[Operator] = []
    free_bodies: list[FreeBody] = []
    contacts: list[Contact] = []
    surfaces: list[Surface] = []
    body_forces: list[BodyForce] = []
    #: the true link masses are the identified ones times this factor
    link_mass_factor: Positive = 1.0
    coulomb_smoothing: Positive = 1e-3


class RoleSwitch(Strict):
    at: NonNegative
    role: Name


class TrackingCheck(Strict):
    """The harness checks that a function's force (``kind: force``) or
    position (``kind: position``) stays within ``tolerance`` of its reference
    from time ``start`` to ``stop``."""
    kind: Literal["force", "position"]
    function: Name
    start: NonNegative
    stop: NonNegative | None = None
    tolerance: Positive


class Simulation(Strict):
    """The harness' scenario. ``interference`` bounds, per role, the
    interference ratio the harness accepts (see docs/design-choices.md)."""
    duration: Positive
    substeps: Annotated[int, NotBool, Field(ge=1, le=1000)] = 10
    initial: dict[Name, Real] = {}
    plant: Plant = Plant()
    references: dict[Name, Expression] = {}
    roles: list[RoleSwitch] = []
    checks: list[TrackingCheck] = []
    engaged_limits: list[Name] = []
    interference: dict[Name, Positive] = {}


class NormalParameters(Strict):
    mean: Real
    std: Positive
    #: truncated to [lower, upper] by rejection (both required: no
    #: unbounded factor reaches the plant)
    lower: Real
    upper: Real


class Distribution(Strict):
    """One of: ``uniform: [a, b]``; ``log_uniform: [a, b]`` (uniform in the
    logarithm, a > 0); ``normal: {mean, std, lower, upper}`` (truncated to
    [lower, upper]); ``choice: [v, ...]`` (each as likely)."""
    uniform: Annotated[list[Real], Field(min_length=2, max_length=2)] | None = None
    log_uniform: Annotated[list[Positive], Field(min_length=2, max_length=2)] | None = None
    normal: NormalParameters | None = None
    choice: Annotated[list[Real], Field(min_length=1, max_length=100)] | None = None

    @model_validator(mode="after")
    def _one(self):
        given = [k for k in ("uniform", "log_uniform", "normal", "choice") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("a distribution is one of uniform, log_uniform, normal, choice"
                             + (f", not {len(given)} of them" if given else ""))
        bounds = self.uniform or self.log_uniform
        if bounds is not None and not bounds[0] < bounds[1]:
            raise ValueError(f"{given[0]}: the lower bound must be below the upper")
        if self.normal is not None:
            n = self.normal
            if not n.lower < n.upper:
                raise ValueError("normal: lower must be below upper")
            if not n.lower <= n.mean <= n.upper:
                raise ValueError("normal: the mean must lie within [lower, upper]")
        return self

    def support(self) -> tuple[float, float]:
        """The smallest and largest value it draws."""
        if self.uniform is not None:
            return tuple(self.uniform)
        if self.log_uniform is not None:
            return tuple(self.log_uniform)
        if self.normal is not None:
            return self.normal.lower, self.normal.upper
        return min(self.choice), max(self.choice)


class Uncertainty(Strict):
    """What ``fmcc verify`` draws for each sample of a campaign
    (docs/verify.md), each from its own distribution. Factors multiply the
    simulation's true plant, except the motors' inertia and torque
    constant, which are factors on the nominal (identified) J_n and K_tn, so
    that a campaign can sample both sides of them (issue 29); the motors'
    are drawn per motor."""
    motor_inertia: Distribution | None = None      # factor on J_n, per motor
    viscous: Distribution | None = None            # factor, per motor
    coulomb: Distribution | None = None            # factor, per motor
    link_mass: Distribution | None = None          # factor on every link
    object_mass: Distribution | None = None        # factor on every free body
    contact_stiffness: Distribution | None = None  # factor on every contact and spring
    contact_damping: Distribution | None = None    # factor on their damping
    operator_force: Distribution | None = None     # factor on external and body forces
    position_noise: Distribution | None = None     # std of the position sensors (rad or m)
    current_noise: Distribution | None = None      # std of the current amplifiers (A)
    delay: Distribution | None = None              # samples between the step and the current
    jitter: Distribution | None = None             # per-sample period error, fraction of the sample time
    torque_constant: Distribution | None = None    # factor on K_tn, per motor


class Spec(Strict):
    """A whole spec file."""
    fmcc: Annotated[Literal[1], NotBool]
    #: the scheme (:mod:`fmcc.schemes`); a spec without the key is of this one
    scheme: Literal["function_modes"] = "function_modes"
    name: Name
    description: str = ""
    sample_time: Annotated[SampleTime, Field(le=1.0)]
    #: named numbers any expression may use
    constants: dict[Name, Real] = {}
    #: named modes, linear combinations of arm coordinates (rows of fTa) that
    #: functions may use, e.g. ``d1: d_A + d_B + d_C``
    modes: dict[Name, Expression] = {}
    motors: list[Motor] = Field(default=[], max_length=512)
    twin_drives: list[TwinDrive] = []
    arm_types: list[ArmType] = []
    arms: list[ArmEntry] = Field(min_length=1)
    #: at least one, here or written out from ``bilateral`` (scheme.py's expand)
    functions: list[Function] = []
    #: master–slave pairs in short (docs/bilateral.md)
    bilateral: list[Bilateral] = []
    limits: list[Limit] = []
    roles: list[Role] = Field(min_length=1)
    observers: Observers
    numerics: Numerics = Numerics()
    configuration: Configuration = Configuration()
    simulation: Simulation | None = None
    uncertainty: Uncertainty | None = None
