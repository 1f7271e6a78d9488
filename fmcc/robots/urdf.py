"""Read a URDF file into links and joints that remember where they were
written, and cut a serial chain out of its tree.

Why our own reader on the standard library's expat rather than yourdfpy,
urdf-parser-py or urchin (docs/robots.md, "Parser"): fmcc's errors name the
line and column of the mistake (``panda.urdf:120:9``), and the joint limits
will be reported with the line they came from; none of those libraries keeps
source positions (they build on lxml or ElementTree objects and drop them).
Expat reports the position of every start tag and of every syntax error, and
it neither fetches external entities nor expands entity bombs (libexpat ≥
2.4 limits amplification). The part of URDF that kinematics needs is small:
``robot``, ``link``, ``joint`` with ``parent``, ``child``, ``origin``,
``axis``, ``limit`` and ``mimic``, and of each link's ``inertial`` its mass,
the origin of its centre of mass and its inertia tensor (the plant's rigid
links). Everything else (visuals, collisions, transmissions, gazebo tags) is
read past.
"""

from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

from fmcc.errors import Location, did_you_mean

#: the largest URDF read (a generated humanoid is about 1 MB)
MAX_FILE_BYTES = 20_000_000
MOVABLE = ("revolute", "continuous", "prismatic")
JOINT_TYPES = MOVABLE + ("fixed", "floating", "planar")


class UrdfError(ValueError):
    """A URDF that cannot be used, located in the URDF file."""

    def __init__(self, message: str, location: Location):
        super().__init__(f"{location}: {message}")
        self.message = message
        self.location = location


@dataclass
class _Element:
    tag: str
    attributes: dict[str, str]
    location: Location
    children: list["_Element"] = field(default_factory=list)

    def find(self, tag: str) -> "_Element | None":
        return next((c for c in self.children if c.tag == tag), None)


def _parse_xml(text: bytes, file: str) -> _Element:
    """The element tree of ``text`` with every start tag's position."""
    parser = expat.ParserCreate()
    stack: list[_Element] = []
    root: list[_Element] = []

    def start(tag, attributes):
        element = _Element(tag, attributes,
                           Location(file, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1))
        (stack[-1].children if stack else root).append(element)
        stack.append(element)

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: stack.pop()
    try:
        parser.Parse(text, True)
    except expat.ExpatError as error:
        raise UrdfError(f"the URDF is not well-formed XML: {expat.ErrorString(error.code)}",
                        Location(file, error.lineno, error.offset + 1)) from None
    return root[0]


@dataclass(frozen=True)
class Limit:
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None
    location: Location


@dataclass(frozen=True)
class Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    limit: Limit | None
    mimic: str | None
    location: Location


@dataclass(frozen=True)
class Inertial:
    """A link's mass (kg), its centre of mass in the link's frame, and its
    inertia tensor about that centre (kg·m²) in the frame of the
    ``<inertial>``'s origin, turned by ``rpy`` from the link's."""
    mass: float
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: ixx, ixy, ixz, iyy, iyz, izz
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6
    #: the <inertia> element (None without one)
    location: Location | None = None


@dataclass(frozen=True)
class Robot:
    name: str
    file: str
    links: dict[str, Location]
    joints: tuple[Joint, ...]
    location: Location
    #: the links that give an <inertial> with a positive mass
    inertials: dict[str, Inertial] = field(default_factory=dict)

    @property
    def parent_joint(self) -> dict[str, Joint]:
        """The joint above each link that has one."""
        return {j.child: j for j in self.joints}

    def roots(self) -> list[str]:
        children = self.parent_joint
        return [name for name in self.links if name not in children]

    def leaves(self) -> list[str]:
        parents = {j.parent for j in self.joints}
        return [name for name in self.links if name not in parents]


#: a number as the XML Schema writes a decimal or a double (XSD 1.1 §3.3.3,
#: §3.3.5): ASCII digits, at most one point, an optional exponent. Python's
#: float() is wider (it takes ``0_3`` as 3.0 and full-width digits), so a
#: value it reads would not mean the same to another URDF reader. XSD's
#: INF and NaN are lexically doubles but no URDF value may be non-finite,
#: so they are refused with the rest.
XSD_NUMBER = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?")
#: the whitespace that separates a list's items in XML (XML 1.0 §2.3, S)
XML_SPACE = " \t\r\n"


def _number(text: str) -> float | None:
    """``text`` as a finite float, or None when it is not an XSD number or
    is too large to be finite (``1e400``)."""
    if not XSD_NUMBER.fullmatch(text):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


def _floats(element: _Element, name: str, count: int, default: tuple[float, ...]) -> tuple[float, ...]:
    text = element.attributes.get(name)
    if text is None:
        return default
    items = re.split(f"[{XML_SPACE}]+", text.strip(XML_SPACE)) if text.strip(XML_SPACE) else []
    values = tuple(_number(item) for item in items)
    if len(values) != count or None in values:
        bad = next((item for item, value in zip(items, values) if value is None), None)
        why = f" ({_quoted(bad)} is not a finite decimal number)" if bad is not None else ""
        raise UrdfError(f"<{element.tag} {name}={_quoted(text)}>: expected {count} finite numbers"
                        + why, element.location)
    return values


def _quoted(text: str) -> str:
    """An attribute's value as an error shows it: one line, at most 40
    characters (an attribute may hold a newline or a megabyte)."""
    shown = text if len(text) <= 40 else text[:37] + "..."
    return '"' + shown.encode("unicode_escape").decode("ascii") + '"'


def unit_axis(axis: tuple[float, ...]) -> tuple[float, ...] | None:
    """``axis`` scaled to length 1, or None when it is zero or its largest
    component is denormal. Scaled by its largest component first: the sum
    of squares of ``1e200 1e200 0`` overflows to inf (the axis would become
    zero) and that of ``1e-200 0 0`` underflows to 0; after the scaling the
    largest component is ±1 and the sum is between 1 and 3. An axis along
    ±x, ±y or ±z is exactly one unit component either way."""
    largest = max(abs(a) for a in axis)
    if not largest >= sys.float_info.min:
        return None
    scaled = tuple(a / largest for a in axis)
    length = math.sqrt(sum(a * a for a in scaled))
    return tuple(a / length for a in scaled)


def _optional_float(element: _Element, name: str) -> float | None:
    if name not in element.attributes:
        return None
    return _floats(element, name, 1, ())[0]


def _name(element: _Element, attribute: str = "name") -> str:
    name = element.attributes.get(attribute)
    if not name:
        raise UrdfError(f"<{element.tag}> needs a '{attribute}' attribute", element.location)
    return name


def _joint(element: _Element) -> Joint:
    name = _name(element)
    kind = element.attributes.get("type")
    if kind not in JOINT_TYPES:
        raise UrdfError(f"joint '{name}' has type {kind!r}; URDF joints are "
                        + ", ".join(JOINT_TYPES), element.location)
    ends = {}
    for tag in ("parent", "child"):
        end = element.find(tag)
        if end is None:
            raise UrdfError(f"joint '{name}' has no <{tag}>", element.location)
        ends[tag] = _name(end, "link")
    origin = element.find("origin")
    xyz = _floats(origin, "xyz", 3, (0.0, 0.0, 0.0)) if origin is not None else (0.0, 0.0, 0.0)
    rpy = _floats(origin, "rpy", 3, (0.0, 0.0, 0.0)) if origin is not None else (0.0, 0.0, 0.0)
    axis_element = element.find("axis")
    axis = _floats(axis_element, "xyz", 3, (1.0, 0.0, 0.0)) if axis_element is not None else (1.0, 0.0, 0.0)
    if kind in MOVABLE:
        unit = unit_axis(axis)
        if unit is None:
            what = "a zero axis" if not any(axis) else \
                "an axis too small to give a direction (its largest component is denormal)"
            raise UrdfError(f"joint '{name}' has {what}",
                            (axis_element if axis_element is not None else element).location)
        axis = unit
    limit_element = element.find("limit")
    limit = None
    if limit_element is not None:
        limit = Limit(*(_optional_float(limit_element, k) for k in ("lower", "upper", "effort", "velocity")),
                      limit_element.location)
    mimic = element.find("mimic")
    return Joint(name, kind, ends["parent"], ends["child"], xyz, rpy, axis, limit,
                 mimic.attributes.get("joint", "?") if mimic is not None else None, element.location)


def read_robot(path: Path, shown: str | None = None) -> Robot:
    """Parse the URDF at ``path``; errors are located as ``shown`` (the
    name the user wrote, or the path)."""
    file = shown or str(path)
    try:
        with open(path, "rb") as handle:
            text = handle.read(MAX_FILE_BYTES + 1)
    except OSError as error:
        raise UrdfError(f"cannot read the URDF: {error.strerror}", Location(file, 1, 1)) from None
    if len(text) > MAX_FILE_BYTES:
        raise UrdfError(f"the URDF is larger than {MAX_FILE_BYTES} bytes", Location(file, 1, 1))
    root = _parse_xml(text, file)
    if root.tag != "robot":
        raise UrdfError(f"the root element is <{root.tag}>, not <robot>", root.location)
    links: dict[str, Location] = {}
    inertials: dict[str, Inertial] = {}
    joints: list[Joint] = []
    for element in root.children:
        if element.tag == "link":
            name = _name(element)
            if name in links:
                raise UrdfError(f"link '{name}' is declared twice (first at line "
                                f"{links[name].line})", element.location)
            links[name] = element.location
            inertial = _inertial(element)
            if inertial is not None:
                inertials[name] = inertial
        elif element.tag == "joint":
            joints.append(_joint(element))
    seen: dict[str, Joint] = {}
    for joint in joints:
        if joint.name in seen:
            raise UrdfError(f"joint '{joint.name}' is declared twice (first at line "
                            f"{seen[joint.name].location.line})", joint.location)
        seen[joint.name] = joint
        for end in (joint.parent, joint.child):
            if end not in links:
                raise UrdfError(f"joint '{joint.name}' names link '{end}', which the URDF does "
                                "not declare" + did_you_mean(end, links), joint.location)
    parent: dict[str, Joint] = {}
    for joint in joints:
        if joint.child in parent:
            raise UrdfError(f"link '{joint.child}' has two parents, joints "
                            f"'{parent[joint.child].name}' and '{joint.name}': the URDF has a loop "
                            "(a URDF is a tree)", joint.location)
        parent[joint.child] = joint
    return Robot(root.attributes.get("name", ""), file, links, tuple(joints), root.location,
                 inertials)


#: the attributes of <inertia>, in Inertial.inertia's order
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: a moment of inertia this far below zero (kg·m²) is an exporter's rounding
#: of a zero moment (iCub's r_hip_2 has ixx="-5.42101e-20"), not an error;
#: it is read as 0
MOMENT_ROUNDING = 1e-12


#: how far a principal moment may be below zero, or the triangle
#: inequality missed, relative to the largest entry of the tensor: exporters
#: round each entry to a few digits, so a thin rod's zero moment comes out as
#: -5e-19 (ANYmal's hatch) and its I1 + I2 = I3 as slightly less. Beyond it
#: the tensor is no body's: Romeo's hip has a moment of -0.0027 kg·m², and
#: PR2's sensor mount 0.01 > 0.002, the sum of the other two.
TENSOR_ROUNDING = 1e-6


def inertia_problem(inertia: tuple[float, ...]) -> str | None:
    """Why the tensor (ixx, ixy, ixz, iyy, iyz, izz) is not a rigid body's,
    or None: its principal moments must be positive (positive-definite, a
    moment within rounding of zero read as a thin rod's zero) and each at
    most the sum of the other two (I_x = ∫(y² + z²) dm, ...); MuJoCo
    refuses a body whose tensor is not, long after ``check`` passed."""
    xx, xy, xz, yy, yz, zz = inertia
    scale = max(abs(v) for v in inertia)
    if scale == 0.0:
        return None     # a point mass: no tensor given
    import numpy as np  # only this check needs numpy; the reader does not
    # scaled first, as the axes are: 1e200² overflows, 1e-200² underflows
    tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]) / scale
    moments = np.linalg.eigvalsh(tensor)
    slack = TENSOR_ROUNDING + MOMENT_ROUNDING / scale
    shown = ", ".join(f"{m * scale:.6g}" for m in moments)
    if min(moments) < -slack:
        return f"is not positive-definite (principal moments {shown} kg·m²)"
    total = float(sum(moments))
    for k in range(3):
        if moments[k] > total - moments[k] + slack:
            return ("breaks the triangle inequality: principal moment "
                    f"{moments[k] * scale:.6g} exceeds {(total - moments[k]) * scale:.6g}, the sum of "
                    "the other two")
    return None


#: the farthest a link's centre of mass may lie from its frame (m): the
#: largest robots' links (a crane's boom) are tens of metres long, so beyond
#: a kilometre it is an exporter's unit error (millimetres written as
#: metres) or garbage; left through, an origin of 1e6 m passed check and
#: broke simulate and compile with an unlocated line, and one of 1e308 put
#: infinities into the kinematics (a self-contradicting singular-set message)
MAX_INERTIAL_OFFSET = 1e3


def _inertial(link: _Element) -> Inertial | None:
    """A link's <inertial>: its <mass value>, <origin xyz rpy> and <inertia>;
    None without one or with a zero mass. A negative or non-finite mass, or
    a moment below -MOMENT_ROUNDING, is an error; a moment above that and
    below zero is read as 0."""
    element = link.find("inertial")
    if element is None:
        return None
    mass_element = element.find("mass")
    if mass_element is None:
        return None
    mass = _floats(mass_element, "value", 1, (0.0,))[0]
    if mass < 0:
        raise UrdfError(f"link '{_name(link)}' has a negative mass {mass:g}", mass_element.location)
    origin = element.find("origin")
    xyz = _floats(origin, "xyz", 3, (0.0, 0.0, 0.0)) if origin is not None else (0.0, 0.0, 0.0)
    if math.hypot(*xyz) > MAX_INERTIAL_OFFSET:
        raise UrdfError(f"link '{_name(link)}' has its centre of mass {math.hypot(*xyz):.3g} m from "
                        f"its frame (<inertial><origin xyz>); fmcc refuses one farther than "
                        f"{MAX_INERTIAL_OFFSET:g} m as no robot's (a length in mm read as m?)",
                        origin.location)
    rpy = _floats(origin, "rpy", 3, (0.0, 0.0, 0.0)) if origin is not None else (0.0, 0.0, 0.0)
    tensor = element.find("inertia")
    inertia = (0.0,) * 6
    location = tensor.location if tensor is not None else None
    if tensor is not None:
        inertia = tuple(_floats(tensor, key, 1, (0.0,))[0] for key in INERTIA_KEYS)
        if min(inertia[0], inertia[3], inertia[5]) < -MOMENT_ROUNDING:
            raise UrdfError(f"link '{_name(link)}' has a negative moment of inertia", tensor.location)
        inertia = tuple(max(value, 0.0) if key in ("ixx", "iyy", "izz") else value
                        for key, value in zip(INERTIA_KEYS, inertia))
    return Inertial(mass, xyz, rpy, inertia, location) if mass > 0 else None


class ChainError(ValueError):
    """A chain that cannot be cut from a robot: ``location`` is in the URDF,
    ``field`` the spec field that asked for it (``base`` or ``tip``)."""

    def __init__(self, message: str, location: Location, field: str):
        super().__init__(message)
        self.message = message
        self.location = location
        self.field = field


def chain(robot: Robot, base: str, tip: str) -> tuple[Joint, ...]:
    """The joints from link ``base`` down to link ``tip``, in order."""
    for field_name, link in (("base", base), ("tip", tip)):
        if link not in robot.links:
            raise ChainError(f"the URDF has no link '{link}'" + did_you_mean(link, robot.links),
                             robot.location, field_name)
    parent = robot.parent_joint
    joints: list[Joint] = []
    link, seen = tip, {tip}
    while link != base:
        if link not in parent:
            raise ChainError(f"link '{tip}' is not below link '{base}': going up from '{tip}' "
                             f"reaches the root '{link}' without passing '{base}'",
                             robot.links[tip], "tip")
        joint = parent[link]
        link = joint.parent
        if link in seen:
            raise ChainError(f"the joints above link '{tip}' form a cycle through '{link}'",
                             joint.location, "tip")
        seen.add(link)
        joints.append(joint)
    joints.reverse()
    for joint in joints:
        if joint.mimic is not None:
            raise ChainError(f"joint '{joint.name}' mimics joint '{joint.mimic}': mimic joints "
                             "are not supported (the chain would have a motor it cannot drive); "
                             "end the chain above it", joint.location, "tip")
        if joint.type in ("floating", "planar"):
            raise ChainError(f"joint '{joint.name}' is {joint.type}: a chain may hold revolute, "
                             "continuous, prismatic and fixed joints", joint.location, "tip")
    return tuple(joints)
