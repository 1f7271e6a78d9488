"""The frozen model of a virtual-arm system, resolved from its spec.

Indices are 0-based here (the spec's joints and links count from 1). A
virtual end point is a point on a link at a distance from that link's
proximal joint: joint k is link k at distance 0, so joint 1 is the fixed base.
"""

from __future__ import annotations

from dataclasses import dataclass

from fmcc.errors import SpecPath
from fmcc.spec.expr import Node


@dataclass(frozen=True)
class LinkIR:
    name: str
    length: float
    mass: float
    center_of_mass: float
    inertia: float


@dataclass(frozen=True)
class VirtualArmIR:
    """Subsystem i: end point on link ``link`` at ``distance`` (m) from its
    proximal joint; ``W`` and ``B`` are the diagonals of Wⁱ and Bⁱ of eqs. 9–10
    (already multiplied by the priority weight wⁱ of eq. 5)."""
    index: int
    name: str
    link: int
    distance: float
    desired: tuple[Node, Node]
    desired_constant: bool
    W: tuple[float, ...]
    B: tuple[float, ...]
    priority: float
    #: share of the gravity torque g(θ) this subsystem compensates (Σ = 1)
    gravity_share: float
    path: SpecPath


@dataclass(frozen=True)
class PotentialIR:
    """Q(θ) of eqs. 25–27. ``sign`` σ is +1 when Q is minimised and −1 when it
    is maximised (the sign of ∂Q/∂θ in eq. 9 changed, Section 4.1).
    ``ceiling`` Q̄ bounds a maximised Q from above (0 when minimised): H holds
    nλ(Q̄ + σQ) ≥ 0, so that eq. 19 unchanged (λ falls) keeps Ḣ ≤ 0."""
    kind: str
    epsilon: float
    sign: int
    ceiling: float
    arm: int | None
    reference: tuple[float, ...]
    expression: Node | None


@dataclass(frozen=True)
class VarmSystem:
    name: str
    description: str
    gravity: float
    links: tuple[LinkIR, ...]
    arms: tuple[VirtualArmIR, ...]
    potential: PotentialIR
    g_max: float
    s0: float
    alpha: float
    alpha_scaled_by_gprime: bool
    q0: tuple[float, ...]
    dq0: tuple[float, ...]
    duration: float
    step: float
    record_every: int
    settle_speed: float
    rank_tolerance: float

    @property
    def m(self) -> int:
        """Joints of the actual arm."""
        return len(self.links)

    @property
    def n(self) -> int:
        """Virtual arms (the actual arm counts as one when it is listed)."""
        return len(self.arms)

    #: dimension of the task space (planar)
    l: int = 2

    @property
    def tip_arm(self) -> int | None:
        """The virtual arm on the end-effector (link m at its full length), if any."""
        for arm in self.arms:
            if arm.link == self.m - 1 and arm.distance == self.links[-1].length:
                return arm.index
        return None

    @property
    def desired_constant(self) -> bool:
        return all(a.desired_constant for a in self.arms)


def joint_names(m: int) -> tuple[str, ...]:
    """q1 … qm: the names an expression potential may use."""
    return tuple(f"q{k + 1}" for k in range(m))
