"""The frozen intermediate representation of a function-based system.

Coordinates are indexed per layer (paper 1, Fig. 4):

====== ======================================= =========
layer  what                                    size
====== ======================================= =========
r      real motors                             M
v      virtual motors (sum/differential pairs) M
a      arm coordinates (FK of v)               M
f      function coordinates (per role)         N = M
====== ======================================= =========

Exact constants (vTr, the fTa rows of the modes) are SymPy rationals; the
forward kinematics stays an expression AST so that each backend (CasADi for
code generation, SymPy for exact analysis, the NumPy reference) builds its own
form of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING

from fmcc.errors import SpecPath
from fmcc.schemes.function_modes.kinds import KINDS
from fmcc.spec.expr import Node

if TYPE_CHECKING:
    import sympy as sp

@dataclass(frozen=True)
class MotorIR:
    name: str
    index: int
    inertia: float          # J_n
    torque_constant: float  # K_tn
    current_limit: float
    viscous: float          # identified friction, removed by the RFOB
    coulomb: float
    max_speed: float = 0.0  # the sensor plausibility bound; 0: none
    #: FILE:LINE of the URDF <limit> whose effort gave current_limit; "" for the spec's
    current_source: str = ""
    #: the identified Coulomb's smoothing speed: coulomb·dq/√(dq² + v²); 0: sign(dq)
    coulomb_speed: float = 0.0


@dataclass(frozen=True)
class FunctionIR:
    """A task function: its kind, its mode (a row of fTa over the arm
    coordinates, exact), its controller's gains as the spec gives them and
    its default reference. The gains its controller runs with are the tune
    stage's (tune.py, ``Tuning.of``): a bandwidth becomes gains there."""
    name: str
    index: int
    kind: str
    mode: tuple[Fraction, ...]
    #: the gains given as K_p, K_v, K_f; empty when given by bandwidth
    given_gains: tuple[tuple[str, float], ...]
    reference: float
    path: SpecPath
    unit: str = ""
    #: the gains as given by bandwidth (``bandwidth_hz``, ``damping``, …),
    #: or None: given as K_p, K_v, K_f (docs/stability.md)
    bandwidth: tuple[tuple[str, float], ...] | None = None

    @property
    def latched(self) -> bool:
        """Whether its reference is the mode's position when the role starts."""
        return KINDS[self.kind].latched


@dataclass(frozen=True)
class LimitIR:
    """A performance-limit function (Section III-C, eqs. 12–14)."""
    name: str
    index: int
    kind: str               # motor_velocity | virtual_position | arm_position
    target: str
    target_index: int       # index in layer r, v or a according to kind
    lower: float
    upper: float
    priority: int
    K_p: float              # 0 for velocity limits
    K_v: float
    tolerance: float
    path: SpecPath
    #: how far outside a bound release is allowed and re-engagement waits,
    #: in the limit's units (Numerics.release_band times upper − lower)
    release_band: float = 0.0
    #: FILE:LINE of the URDF <limit> it was read from; "" for the spec's own
    source: str = ""
    #: for a motor_velocity limit, the index of the position limit on the
    #: same coordinate (its row a constant multiple of this one's, e_k), whose
    #: hold implies this one's where both engage; -1: none
    #: (docs/design-choices.md, "A position and a velocity limit on one joint")
    held_by: int = -1


@dataclass(frozen=True)
class RoleIR:
    """A system role: function indices ordered from priority 1 (highest)."""
    name: str
    index: int
    functions: tuple[int, ...]
    priorities: tuple[int, ...]
    path: SpecPath


@dataclass(frozen=True)
class ObserversIR:
    dob_enabled: bool
    G_dis: float
    G_f: float
    G_v: float
    #: gravity the RFOB removes from the links' weight (0: none)
    gravity: float = 0.0


@dataclass(frozen=True)
class SpringIR:
    name: str
    mode: tuple[Fraction, ...]
    rest: float
    stiffness: float
    damping: float
    one_sided: bool
    #: "linear", or "hunt_crossley" (a soft tissue: the push δⁿ (k + λ δ̇))
    law: str = "linear"
    exponent: float = 1.0


@dataclass(frozen=True)
class CheckIR:
    kind: str               # force | position
    function: int
    start: float
    stop: float
    tolerance: float


@dataclass(frozen=True)
class LinkIR:
    """A link moved by the arms: its mass at position (x, y, z) over
    ``v_names`` and, for a URDF link, its rotation in the world (9 entries,
    row-major) and its inertia tensor about the centre in its own frame
    (row-major, kg·m²); a point mass without them."""
    name: str
    mass: float
    position: tuple[Node, Node, Node]
    rotation: tuple[Node, ...] | None = None
    inertia: tuple[float, ...] | None = None
    #: (virtual motor, world axis) of each revolute joint that turns it: its
    #: angular velocity is Σ axis · q̇_v over them
    axes: tuple[tuple[str, tuple[Node, ...]], ...] = ()


@dataclass(frozen=True)
class BodyIR:
    """A free body: position x, y, z and, when it has an inertia, a rotation
    vector (small rotations)."""
    name: str
    mass: float
    initial: tuple[float, float, float]
    inertia: tuple[float, float, float] | None = None
    #: the MuJoCo plant's shape (models.Shape): type and MuJoCo's sizes
    shape: tuple[str, tuple[float, ...]] | None = None

    @property
    def size(self) -> int:
        return 3 if self.inertia is None else 6


@dataclass(frozen=True)
class ContactIR:
    """A sticking contact spring between an arm point and a body's surface."""
    point: tuple[Node, Node, Node]     # over ``v_names``
    body: int
    normal: tuple[float, float, float]
    radius: float
    stiffness: float
    damping: float
    #: the arm point's name, and the MuJoCo plant's friction coefficient
    point_name: str = ""
    friction: float = 1.0


@dataclass(frozen=True)
class SurfaceIR:
    """A fixed surface in the world and the arm points it pushes (spec.py's
    ``Surface``): a plane (``normal``, unit, outward), a box (``half_sizes``,
    ``rotation`` its frame's axes as columns, row-major) or a cylinder
    (``radius``, ``half_height``, unit ``axis``) about ``position``."""
    name: str
    shape: str                              # plane | box | cylinder
    position: tuple[float, float, float]
    stiffness: float
    damping: float
    friction: float
    #: (the point's name, its x, y, z over ``v_names``)
    points: tuple[tuple[str, tuple[Node, Node, Node]], ...]
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    half_sizes: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    radius: float = 0.0
    half_height: float = 0.0
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    #: (free body, its sphere's radius): the free bodies it holds up
    bodies: tuple[tuple[int, float], ...] = ()


@dataclass(frozen=True)
class ChainJointIR:
    """A joint of an arm's chain for the MuJoCo plant (resolve/chain.py): its
    origin in the previous joint's frame, its axis, and its angle as
    ``coupling · q_r + offset`` (a fixed ratio to the real motors)."""
    name: str
    type: str                               # revolute | prismatic | fixed
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    coupling: tuple[float, ...] = ()        # over r_names; () for a fixed joint
    offset: float = 0.0


@dataclass(frozen=True)
class ChainIR:
    """An arm's bodies: the placement of its first joint's frame in the
    world (rotation rows, translation) and its joints, base to tip."""
    arm: str
    R: tuple[tuple[float, float, float], ...]
    p: tuple[float, float, float]
    joints: tuple[ChainJointIR, ...]


@dataclass(frozen=True)
class SimulationIR:
    duration: float
    substeps: int
    initial_q_r: tuple[float, ...]
    plant_inertia: tuple[float, ...]
    plant_viscous: tuple[float, ...]
    plant_coulomb: tuple[float, ...]
    coulomb_smoothing: float
    springs: tuple[SpringIR, ...]
    external_forces: tuple[tuple[int, Node], ...]   # (arm coordinate, f(t))
    references: tuple[Node | None, ...]             # per function, f(t)
    role_schedule: tuple[tuple[float, int], ...]
    checks: tuple[CheckIR, ...]
    engaged_limits: tuple[int, ...]
    gravity: float = 0.0
    link_mass_factor: float = 1.0
    bodies: tuple[BodyIR, ...] = ()
    contacts: tuple[ContactIR, ...] = ()
    body_forces: tuple[tuple[int, tuple[Node, Node, Node]], ...] = ()   # (body, f(t))
    interference: tuple[tuple[int, float], ...] = ()   # (role, largest ratio accepted)
    surfaces: tuple[SurfaceIR, ...] = ()
    #: the true torque constant K_t of each motor (the nominal K_tn unless
    #: the plant says otherwise): the plant's torque is K_t I
    plant_torque_constant: tuple[float, ...] = ()

    @property
    def plant_size(self) -> int:
        """Plant coordinates: the real motors, then each free body's."""
        return len(self.initial_q_r) + sum(b.size for b in self.bodies)

    def body_offset(self, index: int) -> int:
        """Where free body ``index``'s coordinates start in the plant state."""
        return len(self.initial_q_r) + sum(b.size for b in self.bodies[:index])

    @property
    def initial_plant(self) -> tuple[float, ...]:
        return self.initial_q_r + tuple(v for b in self.bodies
                                        for v in b.initial + (0.0,) * (b.size - 3))


@dataclass(frozen=True)
class BilateralIR:
    """One pair of a bilateral declaration (docs/bilateral.md): the master's
    and the slave's coordinates, and the indices of the two functions it was
    written out as."""
    name: str
    master: str
    slave: str
    #: the position function's index (the differential mode)
    position: int
    #: the force function's index (the common mode)
    force: int
    #: α and β of the modes α·x_m − x_s and x_m + β·x_s
    position_scale: float = 1.0
    force_scale: float = 1.0
    #: (start, stop) of the force-tracking window, s; None: not measured
    force_tracking: tuple[float, float] | None = None
    #: (start, stop, amplitude) of the free-motion window; None: not measured
    operationality: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class CommunicationIR:
    """The link between a bilateral system's two sides (docs/bilateral.md,
    "Delay"): each side's controller runs on its own motors' measurements
    and on what the other side sent ``samples`` samples before."""
    #: the round trip (s), as declared
    round_trip: float
    #: the delay each way, in samples (≥ 1)
    samples: int
    #: per real motor: 0 on the master's side, 1 on the slave's
    sites: tuple[int, ...]
    #: the declaration's ``delay`` (located errors)
    path: tuple = ()
    #: how many samples longer one message may take: each message's delay
    #: each way is drawn from samples … samples + jitter (reference/link.py)
    jitter: int = 0

    @property
    def longest(self) -> int:
        """The longest delay each way, in samples."""
        return self.samples + self.jitter


@dataclass(frozen=True)
class SystemIR:
    """A resolved function-based system (paper 1)."""
    name: str
    description: str
    sample_time: float
    motors: tuple[MotorIR, ...]
    r_names: tuple[str, ...]
    v_names: tuple[str, ...]
    a_names: tuple[str, ...]
    a_arms: tuple[str, ...]           # the arm each arm coordinate belongs to
    #: vTr, M×M, exact (eqs. 25–28): real → virtual motors
    vTr: sp.ImmutableMatrix
    #: forward kinematics: one AST per arm coordinate, over ``v_names``
    fk: tuple[Node, ...]
    functions: tuple[FunctionIR, ...]
    limits: tuple[LimitIR, ...]       # ordered by priority, 1 first
    roles: tuple[RoleIR, ...]
    observers: ObserversIR
    pivot_tolerance: float
    rank_tolerance: float
    nominal_q_v: tuple[float, ...]
    simulation: SimulationIR | None
    #: identified link masses of the arm types (RFOB gravity, plant)
    links: tuple[LinkIR, ...] = ()
    #: the fallback's pivot test (Numerics.fallback_tolerance)
    fallback_tolerance: float = 0.1
    #: the σ_min fTr must keep over the limited joints' box (Numerics.min_sigma)
    min_sigma: float = 1e-2
    #: the spec path of each arm coordinate's expression (for located errors)
    a_paths: tuple[SpecPath, ...] = ()
    #: the per-mode analysis (analysis/stability.py; Numerics)
    min_gain_margin_db: float = 6.0
    min_phase_margin_deg: float = 30.0
    contact_stiffness: float | None = None
    #: the files read besides the spec (URDFs): the engine's cache entry
    #: records their hashes and is rebuilt when one changes
    sources: tuple[str, ...] = ()
    #: the arms' chains for the MuJoCo plant (URDF arms, and arms with a
    #: ``chain:`` block), in the arms' order
    chains: tuple[ChainIR, ...] = ()
    #: the sensitivity peak at the plant's input every mode must keep below (Numerics)
    max_sensitivity: float = 2.0
    #: the bilateral declarations' pairs, in their order (resolve/bilateral.py)
    bilateral: tuple[BilateralIR, ...] = ()
    #: the delayed link between a bilateral system's two sides; None: one
    #: controller sees both sides at once
    communication: CommunicationIR | None = None

    @property
    def M(self) -> int:
        return len(self.r_names)

    @property
    def fTa_all(self) -> sp.ImmutableMatrix:
        """The rows of fTa of every declared task function (F×M, exact)."""
        import sympy as sp  # here, not at import: fmcc simulate's warm run loads no SymPy
        return sp.ImmutableMatrix([[sp.Rational(c.numerator, c.denominator) for c in f.mode]
                                   for f in self.functions])

    @property
    def nominal_q_r(self) -> tuple[float, ...]:
        """The nominal configuration in real motor coordinates, vTr⁻¹ q_v."""
        import sympy as sp
        q = self.vTr.inv() * sp.Matrix(self.nominal_q_v)
        return tuple(float(x) for x in q)
