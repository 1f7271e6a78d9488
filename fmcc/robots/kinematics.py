"""Forward kinematics of a serial URDF chain as expression ASTs.

The pose of the tip in the world is the product

    placement · Π_k (origin_k · motion_k(q_k)) · tip offset

of rigid transforms (rotation R, translation p), built here entry by entry
as :mod:`fmcc.spec.expr` ASTs over the joints' variable names, so that a
URDF arm reaches the IR in the same form as a hand-written one and every
backend (CasADi for the C, SymPy, the dual-number reference) reads it.

Why ASTs and not CasADi directly (docs/robots.md, "Route into the IR"): the
IR's forward kinematics is one AST per arm coordinate, read by the
derivation, the exact rank check, the reference and the plant; a second,
CasADi-only kind of arm would have to be taught to each of them. The cost
would be size — a product of seven transforms written out as a tree grows
as 3^7 — so the ASTs here are DAGs: each entry of each partial product is
one Python object, shared by the entries that use it, and the walkers of
:mod:`fmcc.spec.expr` visit a shared node once. Constants are folded while
building (a zero kills a product, a one disappears), which keeps axes along
x, y or z and zero origins free.

Every number here is a URDF number, a sum or product of such (IEEE, the
same on every machine), or one scalar libm ``cos``/``sin`` of a URDF angle
(docs/reproducibility.md: the same bits on every x86-64 glibc).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Union

from fmcc.robots.urdf import Joint, unit_axis
from fmcc.spec import expr

#: a scalar while building: a float constant or an AST
Scalar = Union[float, expr.Node]


def _node(value: Scalar) -> expr.Node:
    return expr.constant(value) if isinstance(value, float) else value


def add(a: Scalar, b: Scalar) -> Scalar:
    if isinstance(a, float) and isinstance(b, float):
        return a + b
    if isinstance(a, float) and a == 0.0:
        return b
    if isinstance(b, float) and b == 0.0:
        return a
    return expr.Binary("+", _node(a), _node(b))


def mul(a: Scalar, b: Scalar) -> Scalar:
    if isinstance(a, float) and isinstance(b, float):
        return a * b
    if isinstance(b, float):
        a, b = b, a
    if isinstance(a, float):
        if a == 0.0:
            return 0.0
        if a == 1.0:
            return b
        if a == -1.0:
            return expr.Unary("-", b)
    return expr.Binary("*", _node(a), _node(b))


def dot(row: list[Scalar], column: list[Scalar]) -> Scalar:
    total: Scalar = 0.0
    for a, b in zip(row, column):
        total = add(total, mul(a, b))
    return total


Matrix = list[list[Scalar]]


@dataclass(frozen=True)
class Transform:
    """A rigid transform: x ↦ R x + p."""
    R: tuple[tuple[Scalar, ...], ...]
    p: tuple[Scalar, ...]

    def then(self, other: "Transform") -> "Transform":
        """self · other (other's frame expressed in self's)."""
        R = tuple(tuple(dot(list(self.R[i]), [other.R[k][j] for k in range(3)]) for j in range(3))
                  for i in range(3))
        p = tuple(add(dot(list(self.R[i]), list(other.p)), self.p[i]) for i in range(3))
        return Transform(R, p)


IDENTITY = Transform(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)), (0.0, 0.0, 0.0))


def rpy_matrix(roll: float, pitch: float, yaw: float) -> tuple[tuple[float, ...], ...]:
    """URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw) · Ry(pitch) · Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def fixed(xyz, rpy) -> Transform:
    return Transform(rpy_matrix(*rpy), tuple(float(v) for v in xyz))


def _unit(axis) -> tuple[float, float, float]:
    """The unit axis; the reader refuses the axes this cannot scale."""
    return unit_axis(tuple(float(a) for a in axis))


def motion(joint: Joint, q: expr.Node) -> Transform:
    """The joint's own motion by its variable ``q`` about (along) its axis."""
    u = _unit(joint.axis)
    if joint.type == "prismatic":
        return Transform(IDENTITY.R, tuple(mul(a, q) for a in u))
    c, s = expr.Call("cos", (q,)), expr.Call("sin", (q,))
    aligned = [k for k in range(3) if u[k] != 0.0]
    if len(aligned) == 1:
        # an axis along ±x, ±y or ±z: the elementary rotation, whose zeros and
        # ones stay constants (Rodrigues' formula would write c + (1 − c)·1)
        k = aligned[0]
        sign = s if u[k] > 0 else expr.Unary("-", s)
        i, j = (k + 1) % 3, (k + 2) % 3
        R: Matrix = [[0.0] * 3 for _ in range(3)]
        R[k][k] = 1.0
        R[i][i] = R[j][j] = c
        R[i][j] = expr.Unary("-", sign)
        R[j][i] = sign
        return Transform(tuple(tuple(r) for r in R), (0.0, 0.0, 0.0))
    # Rodrigues: R = c·I + s·[u]× + (1 − c)·u uᵀ
    one_minus_c = expr.Binary("-", expr.Number("1"), c)
    cross = [[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]]
    R = [[add(add(c if i == j else 0.0, mul(cross[i][j], s)), mul(u[i] * u[j], one_minus_c))
          for j in range(3)] for i in range(3)]
    return Transform(tuple(tuple(r) for r in R), (0.0, 0.0, 0.0))


def chain_pose(joints: tuple[Joint, ...], variable: Callable[[Joint], str],
               placement: Transform = IDENTITY, tip: Transform = IDENTITY) -> Transform:
    """The tip's pose in the world; ``variable(joint)`` names each movable
    joint's variable (the arm's virtual motor)."""
    frames = link_frames(joints, variable, placement)
    return (frames[-1][1] if frames else placement).then(tip)


def link_frames(joints: tuple[Joint, ...], variable: Callable[[Joint], str],
                placement: Transform = IDENTITY) -> list[tuple[str, Transform]]:
    """Each chain joint's child link with its frame in the world, base to tip."""
    return [(link, pose) for link, pose, _ in link_frames_and_axes(joints, variable, placement)]


def link_frames_and_axes(joints: tuple[Joint, ...], variable: Callable[[Joint], str],
                         placement: Transform = IDENTITY) -> list[tuple[str, Transform, tuple]]:
    """As :func:`link_frames`, with each link's rotation axes: (variable,
    unit axis in the world) of every revolute or continuous joint from the
    base to the link. The link's angular velocity is Σ axis · q̇ over them
    (the geometric Jacobian), with no derivative of its rotation."""
    frames, pose, axes = [], placement, ()
    for joint in joints:
        pose = pose.then(fixed(joint.xyz, joint.rpy))
        if joint.type != "fixed":
            if joint.type != "prismatic":   # the axis does not move as the joint turns
                u = _unit(joint.axis)
                world = tuple(dot(list(pose.R[i]), list(u)) for i in range(3))
                axes = axes + ((variable(joint), world),)
            pose = pose.then(motion(joint, expr.Name(variable(joint))))
        frames.append((joint.child, pose, axes))
    return frames


def euler_zyx(R) -> tuple[expr.Node, expr.Node, expr.Node]:
    """Roll, pitch, yaw with R = Rz(yaw)·Ry(pitch)·Rx(roll) (docs/robots.md,
    "Orientation"): roll = atan2(R21, R22), pitch = atan2(−R20, √(R00² + R10²)),
    yaw = atan2(R10, R00); singular at pitch = ±π/2."""
    atan2 = lambda y, x: expr.Call("atan2", (_node(y), _node(x)))
    roll = atan2(R[2][1], R[2][2])
    reach = expr.Call("sqrt", (_node(add(mul(R[0][0], R[0][0]), mul(R[1][0], R[1][0]))),))
    pitch = atan2(mul(-1.0, R[2][0]), reach)
    yaw = atan2(R[1][0], R[0][0])
    return roll, pitch, yaw


def relative_rotation(reference, R):
    """referenceᵀ · R: the tip's orientation seen from a constant reference."""
    return tuple(tuple(dot([reference[k][i] for k in range(3)], [R[k][j] for k in range(3)])
                       for j in range(3)) for i in range(3))


def nodes(values) -> tuple[expr.Node, ...]:
    return tuple(_node(v) for v in values)
