"""Flatten arm types and instances into one list of motors, twin drives,
virtual motors and arm coordinates with global names.

An arm type is declared once; each instance renames the type's local names
``X`` to ``X_<instance>`` and inlines its parameters. Expressions are renamed
on the AST (:func:`fmcc.spec.expr.substitute`), never as text. Constants of
the spec are inlined everywhere. An arm with a ``urdf:`` block gets its
motors from the URDF chain and the tip's pose as names its expressions may
use (:mod:`fmcc.schemes.function_modes.resolve.urdf_arm`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from fmcc.errors import SpecError, SpecPath, did_you_mean
from fmcc.spec import expr
from fmcc.schemes.function_modes.resolve.chain import FlatChain, spec_chain, urdf_chain
from fmcc.schemes.function_modes.resolve.urdf_arm import (TIP_NAMES, UrdfLimit, link_masses, placement_of,
                                                      tip_names, urdf_arm)
from fmcc.schemes.function_modes.spec import Arm, Motor, Spec, TwinDrive


@dataclass(frozen=True)
class FlatMotor:
    name: str
    model: Motor
    path: SpecPath
    #: FILE:LINE of the URDF <limit> whose effort gave the current limit
    current_source: str = ""


@dataclass(frozen=True)
class FlatPair:
    """A twin drive with global names (sum = right + left, diff = right − left)."""
    name: str
    right: str
    left: str
    sum: str
    diff: str
    path: SpecPath


@dataclass(frozen=True)
class FlatExpression:
    """A named expression (an arm coordinate, or one axis of a point or link)
    over the global virtual motor names."""
    name: str
    arm: str
    nodes: tuple[expr.Node, ...]
    path: SpecPath


@dataclass(frozen=True)
class FlatLink:
    name: str
    mass: float
    position: tuple[expr.Node, ...]
    path: SpecPath
    #: a URDF link's frame rotation (9 entries, row-major) and its inertia
    #: tensor in that frame (row-major); None for a point mass
    rotation: tuple[expr.Node, ...] | None = None
    inertia: tuple[float, ...] | None = None
    #: (virtual motor, world axis) of each revolute joint that turns it
    axes: tuple[tuple[str, tuple[expr.Node, ...]], ...] = ()


def _flat_link(link, name: str, path: SpecPath) -> FlatLink:
    """A URDF link (urdf_arm.UrdfLink) as the plant's rigid link ``name``."""
    return FlatLink(name, link.mass, link.centre, path, link.rotation, link.inertia, link.axes)


@dataclass(frozen=True)
class FlatSystem:
    motors: tuple[FlatMotor, ...]
    pairs: tuple[FlatPair, ...]
    virtual_order: tuple[str, ...]
    coordinates: tuple[FlatExpression, ...]
    points: tuple[FlatExpression, ...]
    links: tuple[FlatLink, ...]
    #: the files read besides the spec (URDFs), absolute, sorted
    sources: tuple[str, ...] = ()
    #: the limits read from the URDFs, with global names, in the arms'
    #: order and each arm's chain order (docs/robots.md)
    urdf_limits: tuple[UrdfLimit, ...] = ()
    #: the arms' bodies for the MuJoCo plant: URDF arms' and those with a
    #: ``chain:`` block, in the arms' order (resolve/chain.py)
    chains: tuple[FlatChain, ...] = ()


def constants_of(spec: Spec) -> dict[str, expr.Node]:
    return {name: expr.constant(value) for name, value in spec.constants.items()}


def parse(text, names, path, inline: dict[str, expr.Node]) -> expr.Node:
    """Parse with ``names`` plus the inlined constants, then inline them."""
    return expr.inline(expr.parse(text, set(names) | set(inline), path), inline, path)


def _default_order(motors: list[str], pairs: list[tuple[str, str, str, str]]) -> list[str]:
    """A single motor is its own virtual motor; a pair gives its sum then its
    diff, where its first motor is declared."""
    owner = {}
    for pair in pairs:
        owner[pair[0]] = owner[pair[1]] = pair
    order, placed = [], set()
    for name in motors:
        if name not in owner:
            order.append(name)
        elif owner[name] not in placed:
            order.extend(owner[name][2:4])
            placed.add(owner[name])
    return order


def _section(motors: list[Motor], pairs: list[TwinDrive], rename, path: SpecPath,
             order: list[str] | None, current_sources: dict[str, str] | None = None
             ) -> tuple[list[FlatMotor], list[FlatPair], list[str], dict[str, str]]:
    """Motors, pairs and virtual order of one section (top level or one instance);
    returns also the map from local virtual names to global ones.
    ``current_sources``: a motor's URDF source of its current limit."""
    sources = current_sources or {}
    flat_motors = [FlatMotor(rename(m.name), m, path + ("motors", i), sources.get(m.name, ""))
                   for i, m in enumerate(motors)]
    local_motors = [m.name for m in motors]
    flat_pairs = []
    for i, pair in enumerate(pairs):
        for j, name in enumerate(pair.motors):
            if name not in local_motors:
                raise SpecError(path + ("twin_drives", i, "motors", j), f"unknown motor '{name}'"
                                + did_you_mean(name, local_motors))
        flat_pairs.append(FlatPair(rename(pair.name), rename(pair.motors[0]), rename(pair.motors[1]),
                                   rename(pair.sum), rename(pair.diff), path + ("twin_drives", i)))
    default = _default_order(local_motors, [(p.motors[0], p.motors[1], p.sum, p.diff) for p in pairs])
    if order is not None:
        if sorted(order) != sorted(default):
            raise SpecError(path + ("virtual_order",), "virtual_order must list each virtual "
                            f"motor once: {', '.join(sorted(default))}")
    else:
        order = default
    local_virtual = {name: rename(name) for name in default}
    return flat_motors, flat_pairs, [rename(n) for n in order], local_virtual


def _constant_value(text, path: SpecPath, names, mapping) -> float:
    """The value of a constant expression (a placement) of the spec: exact
    in SymPy, then rounded once, the same on every machine."""
    node = expr.inline(expr.parse(text, names, path), mapping, path)
    return float(expr.to_sympy(node, {}))


def _tip_clash(names, path: SpecPath) -> None:
    for name in sorted(set(names) & set(TIP_NAMES)):
        raise SpecError(path, f"'{name}' is the tip's pose in a URDF arm's expressions; "
                        "rename the joint or parameter")


def flatten(spec: Spec, origin: Path | None = None) -> FlatSystem:
    """``origin``: the directory URDF paths are relative to (the spec's)."""
    origin = Path.cwd() if origin is None else origin
    robots: dict = {}   # each URDF file read once
    inline = constants_of(spec)
    constant = lambda text, path: _constant_value(text, path, set(inline), inline)
    # plain arms described by URDF bring their joints' motors to the top level
    plain_urdf = {}
    urdf_limits: dict[int, list[UrdfLimit]] = {}   # by arm index
    top_motors = list(spec.motors)
    top_sources: dict[str, str] = {}
    for i, arm in enumerate(spec.arms):
        if isinstance(arm, Arm) and arm.urdf is not None:
            built = urdf_arm(arm.urdf, ("arms", i, "urdf"), origin, robots, [])
            plain_urdf[i] = built
            urdf_limits[i] = list(built.limits)
            top_motors += built.motors
            top_sources.update(built.current_sources)
    motors, pairs, order, _ = _section(top_motors, spec.twin_drives, lambda n: n, (), None, top_sources)
    coordinates: list[FlatExpression] = []
    points: list[FlatExpression] = []
    links: list[FlatLink] = []
    plain_arms: list[tuple[int, Arm]] = []
    chains: dict[int, FlatChain] = {}   # by arm index
    types = {t.name: (i, t) for i, t in enumerate(spec.arm_types)}
    for i, arm in enumerate(spec.arms):
        if isinstance(arm, Arm):
            plain_arms.append((i, arm))
            continue
        if arm.type not in types:
            raise SpecError(("arms", i, "type"), f"unknown arm type '{arm.type}'")
        t_index, arm_type = types[arm.type]
        base = ("arm_types", t_index)
        for name in arm.parameters:
            if name not in arm_type.parameters:
                raise SpecError(("arms", i, "parameters", name), f"arm type '{arm_type.name}' "
                                f"has no parameter '{name}'")
        for name in arm_type.parameters:
            if name not in arm.parameters:
                raise SpecError(("arms", i, "parameters"), f"missing parameter '{name}'")
        rename = lambda n, suffix=arm.name: f"{n}_{suffix}"
        type_motors, current_sources = arm_type.motors, {}
        if arm_type.urdf is not None:
            if arm_type.twin_drives:
                raise SpecError(base + ("twin_drives",), "an arm type described by URDF drives "
                                "each joint by its own motor: twin drives are not supported")
            built = urdf_arm(arm_type.urdf, base + ("urdf",), origin, robots, arm_type.motors,
                             rename(""))
            type_motors, current_sources = built.motors, built.current_sources
            urdf_limits[i] = [replace(l, name=rename(l.name), joint=rename(l.joint)) for l in built.limits]
        elif not arm_type.motors:
            raise SpecError(base, "an arm type needs motors (or a urdf: block that brings them)")
        m, p, o, local_virtual = _section(type_motors, arm_type.twin_drives, rename, base,
                                          arm_type.virtual_order, current_sources)
        motors += m
        pairs += p
        order += o
        mapping = dict(inline)
        mapping.update({k: expr.Name(v) for k, v in local_virtual.items()})
        mapping.update({k: expr.constant(v) for k, v in arm.parameters.items()})
        names = set(local_virtual) | set(arm_type.parameters)
        known = set(inline) | set(arm_type.parameters)
        value = lambda text, path, known=known, mapping=mapping: _constant_value(text, path, known, mapping)
        if arm_type.urdf is not None:
            if arm_type.chain is not None:
                raise SpecError(base + ("chain",), "a URDF arm's chain is its URDF's")
            _tip_clash(names, base + ("urdf",))
            chains[i] = urdf_chain(arm.name, built.joints, placement_of(arm_type.urdf, base + ("urdf",), value),
                                   lambda joint: local_virtual[joint], base + ("urdf",))
            tips = {k: v for k, v in tip_names(built, arm_type.urdf, base + ("urdf",),
                                               lambda joint: local_virtual[joint], value).items()
                    if k in TIP_NAMES or k not in names | set(mapping)}
            mapping.update(tips)
            names |= set(tips)

        def parse_local(text, path):
            return expr.inline(expr.parse(text, names | set(inline), path), mapping, path)
        if arm_type.chain is not None:
            chains[i] = spec_chain(arm.name, arm_type.chain, base + ("chain",), parse_local, value)
        for name, text in arm_type.coordinates.items():
            path = base + ("coordinates", name)
            coordinates.append(FlatExpression(rename(name), arm.name, (parse_local(text, path),), path))
        for name, vector in arm_type.points.items():
            path = base + ("points", name)
            points.append(FlatExpression(rename(name), arm.name,
                                         tuple(parse_local(v, path + (k,)) for k, v in enumerate(vector)), path))
        for k, link in enumerate(arm_type.links):
            path = base + ("links", k)
            links.append(FlatLink(rename(link.name), link.mass,
                                  tuple(parse_local(v, path + ("position", j))
                                        for j, v in enumerate(link.position)), path))
        if arm_type.urdf is not None:
            declared = {link.name for link in arm_type.links}
            for link in link_masses(built, arm_type.urdf, base + ("urdf",),
                                    lambda joint: local_virtual[joint], value):
                if link.name in declared:
                    raise SpecError(base + ("links",), f"link '{link.name}' is declared here and "
                                    "in the URDF: rename it, or set urdf.masses: false")
                links.append(_flat_link(link, rename(link.name), base + ("urdf", "masses")))
    seen: set[str] = set()
    for motor in motors:
        if motor.name in seen:
            raise SpecError(motor.path + ("name",), f"duplicate motor name '{motor.name}'")
        seen.add(motor.name)
    virtual = set(order)
    for i, arm in plain_arms:
        names, mapping = virtual, inline
        if i in plain_urdf:
            _tip_clash(virtual, ("arms", i, "urdf"))
            tips = tip_names(plain_urdf[i], arm.urdf, ("arms", i, "urdf"), lambda joint: joint, constant)
            links += [_flat_link(link, link.name, ("arms", i, "urdf", "masses")) for link
                      in link_masses(plain_urdf[i], arm.urdf, ("arms", i, "urdf"), lambda joint: joint,
                                     constant)]
            tips = {k: v for k, v in tips.items() if k in TIP_NAMES or k not in virtual | set(inline)}
            names, mapping = virtual | set(tips), {**inline, **tips}
            if arm.chain is not None:
                raise SpecError(("arms", i, "chain"), "a URDF arm's chain is its URDF's")
            chains[i] = urdf_chain(arm.name, plain_urdf[i].joints,
                                   placement_of(arm.urdf, ("arms", i, "urdf"), constant),
                                   lambda joint: joint, ("arms", i, "urdf"))
        elif arm.chain is not None:
            chains[i] = spec_chain(arm.name, arm.chain, ("arms", i, "chain"),
                                   lambda text, path: parse(text, virtual, path, inline), constant)
        for name, text in arm.coordinates.items():
            path = ("arms", i, "coordinates", name)
            coordinates.append(FlatExpression(name, arm.name, (parse(text, names, path, mapping),), path))
    # keep the arms' declared order for coordinates
    arm_order = {arm.name: i for i, arm in enumerate(spec.arms)}
    coordinates.sort(key=lambda c: arm_order[c.arm])
    return FlatSystem(tuple(motors), tuple(pairs), tuple(order), tuple(coordinates),
                      tuple(points), tuple(links), tuple(sorted(str(f) for f in robots)),
                      tuple(l for i in sorted(urdf_limits) for l in urdf_limits[i]),
                      tuple(chains[i] for i in sorted(chains)))
