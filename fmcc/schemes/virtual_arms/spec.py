"""Pydantic models of a virtual-arm spec (``scheme: virtual_arms``).

The second paper's scheme (Tsuji, Nakayama, Ito): a planar serial manipulator
of ``m`` links, ``n`` virtual arms whose end points sit on its joints or links,
each a subsystem computing its own joint torque τⁱ (eqs. 8–10). Shapes, types
and ranges are checked here; sizes that depend on other fields (``B`` has one
entry per joint, an attachment names an existing link) are checked by
:mod:`fmcc.schemes.virtual_arms.resolve.resolve` with the same located errors.

Units are SI: metres, kilograms, kg·m², radians, seconds.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from fmcc.spec.types import (Expression, Flag, Name, NonNegative, NotBool, Positive, Real,
                              SampleTime, Strict)

Index = Annotated[int, NotBool, Field(ge=1, le=64)]


class Link(Strict):
    """One link of the planar arm (Tables 1 and 2). ``center_of_mass`` is the
    distance of the link's centre of mass from its proximal joint, ``inertia``
    the moment of inertia about that centre of mass."""
    name: Name
    length: Positive
    mass: Positive
    center_of_mass: NonNegative
    inertia: Positive


class Attachment(Strict):
    """Where a virtual arm's end point sits: on joint ``joint`` (joint k is
    the proximal end of link k, joint 1 the base), or on link ``link`` at
    ``fraction`` of its length from its proximal joint (1.0 = its distal end;
    ``link: m`` with fraction 1 is the actual arm's end-effector)."""
    joint: Index | None = None
    link: Index | None = None
    fraction: Annotated[float, NotBool, Field(ge=0, le=1, allow_inf_nan=False)] = 1.0

    @model_validator(mode="after")
    def _one_place(self):
        if (self.joint is None) == (self.link is None):
            raise ValueError("an attachment names exactly one of 'joint' or 'link'")
        if self.joint is not None and "fraction" in self.model_fields_set:
            raise ValueError("'fraction' applies to 'link' attachments only")
        return self


class VirtualArm(Strict):
    """Subsystem i: its end point, desired position X_v^{i*} (eq. 7; two
    expressions of time ``t``, constant or a trajectory), the diagonal of Wⁱ
    (eq. 10, N/m), the diagonal of Bⁱ (eq. 9, N·m·s/rad, one entry per joint)
    and its priority weight wⁱ (eq. 5), which scales Wⁱ and Bⁱ."""
    name: Name
    attach: Attachment
    desired: list[Expression] = Field(min_length=2, max_length=2)
    W: list[Positive] = Field(min_length=2, max_length=2)
    B: list[Positive] = Field(min_length=1, max_length=64)
    priority: Positive = 1.0


class Potential(Strict):
    """The potential function Q(θ) > 0 (eq. 6): ``none`` is Q1 = ε (eq. 25),
    ``joint_displacement`` Q2 = ½|θ(0) − θ|² + ε (eq. 26), ``manipulability``
    Q3 = √det(J Jᵀ) + ε of arm ``arm`` (eq. 27, maximised by default),
    ``expression`` an expression of q1 … qm plus ε."""
    kind: Literal["none", "joint_displacement", "manipulability", "expression"] = "none"
    epsilon: Positive = 1.0
    #: True: the sign of ∂Q/∂θ in eq. 9 is changed, so Q is maximised
    maximise: Flag | None = None
    #: the virtual arm whose Jacobian defines the manipulability (default: the
    #: arm attached at the end-effector)
    arm: Name | None = None
    #: θ(0) of eq. 26 (default: the initial posture)
    reference: list[Real] | None = None
    expression: Expression | None = None


class LambdaDynamics(Strict):
    """λ = g(s) = g_max / (1 + e^(−s)) (eqs. 17–18), s(0) = s0 and
    ṡ = −α|δ| / (Q g′(s)) (eq. 19). With ``alpha_scaled_by_gprime`` α is
    ``alpha``·g′(s), as Section 4.2 sets α = 10⁻⁷ g′(s)."""
    g_max: Positive = 50.0
    s0: Real = 0.1
    alpha: NonNegative = 0.0
    alpha_scaled_by_gprime: Flag = False


class Initial(Strict):
    """θ(0) and θ̇(0) (rad, rad/s), one entry per joint; θ̇(0) defaults to 0."""
    q: list[Real] = Field(min_length=1, max_length=64)
    dq: list[Real] | None = None


class Simulation(Strict):
    """Fixed-step RK4 integration of the closed loop (eqs. 4, 8–10, 19)."""
    duration: Positive
    step: Annotated[SampleTime, Field(le=0.1)] = 1e-3
    #: every how many steps a sample is kept for the trajectory and plots
    record_every: Annotated[int, NotBool, Field(ge=1, le=100_000)] = 10
    #: convergence: |θ̇| and every virtual end point's speed below this at the end
    settle_speed: Positive = 1e-3


class Numerics(Strict):
    """Relative tolerance of the rank test of J_v (singular values below
    ``rank_tolerance``·σ_max count as zero)."""
    rank_tolerance: Positive = 1e-6


class VarmSpec(Strict):
    """A whole virtual-arm spec file."""
    fmcc: Annotated[Literal[1], NotBool]
    scheme: Literal["virtual_arms"]
    name: Name
    description: str = ""
    #: gravitational acceleration along −y (m/s²); 0 switches gravity off
    gravity: NonNegative = 0.0
    links: list[Link] = Field(min_length=1, max_length=64)
    virtual_arms: list[VirtualArm] = Field(min_length=1, max_length=64)
    potential: Potential = Potential()
    lambda_dynamics: LambdaDynamics = LambdaDynamics()
    initial: Initial
    simulation: Simulation
    numerics: Numerics = Numerics()
