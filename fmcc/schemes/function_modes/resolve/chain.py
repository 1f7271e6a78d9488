"""An arm's bodies as a serial chain of joints, for the MuJoCo plant
(docs/mujoco.md): a URDF arm's from its URDF, a hand-written arm's from its
``chain:`` block. Each movable joint's angle is an expression over the
system's virtual motors (a URDF joint's is its own virtual motor); origins,
axes and the placement are numbers, the constants and parameters inlined."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import sympy as sp

from fmcc.errors import SpecPath
from fmcc.robots import kinematics
from fmcc.schemes.function_modes.spec import Chain
from fmcc.spec import expr


@dataclass(frozen=True)
class FlatJoint:
    name: str                               # the arm's own (URDF's or chain:'s)
    type: str                               # revolute | prismatic | fixed
    xyz: tuple[float, float, float]         # origin in the previous joint's frame
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    angle: expr.Node | None                 # over the global virtual motors
    path: SpecPath


@dataclass(frozen=True)
class FlatChain:
    arm: str
    placement: kinematics.Transform
    joints: tuple[FlatJoint, ...]
    path: SpecPath


def urdf_chain(arm: str, joints, placement: kinematics.Transform, variable: Callable[[str], str],
               path: SpecPath) -> FlatChain:
    """The URDF chain ``joints`` (base → tip, fixed ones included); a joint's
    angle is its virtual motor ``variable(joint)``; continuous is revolute."""
    flat = []
    for joint in joints:
        kind = "revolute" if joint.type == "continuous" else joint.type
        angle = None if kind == "fixed" else expr.Name(variable(joint.name))
        flat.append(FlatJoint(joint.name, kind, tuple(joint.xyz), tuple(joint.rpy), tuple(joint.axis),
                              angle, path))
    return FlatChain(arm, placement, tuple(flat), path)


def spec_chain(arm: str, chain: Chain, path: SpecPath, parse_angle: Callable[[object, SpecPath], expr.Node],
               value: Callable[[object, SpecPath], float]) -> FlatChain:
    """A ``chain:`` block; ``parse_angle`` parses an expression over the
    arm's virtual motors, ``value`` a constant one."""
    from fmcc.errors import SpecError
    triple = lambda values, where: tuple(value(v, where + (k,)) for k, v in enumerate(values))  # noqa: E731
    placement = kinematics.fixed(triple(chain.placement.xyz, path + ("placement", "xyz")),
                                 triple(chain.placement.rpy, path + ("placement", "rpy")))
    joints = []
    for k, joint in enumerate(chain.joints):
        where = path + ("joints", k)
        if joint.type == "fixed":
            if joint.angle is not None:
                raise SpecError(where + ("angle",), "a fixed joint has no angle")
            angle = None
        elif joint.angle is None:
            raise SpecError(where, f"a {joint.type} joint needs an angle (an expression of the "
                            "arm's virtual motors)")
        else:
            angle = parse_angle(joint.angle, where + ("angle",))
        axis = triple(joint.axis, where + ("axis",))
        if joint.type != "fixed" and sum(a * a for a in axis) < 1e-24:
            raise SpecError(where + ("axis",), "the axis is zero")
        joints.append(FlatJoint(joint.name, joint.type,
                                triple(joint.origin.xyz, where + ("origin", "xyz")),
                                triple(joint.origin.rpy, where + ("origin", "rpy")), axis, angle, where))
    return FlatChain(arm, placement, tuple(joints), path)


def virtual_symbols(v_names: tuple[str, ...]) -> tuple[sp.Symbol, ...]:
    """One SymPy symbol per virtual motor, in order."""
    return tuple(sp.Symbol(name) for name in v_names)


def motor_ratio(value: sp.Expr, symbols: tuple[sp.Symbol, ...],
                vTr: sp.ImmutableMatrix) -> tuple[tuple[float, ...], float] | None:
    """``value`` (over the virtual motors ``symbols``) as coupling · q_r +
    offset over the real motors (q_v = vTr q_r), exact until rounded once;
    None where it is not linear in the virtual motors."""
    row = [sp.diff(value, s) for s in symbols]
    if any(c.free_symbols for c in row):
        return None
    coupling = tuple(float(c) for c in sp.Matrix([row]) * vTr)
    return coupling, float(value.subs({s: 0 for s in symbols}))


