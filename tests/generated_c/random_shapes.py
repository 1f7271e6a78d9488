"""The robots and environments test_random_specs.py draws (issue 27), each a
hypothesis strategy of a spec fragment, and the kinematics its position
references need.

A robot is one of

* ``linear``: a 1-D linear motor (top-level motor, plain arm);
* ``planar``: a planar two-link arm of two revolute motors;
* ``twin``: an arm type of one or two twin drives (grasp18's parallel-link
  joints: sum and differential virtual motors, ``virtual_order`` drawn),
  its sums passed through as coordinates, its differentials the absolute
  pitch angles of a vertical parallelogram arm (link lengths and the base
  as instance parameters), with point masses at the links' centres and a
  tip point for contacts;
* ``urdf``: an arm type whose URDF the test writes itself: a serial chain
  of 1 to 4 revolute, continuous or prismatic joints with random unit axes,
  random link offsets (xyz and rpy), random inertials or none, a random
  placement and tip frame, joint limits or none; its coordinates chosen
  from the tip's pose and the joint variables so that aTv is well
  conditioned at the nominal posture (by this module's own forward
  kinematics, numpy, independent of fmcc's);
* ``pendulum``: example-robot-data's double pendulum as an arm type, as the
  Panda specs use example-robot-data;
* ``panda`` (the slow tier only: its C takes seconds a build):
  example-robot-data's Panda as tests/robots/specs/panda_reach.yaml has it.

An environment (:func:`environments`) is drawn over the robots: gravity
(the observer removing the identified weight), motor mismatch and friction,
springs (one-sided surfaces or two-sided) on arm coordinates, external
forces on coordinates, and a free body (object) touching a robot's point
through a contact, held against gravity by a body force.

Every position reference is the mode's value at the nominal posture (the
scenario holds it), so :class:`Robot` carries each coordinate's value there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

#: example-robot-data's URDFs, resolved by fmcc's package:// search
_ERD = "package://example-robot-data/robots/"


@dataclass
class Robot:
    """One robot's part of a spec, with global (instanced) names."""
    kind: str
    motors: list = field(default_factory=list)            # top-level motors
    arms: list = field(default_factory=list)              # arms: entries
    arm_types: list = field(default_factory=list)
    limits: list = field(default_factory=list)            # limits the robot needs
    files: dict = field(default_factory=dict)             # file name -> text, beside the spec
    coordinates: dict = field(default_factory=dict)       # global name -> value at nominal
    nominal: dict = field(default_factory=dict)           # virtual motor -> nominal value
    inertias: dict = field(default_factory=dict)          # real motor -> nominal inertia
    rows: dict = field(default_factory=dict)              # coordinate -> {real motor: derivative} at nominal
    points: dict = field(default_factory=dict)            # global point -> world position at nominal
    #: the coordinates linear in the motors, where a spring may be whatever
    #: the other robots (below); None: every coordinate (no MuJoCo chain)
    linear: set | None = None


def _r(value: float, digits: int = 4) -> float:
    return round(float(value), digits)


# --- rigid transforms (URDF conventions) -------------------------------------

def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis rpy: Rz(yaw)·Ry(pitch)·Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def euler_zyx(R: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) with R = Rz(yaw)·Ry(pitch)·Rx(roll) (docs/robots.md)."""
    return (math.atan2(R[2, 1], R[2, 2]), math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0])),
            math.atan2(R[1, 0], R[0, 0]))


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def chain_pose(placement, joints, tip, q) -> tuple[np.ndarray, np.ndarray]:
    """The tip's world position and rotation: placement · Π(origin·motion) ·
    tip, each a (xyz, rpy) pair; ``joints`` (type, xyz, rpy, axis)."""
    p, R = np.array(placement[0], float), rpy_matrix(*placement[1])
    for (kind, xyz, rpy, axis), value in zip(joints, q):
        p, R = p + R @ np.array(xyz, float), R @ rpy_matrix(*rpy)
        unit = np.array(axis, float) / np.linalg.norm(axis)
        if kind == "prismatic":
            p = p + R @ (unit * value)
        else:
            R = R @ _axis_rotation(unit, value)
    return p + R @ np.array(tip[0], float), R @ rpy_matrix(*tip[1])


def _derivative(f, q: list, j: int, h: float = 1e-6) -> np.ndarray:
    """∂f/∂q_j by central differences."""
    up, down = list(q), list(q)
    up[j] += h
    down[j] -= h
    return (np.asarray(f(up)) - np.asarray(f(down))) / (2 * h)


TIP_COORDINATES = ("tip_x", "tip_y", "tip_z", "tip_roll", "tip_pitch", "tip_yaw")


def tip_coordinates(placement, joints, tip, reference: np.ndarray, q) -> np.ndarray:
    """tip_x .. tip_yaw at ``q``, the angles seen from ``reference``."""
    p, R = chain_pose(placement, joints, tip, q)
    return np.concatenate([p, euler_zyx(reference.T @ R)])


# --- robots --------------------------------------------------------------------

def _motor(name: str, inertia: float, torque_constant: float, current_limit: float) -> dict:
    return {"name": name, "inertia": inertia, "torque_constant": torque_constant,
            "current_limit": current_limit}


@st.composite
def linear(draw, k: int) -> Robot:
    inertia = _r(draw(st.floats(0.05, 2.0)))
    robot = Robot("linear", motors=[_motor(f"m{k}", inertia, 2.0, 30.0)],
                  arms=[{"name": f"robot{k}", "coordinates": {f"x{k}": f"m{k}"}}], inertias={f"m{k}": inertia},
                  rows={f"x{k}": {f"m{k}": 1.0}})
    robot.nominal[f"m{k}"] = round(draw(st.floats(-0.2, 0.2)), 3)
    robot.coordinates[f"x{k}"] = robot.nominal[f"m{k}"]
    return robot


@st.composite
def planar(draw, k: int) -> Robot:
    inertia = draw(st.floats(0.05, 2.0))
    l1, l2 = (round(draw(st.floats(0.2, 0.5)), 3) for _ in range(2))
    a, b = f"q{k}_1", f"q{k}_2"
    robot = Robot("planar", motors=[_motor(n, round(inertia * 0.1, 5), 0.5, 20.0) for n in (a, b)],
                  inertias={a: round(inertia * 0.1, 5), b: round(inertia * 0.1, 5)})
    robot.arms.append({"name": f"robot{k}", "coordinates": {
        f"x{k}": f"{l1}*cos({a}) + {l2}*cos({a} + {b})",
        f"y{k}": f"{l1}*sin({a}) + {l2}*sin({a} + {b})"}})
    # away from the elbow singularity (q2 = 0)
    q1, q2 = round(draw(st.floats(-1.0, 1.0)), 3), round(draw(st.floats(0.8, 2.0)), 3)
    robot.nominal.update({a: q1, b: q2})
    robot.coordinates[f"x{k}"] = l1 * math.cos(q1) + l2 * math.cos(q1 + q2)
    robot.coordinates[f"y{k}"] = l1 * math.sin(q1) + l2 * math.sin(q1 + q2)
    robot.rows = {f"x{k}": {a: -l1 * math.sin(q1) - l2 * math.sin(q1 + q2), b: -l2 * math.sin(q1 + q2)},
                  f"y{k}": {a: l1 * math.cos(q1) + l2 * math.cos(q1 + q2), b: l2 * math.cos(q1 + q2)}}
    return robot


@st.composite
def twin(draw, k: int) -> Robot:
    """One or two twin drives (grasp18's joints): virtual sums s_j and
    differentials q_j; the differentials are the absolute pitch angles of
    a vertical parallelogram arm whose tip is at (x, z) from its base."""
    joints = draw(st.integers(1, 2))
    instance = f"T{k}"
    l1, l2 = (round(draw(st.floats(0.15, 0.4)), 3) for _ in range(2))
    inertia = _r(draw(st.floats(0.05, 0.5)))
    motors = [_motor(f"{side}{j}", inertia, 2.0, 20.0) for j in range(1, joints + 1) for side in "RL"]
    drives = [{"name": f"j{j}", "motors": [f"R{j}", f"L{j}"], "sum": f"s{j}", "diff": f"q{j}"}
              for j in range(1, joints + 1)]
    virtual = [f"s{j}" for j in range(1, joints + 1)] + [f"q{j}" for j in range(1, joints + 1)]
    q1 = round(draw(st.floats(-0.6, 0.6)), 3)
    if joints == 1:
        x, z, q = "l1*cos(q1)", "l1*sin(q1)", {"q1": q1}
        shape = {"x": x}
        values = {"x": l1 * math.cos(q1)}
        links = [{"name": "link1", "mass": _r(draw(st.floats(0.05, 0.5))),
                  "position": ["x0 + 0.5*l1*cos(q1)", 0, "0.5*l1*sin(q1)"]}]
        # x = l1 cos q1 is singular at q1 = 0: use the height instead there
        shape, values = ({"z": z}, {"z": l1 * math.sin(q1)}) if abs(q1) < 0.3 else (shape, values)
    else:
        # the forearm's absolute angle away from the upper arm's (q2 = q1: links aligned)
        q2 = round(q1 - draw(st.floats(0.8, 2.0)), 3)
        x, z, q = "l1*cos(q1) + l2*cos(q2)", "l1*sin(q1) + l2*sin(q2)", {"q1": q1, "q2": q2}
        shape = {"x": x, "z": z}
        values = {"x": l1 * math.cos(q1) + l2 * math.cos(q2), "z": l1 * math.sin(q1) + l2 * math.sin(q2)}
        links = [{"name": "upper", "mass": _r(draw(st.floats(0.05, 0.5))),
                  "position": ["x0 + 0.5*l1*cos(q1)", 0, "0.5*l1*sin(q1)"]},
                 {"name": "fore", "mass": _r(draw(st.floats(0.05, 0.5))),
                  "position": ["x0 + l1*cos(q1) + 0.5*l2*cos(q2)", 0, "l1*sin(q1) + 0.5*l2*sin(q2)"]}]
    x0 = round(draw(st.floats(-1.0, 1.0)), 3)
    coordinates = {f"s{j}": f"s{j}" for j in range(1, joints + 1)} | shape
    arm_type = {"name": f"twin{k}", "parameters": ["l1", "l2", "x0"], "motors": motors,
                "twin_drives": drives, "virtual_order": draw(st.permutations(virtual)),
                "coordinates": coordinates, "points": {"tip": [f"x0 + {x}", 0, z]}, "links": links}
    robot = Robot("twin", arm_types=[arm_type],
                  arms=[{"name": instance, "type": f"twin{k}", "parameters": {"l1": l1, "l2": l2, "x0": x0}}],
                  inertias={f"{m['name']}_{instance}": inertia for m in motors})
    robot.coordinates = {f"s{j}_{instance}": 0.0 for j in range(1, joints + 1)}
    robot.nominal = dict(robot.coordinates) | {f"{n}_{instance}": v for n, v in q.items()}
    robot.coordinates |= {f"{n}_{instance}": v for n, v in values.items()}
    # through H2: a sum moves both motors, a differential one each way
    for j in range(1, joints + 1):
        robot.rows[f"s{j}_{instance}"] = {f"R{j}_{instance}": 1.0, f"L{j}_{instance}": 1.0}
    derivatives = {"x": {"q1": -l1 * math.sin(q1), "q2": -l2 * math.sin(q.get("q2", 0.0))},
                   "z": {"q1": l1 * math.cos(q1), "q2": l2 * math.cos(q.get("q2", 0.0))}}
    for name in shape:
        row = robot.rows[f"{name}_{instance}"] = {}
        for j in range(1, joints + 1):
            row[f"R{j}_{instance}"] = derivatives[name][f"q{j}"]
            row[f"L{j}_{instance}"] = -derivatives[name][f"q{j}"]
    robot.points[f"tip_{instance}"] = np.array([x0 + l1 * math.cos(q1) + (l2 * math.cos(q["q2"]) if joints == 2 else 0),
                                                0.0,
                                                l1 * math.sin(q1) + (l2 * math.sin(q["q2"]) if joints == 2 else 0)])
    return robot


_AXES = st.one_of(st.sampled_from([(1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, -1), (0, -1, 0)]),
                  st.tuples(*[st.integers(-3, 3)] * 3).filter(lambda a: any(a)))
_OFFSET = st.tuples(*[st.floats(-0.3, 0.3).map(lambda v: round(v, 3))] * 3)
_ANGLES = st.tuples(*[st.floats(-math.pi, math.pi).map(lambda v: round(v, 3))] * 3)


def _vector(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _inertial(draw) -> str:
    """A link's <inertial>: a mass, a centre and a diagonal tensor within
    the triangle inequality (a box's), turned by a random rpy."""
    if not draw(st.booleans()):
        return ""
    mass = _r(draw(st.floats(0.05, 0.8)))
    a, b, c = (draw(st.floats(0.02, 0.2)) for _ in range(3))
    ixx, iyy, izz = (_r(mass * (u * u + v * v) / 12, 7) + 1e-6 for u, v in ((b, c), (a, c), (a, b)))
    return (f'<inertial><origin xyz="{_vector(draw(_OFFSET))}" rpy="{_vector(draw(_ANGLES))}"/>'
            f'<mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>'
            f'</inertial>')


@st.composite
def urdf_chain(draw, k: int) -> Robot:
    """A serial chain of 1 to 4 joints the test writes as URDF (module docstring)."""
    n = draw(st.integers(1, 4))
    instance, file = f"U{k}", f"chain{k}.urdf"
    joints, q, text = [], [], ['<?xml version="1.0"?>', f'<robot name="chain{k}">', '<link name="base"/>']
    for i in range(1, n + 1):
        kind = draw(st.sampled_from(["revolute", "revolute", "continuous", "prismatic"]))
        xyz, rpy, axis = draw(_OFFSET), draw(_ANGLES), draw(_AXES)
        value = round(draw(st.floats(-0.1, 0.1) if kind == "prismatic" else st.floats(-1.0, 1.0)), 3)
        joints.append((kind, xyz, rpy, axis))
        q.append(value)
        limit = ""
        if kind != "continuous":
            # a range about the nominal value, or an empty one (lower = upper: no limit)
            half = draw(st.sampled_from([0.0, 0.0, 1.0])) * (
                draw(st.floats(0.03, 0.1) if kind == "prismatic" else st.floats(0.2, 0.6)))
            lower, upper = (round(value - half, 3), round(value + half, 3)) if half else (0, 0)
            limit = (f'<limit lower="{lower}" upper="{upper}" effort="{draw(st.sampled_from([5, 10, 40]))}" '
                     'velocity="3"/>')
        text.append(f'<link name="l{i}">{_inertial(draw)}</link>')
        text.append(f'<joint name="j{i}" type="{kind}"><parent link="{"base" if i == 1 else f"l{i - 1}"}"/>'
                    f'<child link="l{i}"/><origin xyz="{_vector(xyz)}" rpy="{_vector(rpy)}"/>'
                    f'<axis xyz="{_vector(axis)}"/>{limit}</joint>')
    text.append("</robot>")
    placement = (draw(_OFFSET), draw(_ANGLES))
    tip_offset = (draw(_OFFSET), (0.0, 0.0, 0.0))
    # the Euler angles are seen from the tip's nominal orientation: 0 there,
    # 90° from their singularity
    _, R0 = chain_pose(placement, joints, tip_offset, q)
    reference = euler_zyx(R0)
    R_ref = rpy_matrix(*reference)
    at = lambda values: tip_coordinates(placement, joints, tip_offset, R_ref, values)  # noqa: E731
    candidates = [(name, at(q)[c]) for c, name in enumerate(TIP_COORDINATES)] + \
        [(f"j{i}", q[i - 1]) for i in range(1, n + 1)]
    jacobian = np.array([_derivative(at, q, j) for j in range(n)]).T
    rows = [list(row) for row in jacobian] + [[1.0 if j == i else 0.0 for j in range(n)] for i in range(n)]
    chosen = []
    for c in draw(st.permutations(range(len(candidates)))):
        trial = np.array([rows[i] for i in chosen + [c]])
        if len(chosen) < n and np.linalg.svd(trial, compute_uv=False)[-1] > 0.05:
            chosen.append(c)
    if len(chosen) < n:
        # the greedy pass can end short: rows well conditioned together that no
        # further candidate keeps so (the slow tier drew a 2-joint chain with one
        # coordinate); the joints themselves are always a full set
        chosen = [len(TIP_COORDINATES) + i for i in range(n)]
    motor = {"inertia": _r(draw(st.floats(0.02, 0.5))), "torque_constant": 0.5}
    # every joint's current limit from its URDF effort, unless a continuous joint has none
    if draw(st.booleans()) or any(j[0] == "continuous" for j in joints):
        motor["current_limit"] = 40.0
    urdf = {"file": file, "base": "base",
            "tip": {"link": f"l{n}", "xyz": list(tip_offset[0]), "rpy": [0.0, 0.0, 0.0]},
            "placement": {"xyz": list(placement[0]), "rpy": list(placement[1])},
            "orientation_reference": list(reference), "motor": motor,
            "limits": {"tolerance": 0.05, "gains": {"position": {"K_p": 900.0, "K_v": 60.0}}}}
    names = [candidates[c][0] for c in chosen]
    coordinates = {f"c{i}": name for i, name in enumerate(names)}
    arm_type = {"name": f"chain{k}", "urdf": urdf, "coordinates": coordinates,
                "points": {"tip": ["tip_x", "tip_y", "tip_z"]}}
    robot = Robot("urdf", arm_types=[arm_type], arms=[{"name": instance, "type": f"chain{k}"}],
                  files={file: "\n".join(text) + "\n"},
                  inertias={f"j{i}_{instance}": motor["inertia"] for i in range(1, n + 1)})
    robot.nominal = {f"j{i}_{instance}": v for i, v in enumerate(q, start=1)}
    robot.coordinates = {f"c{i}_{instance}": float(candidates[c][1]) for i, c in enumerate(chosen)}
    robot.rows = {f"c{i}_{instance}": {f"j{j}_{instance}": rows[c][j - 1] for j in range(1, n + 1)}
                  for i, c in enumerate(chosen)}
    robot.linear = {f"c{i}_{instance}" for i, c in enumerate(chosen) if c >= 6}
    robot.points[f"tip_{instance}"] = chain_pose(placement, joints, tip_offset, q)[0]
    return robot


@st.composite
def pendulum(draw, k: int) -> Robot:
    """example-robot-data's double pendulum (two revolute joints about x,
    links along z; its URDF limits are empty and its efforts zero)."""
    instance = f"P{k}"
    q1 = round(draw(st.floats(-1.0, 1.0)), 3)
    q2 = round(draw(st.floats(0.8, 2.0)) * draw(st.sampled_from([1, -1])), 3)
    inertia = _r(draw(st.floats(0.01, 0.2)))
    arm_type = {"name": f"pendulum{k}", "urdf": {
        "file": _ERD + "double_pendulum_description/urdf/double_pendulum_simple.urdf",
        "base": "base_link", "tip": {"link": "link2", "xyz": [0.0, 0.0, 0.2]},
        "motor": {"inertia": inertia, "torque_constant": 0.5, "current_limit": 20.0}},
        "coordinates": {"y": "tip_y", "z": "tip_z"}, "points": {"tip": ["tip_x", "tip_y", "tip_z"]}}
    robot = Robot("pendulum", arm_types=[arm_type], arms=[{"name": instance, "type": f"pendulum{k}"}],
                  inertias={f"joint1_{instance}": inertia, f"joint2_{instance}": inertia})
    robot.nominal = {f"joint1_{instance}": q1, f"joint2_{instance}": q2}
    # the URDF's origins; the tip 0.2 m along link2 (its frame is at joint2)
    joints = [("revolute", (0.025, 0, 0), (0, 0, 0), (1, 0, 0)), ("revolute", (0.0125, 0, 0.1), (0, 0, 0), (1, 0, 0))]
    at = lambda q: chain_pose(((0, 0, 0), (0, 0, 0)), joints, ((0, 0, 0.2), (0, 0, 0)), q)[0]  # noqa: E731
    tip = at([q1, q2])
    robot.coordinates = {f"y_{instance}": float(tip[1]), f"z_{instance}": float(tip[2])}
    jacobian = [_derivative(at, [q1, q2], j) for j in range(2)]
    robot.rows = {f"{c}_{instance}": {f"joint{j + 1}_{instance}": float(jacobian[j][axis]) for j in range(2)}
                  for axis, c in ((1, "y"), (2, "z"))}
    robot.linear = set()
    robot.points[f"tip_{instance}"] = tip
    return robot


def urdf_joints(reference: str, base: str, tip: str) -> list[tuple]:
    """The chain from ``base`` to ``tip`` of a URDF, as :func:`chain_pose`
    takes it (fixed joints as a zero motion), read with ElementTree."""
    from xml.etree import ElementTree
    from fmcc.robots.packages import resolve_reference
    root = ElementTree.parse(resolve_reference(reference, Path("."))).getroot()
    by_child = {j.find("child").get("link"): j for j in root.iter("joint")}
    chain, link = [], tip
    while link != base:
        joint = by_child[link]
        origin = joint.find("origin")
        numbers = lambda key: tuple(float(v) for v in (origin.get(key, "0 0 0") if origin is not None  # noqa: E731
                                                       else "0 0 0").split())
        axis = joint.find("axis")
        chain.append((joint.get("type"), numbers("xyz"), numbers("rpy"),
                      tuple(float(v) for v in (axis.get("xyz") if axis is not None else "1 0 0").split())))
        link = joint.find("parent").get("link")
    return chain[::-1]


#: the Panda's ready pose (tests/robots/specs/panda_reach.yaml)
_READY = {"panda_joint1": 0.0, "panda_joint2": -0.7853981633974483, "panda_joint3": 0.0,
          "panda_joint4": -2.356194490192345, "panda_joint5": 0.0, "panda_joint6": 1.5707963267948966,
          "panda_joint7": 0.7853981633974483}
#: its boxes about the ready pose, free of the singular set (docs/robots.md)
_PANDA_BOXES = {"panda_joint2": (-1.1, -0.5), "panda_joint4": (-2.7, -2.0), "panda_joint3": (-0.4, 0.4),
                "panda_joint5": (-0.4, 0.4), "panda_joint6": (1.2, 1.9)}


@st.composite
def panda(draw, k: int) -> Robot:
    """panda_reach.yaml's Panda, placed along y (its hand at 0.3069, y0, 0.5903
    in the ready pose, pointing down)."""
    instance, y0 = f"F{k}", round(draw(st.floats(-1.0, 1.0)), 3)
    arm_type = {"name": f"panda{k}", "urdf": {
        "file": _ERD + "panda_description/urdf/panda.urdf", "base": "panda_link0", "tip": "panda_hand",
        "placement": {"xyz": [0.0, y0, 0.0], "rpy": [0.0, 0.0, 0.0]}, "orientation_reference": ["pi", 0.0, 0.0],
        "motor": {"inertia": 0.5, "torque_constant": 5.0},
        "limits": {"exclude": ["panda_joint1_position"], "tolerance": 0.03,
                   "gains": {"position": {"K_p": 600.0, "K_v": 70.0}}}},
        "coordinates": {"x": "tip_x", "y": "tip_y", "z": "tip_z", "roll": "tip_roll", "pitch": "tip_pitch",
                        "yaw": "tip_yaw", "elbow": "panda_joint3"},
        "points": {"hand": ["tip_x", "tip_y", "tip_z"]}}
    robot = Robot("panda", arm_types=[arm_type], arms=[{"name": instance, "type": f"panda{k}"}],
                  inertias={f"{j}_{instance}": 0.5 for j in _READY})
    robot.nominal = {f"{j}_{instance}": v for j, v in _READY.items()}
    robot.coordinates = {f"x_{instance}": 0.3069, f"y_{instance}": y0, f"z_{instance}": 0.5903,
                         f"roll_{instance}": 0.0, f"pitch_{instance}": 0.0, f"yaw_{instance}": 0.0,
                         f"elbow_{instance}": 0.0}
    robot.limits = [{"name": f"{j}_box_{instance}", "kind": "virtual_position", "target": f"{j}_{instance}",
                     "lower": lo, "upper": hi, "gains": {"K_p": 600.0, "K_v": 70.0}, "tolerance": 0.03}
                    for j, (lo, hi) in _PANDA_BOXES.items()]
    robot.points[f"hand_{instance}"] = np.array([0.3069, y0, 0.5903])
    # fixed joints move by zero (their axis unused)
    chain = urdf_joints(_ERD + "panda_description/urdf/panda.urdf", "panda_link0", "panda_hand")
    movable = [i for i, joint in enumerate(chain) if joint[0] != "fixed"]
    reference = rpy_matrix(math.pi, 0.0, 0.0)

    def at(q):
        values = [0.0] * len(chain)
        for i, v in zip(movable, q):
            values[i] = v
        joints = [(kind if kind != "fixed" else "prismatic", *rest) for kind, *rest in chain]
        return np.concatenate([tip_coordinates(((0, y0, 0), (0, 0, 0)), joints, ((0, 0, 0), (0, 0, 0)),
                                               reference, values), [q[2]]])
    jacobian = [_derivative(at, list(_READY.values()), j) for j in range(7)]
    names = ("x", "y", "z", "roll", "pitch", "yaw", "elbow")
    robot.rows = {f"{c}_{instance}": {f"{j}_{instance}": float(jacobian[i][axis]) for i, j in enumerate(_READY)}
                  for axis, c in enumerate(names)}
    robot.linear = {f"elbow_{instance}"}
    return robot


ROBOTS = {"linear": linear, "planar": planar, "twin": twin, "urdf": urdf_chain, "pendulum": pendulum,
          "panda": panda}


# --- environments ----------------------------------------------------------------

@st.composite
def environments(draw, robots: list[Robot]) -> tuple[dict, dict, list[str]]:
    """The simulation's plant and the reaction-force observer's gravity for
    ``robots``, and the names of what was drawn (for the counts)."""
    plant, drawn = {}, []
    coordinates = {name: value for robot in robots for name, value in robot.coordinates.items()}
    gravity = draw(st.sampled_from([0.0, 0.0, 9.81]))
    if gravity:
        plant["gravity"] = gravity
        drawn.append("gravity")
    if draw(st.booleans()):
        plant["motor_defaults"] = {"inertia_factor": _r(draw(st.floats(0.8, 1.3)), 3),
                                   "viscous": _r(draw(st.floats(0.0, 0.05))),
                                   "coulomb": _r(draw(st.floats(0.0, 0.05)))}
        drawn.append("mismatch")
    # where every robot is a URDF arm, fmcc compile writes a MuJoCo model,
    # and it refuses a spring on a mode not linear in the motors (exit 2,
    # though check accepts it: tests/robots/specs/urdf_spring_on_tip.yaml)
    sprung = sorted(coordinates) if any(r.linear is None for r in robots) else \
        sorted(set().union(*(r.linear for r in robots)))
    springs = []
    for i in range(draw(st.integers(0, 2)) if sprung else 0):
        name = draw(st.sampled_from(sprung))
        one_sided = draw(st.booleans())
        springs.append({"name": f"spring{i}", "mode": name,
                        "rest": round(coordinates[name] + draw(st.floats(-0.02, 0.02)), 4),
                        "stiffness": _r(draw(st.floats(10.0, 500.0)), 1),
                        "damping": _r(draw(st.floats(0.0, 5.0)), 2), "one_sided": one_sided})
        drawn.append("surface" if one_sided else "spring")
    if springs:
        plant["springs"] = springs
    forces = []
    for _ in range(draw(st.integers(0, 2))):
        amplitude, frequency, until = (_r(draw(st.floats(0.1, 2.0)), 3), _r(draw(st.floats(1.0, 10.0)), 2),
                                       _r(draw(st.floats(0.05, 0.25)), 3))
        forces.append({"coordinate": draw(st.sampled_from(sorted(coordinates))),
                       "force": f"{amplitude}*sin(2*pi*{frequency}*t)*(1 - step(t - {until}))"})
        drawn.append("external_force")
    if forces:
        plant["external_forces"] = forces
    points = {name: p for robot in robots for name, p in robot.points.items()}
    if points and draw(st.booleans()):
        point = draw(st.sampled_from(sorted(points)))
        normal = np.array(draw(st.sampled_from([(1, 0, 0), (0, 1, 0), (0, 0, 1), (-1, 0, 0), (0, 0, -1)])), float)
        # larger than the MuJoCo model's 1 cm fingertip pads: compile refuses
        # a smaller one where every arm has a chain (exit 2, though check
        # accepts it: the same bug as the spring on a tip, above)
        radius, mass = _r(draw(st.floats(0.02, 0.06)), 3), _r(draw(st.floats(0.05, 0.5)), 3)
        # touching, or a hair apart: the point on the body's surface along the normal
        gap = draw(st.sampled_from([0.0, 0.002]))
        centre = points[point] - (radius + gap) * normal
        body = {"name": "object", "mass": mass, "initial": [round(float(v), 6) for v in centre]}
        if draw(st.booleans()):
            body["inertia"] = [_r(mass * radius * radius * 0.4, 8)] * 3
        plant["free_bodies"] = [body]
        plant["contacts"] = [{"point": point, "body": "object", "normal": [float(v) for v in normal],
                              "radius": radius, "stiffness": _r(draw(st.floats(50.0, 2000.0)), 1),
                              "damping": _r(draw(st.floats(0.0, 10.0)), 2)}]
        # a table under the object while gravity pulls it
        plant["body_forces"] = [{"body": "object", "force": [0, 0, round(mass * gravity, 6)]}]
        drawn.append("object")
    return plant, gravity, drawn
