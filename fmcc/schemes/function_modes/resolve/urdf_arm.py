"""An arm's ``urdf:`` block → its motors and the names its coordinates may use.

The chain's movable joints become motors named after them (their data from
``urdf.motor``, or a motor the arm lists under the joint's name); the tip's
pose becomes the names :data:`TIP_NAMES` and each chain link's origin
``LINK_x``, ``LINK_y``, ``LINK_z``, ASTs over the arm's virtual
motors (:mod:`fmcc.robots.kinematics`), which the coordinates, points and
links of the arm then use like any declared name. So a URDF arm reaches the
IR exactly as a hand-written one (docs/robots.md).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from fmcc.errors import SpecError, SpecPath, did_you_mean
from fmcc.robots import kinematics
from fmcc.robots.packages import PackageEscape, PackageNotFound, resolve_reference
from fmcc.robots.urdf import ChainError, Joint, Robot, UrdfError, chain, inertia_problem, read_robot
from fmcc.schemes.function_modes.spec import Motor, Pose, TipFrame, Urdf
from fmcc.spec import expr
from fmcc.spec.types import Name

#: the tip's position in the world (m) and its ZYX Euler angles (rad)
TIP_NAMES = ("tip_x", "tip_y", "tip_z", "tip_roll", "tip_pitch", "tip_yaw")
#: a motor's name: fullmatch, since ``$`` also matches before a final
#: newline (a joint named "elbow&#10;")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class UrdfLimit:
    """A performance limit read from a joint's ``<limit>`` (docs/robots.md,
    "Limits from the URDF"), in the block's own names: ``name`` is
    JOINT_position or JOINT_velocity, ``joint`` its target."""
    name: str
    kind: str               # virtual_position | motor_velocity
    joint: str
    lower: float
    upper: float
    K_p: float | None
    K_v: float
    tolerance: float
    #: FILE:LINE of the <limit> element
    source: str
    path: SpecPath          # the urdf block's ``limits``


@dataclass(frozen=True)
class UrdfArm:
    robot: Robot
    joints: tuple[Joint, ...]          # base → tip, fixed ones included
    #: the motors of the movable joints, in chain order
    motors: list[Motor]
    #: the limits of the movable joints, in chain order (position, then
    #: velocity, of each joint), those excluded left out
    limits: tuple[UrdfLimit, ...] = ()
    #: joint → FILE:LINE of the <limit> whose effort gave its motor's
    #: current limit (through the torque constant)
    current_sources: dict[str, str] = field(default_factory=dict)


def _shown(file: Path) -> str:
    """The URDF as its errors name it: relative to the working directory
    when it is below it (as the spec is named), else absolute."""
    try:
        return str(file.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(file)


def _load(urdf: Urdf, path: SpecPath, origin: Path, robots: dict[Path, Robot]) -> Robot:
    """The robot of ``urdf.file``, read once per flatten (``robots``)."""
    where = path + ("file",)
    try:
        file = resolve_reference(urdf.file, origin)
    except PackageNotFound as missing:
        raise SpecError(where, f"unknown package '{missing.name}' in {urdf.file!r}: not found in "
                        "ROS_PACKAGE_PATH, AMENT_PREFIX_PATH nor the installed data packages "
                        f"(searched {len(missing.searched)} places, docs/robots.md)") from None
    except PackageEscape as escape:
        raise SpecError(where, f"{urdf.file!r} leads out of package '{escape.name}' (to "
                        f"{escape.target}): a package:// path must name a file inside "
                        f"{escape.root}") from None
    if not file.is_file():
        raise SpecError(where, f"no URDF file at {file}")
    file = file.resolve()
    if file not in robots:
        try:
            robots[file] = read_robot(file, _shown(file))
        except UrdfError as error:
            raise SpecError(where, error.message, source=error.location) from None
    return robots[file]


def urdf_arm(urdf: Urdf, path: SpecPath, origin: Path, robots: dict[Path, Robot],
             listed: list[Motor], suffix: str = "") -> UrdfArm:
    """Cut the chain and make its motors; ``listed`` are the motors the arm
    declares itself (each must be one of the chain's joints); ``suffix`` is
    what an arm instance appends to the names (``_A``)."""
    robot = _load(urdf, path, origin, robots)
    tip = urdf.tip if isinstance(urdf.tip, str) else urdf.tip.link
    try:
        joints = chain(robot, urdf.base, tip)
    except ChainError as error:
        field = ("tip",) if error.field == "tip" and isinstance(urdf.tip, str) else \
            ("tip", "link") if error.field == "tip" else ("base",)
        # a link the URDF lacks is the spec's mistake; the rest is the URDF's
        missing = error.message.startswith("the URDF has no link")
        raise SpecError(path + field, error.message, source=error.location,
                        source_first=not missing) from None
    movable = [j for j in joints if j.type != "fixed"]
    for joint in movable:
        if not _NAME.fullmatch(joint.name):
            raise SpecError(path + ("file",), f"joint '{joint.name}' cannot name a motor (a motor "
                            "name is letters, digits and _, not starting with a digit)",
                            source=joint.location)
    by_name = {m.name: m for m in listed}
    names = [j.name for j in movable]
    for k, motor in enumerate(listed):
        if motor.name not in names:
            raise SpecError(path[:-1] + ("motors", k, "name"), f"motor '{motor.name}' is not a "
                            f"movable joint of the chain {urdf.base} → {tip}: "
                            + ", ".join(names))
    motors, efforts = [], {}
    for joint in movable:
        if joint.name in by_name:
            motors.append(by_name[joint.name])
            continue
        motor, source = _motor(joint, urdf, path)
        motors.append(motor)
        if source:
            efforts[joint.name] = source
    limits = _limits(movable, urdf, path)
    _check_name_lengths(movable, limits, suffix, path)
    return UrdfArm(robot, joints, motors, limits, efforts)


#: the longest name the spec allows (fmcc/spec/types.py: Name)
NAME_LENGTH = next(m.max_length for m in Name.__metadata__ if getattr(m, "max_length", None))


def _check_name_lengths(movable: list[Joint], limits: tuple[UrdfLimit, ...], suffix: str,
                        path: SpecPath) -> None:
    """Refuse, at the joint, a joint whose motor or limit name (with the
    instance's ``suffix``) would be longer than a spec name may be: the
    names are checked again when the IR is built, where a URDF's place is
    no longer known."""
    derived = {j.name: [j.name] for j in movable}
    for limit in limits:
        derived[limit.joint].append(limit.name)
    for joint in movable:
        for name in derived[joint.name]:
            if len(name + suffix) > NAME_LENGTH:
                raise SpecError(path + ("file",), f"joint '{joint.name[:20]}...' is too long a "
                                f"name: '{name}{suffix}', derived from it, has {len(name + suffix)} "
                                f"characters, more than the {NAME_LENGTH} a name may have",
                                source=joint.location)


def _source(joint: Joint) -> str:
    return f"{joint.limit.location.file}:{joint.limit.location.line}"


def _motor(joint: Joint, urdf: Urdf, path: SpecPath) -> tuple[Motor, str]:
    """The joint's motor from ``urdf.motor``; its current limit, when the
    block gives none, the joint's effort through the torque constant, and
    then the FILE:LINE of that <limit> (else "")."""
    data = urdf.motor.model_dump()
    source = ""
    if data["current_limit"] is None:
        effort = joint.limit.effort if joint.limit is not None else None
        if not urdf.limits.effort or effort is None or not effort > 0:
            why = "limits.effort is false" if not urdf.limits.effort else \
                f"joint '{joint.name}' has no positive effort in the URDF"
            raise SpecError(path + ("motor",), f"{why}: give motor.current_limit (A)",
                            source=joint.limit.location if joint.limit is not None else joint.location)
        data["current_limit"] = effort / data["torque_constant"]
        source = _source(joint)
    return Motor(name=joint.name, **data), source


def _limits(movable: list[Joint], urdf: Urdf, path: SpecPath) -> tuple[UrdfLimit, ...]:
    """Position limits of revolute and prismatic joints whose URDF gives
    lower < upper, velocity limits of joints whose URDF gives velocity > 0."""
    options = urdf.limits
    where = path + ("limits",)
    made = []
    for joint in movable:
        limit = joint.limit
        if limit is None:
            continue
        if (options.position and joint.type in ("revolute", "prismatic")
                and limit.lower is not None and limit.upper is not None and limit.lower < limit.upper):
            gains = options.gains.position
            made.append(UrdfLimit(f"{joint.name}_position", "virtual_position", joint.name,
                                  limit.lower, limit.upper, gains.K_p, gains.K_v,
                                  options.tolerance, _source(joint), where))
        if options.velocity and limit.velocity is not None and limit.velocity > 0:
            made.append(UrdfLimit(f"{joint.name}_velocity", "motor_velocity", joint.name,
                                  -limit.velocity, limit.velocity, None,
                                  options.gains.velocity.K_v, options.tolerance, _source(joint), where))
    names = {m.name for m in made}
    for k, name in enumerate(options.exclude):
        if name not in names:
            raise SpecError(where + ("exclude", k), f"no limit '{name}' is read from the URDF"
                            + did_you_mean(name, sorted(names)))
    return tuple(m for m in made if m.name not in options.exclude)


def _pose(pose: Pose, path: SpecPath, value: Callable[[object, SpecPath], float]) -> kinematics.Transform:
    xyz = [value(v, path + ("xyz", k)) for k, v in enumerate(pose.xyz)]
    rpy = [value(v, path + ("rpy", k)) for k, v in enumerate(pose.rpy)]
    return kinematics.fixed(xyz, rpy)


def placement_of(urdf: Urdf, path: SpecPath, value: Callable[[object, SpecPath], float]) -> kinematics.Transform:
    """The arm's placement in the world (``urdf.placement``)."""
    return _pose(urdf.placement, path + ("placement",), value)


@dataclass(frozen=True)
class UrdfLink:
    """A rigid link of the plant read from a URDF ``<inertial>``."""
    name: str
    mass: float
    #: its centre of mass in the world
    centre: tuple[expr.Node, ...]
    #: its frame's rotation in the world, row-major
    rotation: tuple[expr.Node, ...]
    #: its inertia tensor about the centre, in its frame, row-major
    inertia: tuple[float, ...]
    #: (virtual motor, world axis) of each revolute joint that turns it
    axes: tuple[tuple[str, tuple[expr.Node, ...]], ...]


def _tensor_in_link(inertial) -> tuple[float, ...]:
    """The ``<inertia>`` (given in the ``<inertial>`` origin's frame) in the
    link's frame: R_o · I · R_oᵀ, R_o from the origin's rpy."""
    xx, xy, xz, yy, yz, zz = inertial.inertia
    tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    R = np.array(kinematics.rpy_matrix(*inertial.rpy))
    return tuple(float(v) for v in (R @ tensor @ R.T).ravel())


def link_masses(arm: UrdfArm, urdf: Urdf, path: SpecPath, variable: Callable[[str], str],
                value: Callable[[object, SpecPath], float]) -> list[UrdfLink]:
    """Every link the chain's joints move that has a mass in the URDF, with
    its centre of mass, frame and inertia tensor; none with ``masses: false``.
    The base link and the links off the chain (a hand's fingers) are left out."""
    if not urdf.masses:
        return []
    placement = _pose(urdf.placement, path + ("placement",), value)
    found = []
    for link, frame, axes in kinematics.link_frames_and_axes(arm.joints, lambda j: variable(j.name),
                                                             placement):
        inertial = arm.robot.inertials.get(link)
        if inertial is not None:
            problem = inertia_problem(inertial.inertia)
            if problem:
                # checked here, not when reading: a link off the chain (a
                # sensor mount, a foot) may be as its exporter left it
                raise SpecError(path + ("file",), f"link '{link}' has an inertia that {problem}",
                                source=inertial.location)
            centre = frame.then(kinematics.fixed(inertial.xyz, (0.0, 0.0, 0.0)))
            rotation = kinematics.nodes([entry for row in frame.R for entry in row])
            found.append(UrdfLink(link, inertial.mass, kinematics.nodes(centre.p), rotation,
                                  _tensor_in_link(inertial),
                                  tuple((name, kinematics.nodes(axis)) for name, axis in axes)))
    return found


def tip_names(arm: UrdfArm, urdf: Urdf, path: SpecPath, variable: Callable[[str], str],
              value: Callable[[object, SpecPath], float]) -> dict[str, expr.Node]:
    """The ASTs of :data:`TIP_NAMES` over the virtual motors ``variable(joint)``;
    ``value`` evaluates a constant expression of the spec (placement, offsets)."""
    placement = _pose(urdf.placement, path + ("placement",), value)
    tip = _pose(urdf.tip, path + ("tip",), value) if isinstance(urdf.tip, TipFrame) else kinematics.IDENTITY
    pose = kinematics.chain_pose(arm.joints, lambda j: variable(j.name), placement, tip)
    reference = kinematics.rpy_matrix(*(value(v, path + ("orientation_reference", k))
                                        for k, v in enumerate(urdf.orientation_reference)))
    R = kinematics.relative_rotation(reference, pose.R)
    names = dict(zip(TIP_NAMES, kinematics.nodes(pose.p) + kinematics.euler_zyx(R)))
    # each chain link's origin in the world, LINK_x, LINK_y, LINK_z: the
    # points a null-space coordinate is written with (an elbow's swivel
    # angle, docs/robots.md); a joint or parameter of that name keeps it
    for link, frame in kinematics.link_frames(arm.joints, lambda j: variable(j.name), placement):
        for axis, node in zip("xyz", kinematics.nodes(frame.p)):
            names.setdefault(f"{link}_{axis}", node)
    return names
