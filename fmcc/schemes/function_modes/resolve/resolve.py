"""Resolve validated spec models into the frozen IR.

Checks every cross-reference and raises :class:`~fmcc.errors.SpecError` on
the node at fault: names used before they are declared, duplicate names,
modes that are not linear combinations of arm coordinates, a square aTv
(eq. 21 needs as many arm coordinates as virtual motors), duplicate
priorities in a role, limits on unknown coordinates.

Independent mistakes are all reported (:class:`~fmcc.errors.Collector`, as
:class:`~fmcc.errors.SpecErrors`), in three tiers, each run only when the
one before it found nothing, because its checks use what that one builds:

1. the names of expressions, the motors, twin drives and arm coordinates
   (the layers every expression refers to);
2. the named modes, then every function, limit and role and the nominal
   configuration, each on its own (a mode that fails would make the
   functions that use it fail again, so functions wait for the modes, and
   the roles wait for the function names to be unique);
3. the simulation section, item by item (it names functions, roles, limits).
"""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import sympy as sp

from fmcc.errors import Collector, SpecError, SpecPath, did_you_mean, shorten
from fmcc.schemes.function_modes.ir import (BodyIR, ChainIR, ChainJointIR, CheckIR, ContactIR, FunctionIR,
                                                 LimitIR, LinkIR, MotorIR, ObserversIR, RoleIR, SimulationIR,
                                                 SpringIR, SurfaceIR, SystemIR)
from fmcc.schemes.function_modes.resolve.bilateral import bilateral_ir, communication_ir
from fmcc.schemes.function_modes.resolve.chain import motor_ratio, virtual_symbols
from fmcc.schemes.function_modes.resolve.flatten import FlatPair, FlatSystem, constants_of, flatten, parse
from fmcc.spec import expr
from fmcc.spec.types import sample_count
from fmcc.schemes.function_modes.verify.uncertainty import validate as validate_uncertainty
from fmcc.schemes.function_modes.spec import Arm, Limit, LimitGains, Spec


#: the kinds of name the generated header spells in capitals
#: (``P_FUNCTION_GRASP``, ``P_ROLE_CARRY``, ``P_LIMIT_B_POSITION``)
_MACRO_PREFIX = {"function": "FUNCTION", "role": "ROLE", "limit": "LIMIT"}


def _unique(items, path: SpecPath, what: str) -> dict[str, int]:
    """Map names to indices; a repeated name is an error at its second use,
    and so, for the names the header spells in capitals, is one that
    differs from an earlier one only in case."""
    seen: dict[str, int] = {}
    capitals: dict[str, str] = {}
    for i, item in enumerate(items):
        if item.name in seen:
            raise SpecError(path + (i, "name"), f"duplicate {what} name '{item.name}'")
        _same_capitals(item.name, capitals, path + (i, "name"), what)
        seen[item.name] = i
    return seen


def _same_capitals(name: str, capitals: dict[str, str], path: SpecPath, what: str) -> None:
    """Refuse ``name`` if an earlier name in ``capitals`` (capitalised →
    name) has the same capitals, where the header spells them so."""
    if what not in _MACRO_PREFIX:
        return
    earlier = capitals.setdefault(name.upper(), name)
    if earlier != name:
        raise SpecError(path, f"{what} name '{name}' differs from '{earlier}' only in case: the "
                        f"generated header would define {_MACRO_PREFIX[what]}_{name.upper()} "
                        "for both; rename one")


def _expression_name(name: str, path: SpecPath, what: str, *, in_time: bool = False,
                     at_key: bool = False) -> None:
    """Refuse a declared name that would shadow a built-in of expressions
    (``pi``, ``sin``), or, for names inlined into expressions of time
    (constants, named modes), the time ``t``."""
    reason = expr.reserved_name(name)
    if reason is None and in_time and name == "t":
        reason = "'t' is the time in the scenario's expressions"
    if reason:
        raise SpecError(path, f"{what} name '{name}' is not allowed: {reason}", at_key=at_key)


def _check_expression_names(spec: Spec) -> None:
    """Every name a spec declares for use in expressions is refused where it
    is declared if it would shadow a built-in (:func:`_expression_name`)."""
    # (name, path, what, inlined into expressions of time, the name is a key)
    declared = [(n, ("constants", n), "constant", True, True) for n in spec.constants]
    declared += [(n, ("modes", n), "mode", True, True) for n in spec.modes]
    sections = [((), spec.motors, spec.twin_drives)]
    sections += [(("arm_types", i), t.motors, t.twin_drives) for i, t in enumerate(spec.arm_types)]
    for base, motors, pairs in sections:
        declared += [(m.name, base + ("motors", k, "name"), "motor", False, False)
                     for k, m in enumerate(motors)]
        declared += [(getattr(p, side), base + ("twin_drives", k, side), "virtual motor", False, False)
                     for k, p in enumerate(pairs) for side in ("sum", "diff")]
    for i, arm_type in enumerate(spec.arm_types):
        declared += [(n, ("arm_types", i, "parameters", k), "parameter", False, False)
                     for k, n in enumerate(arm_type.parameters)]
    for i, arm in enumerate(spec.arms):
        if isinstance(arm, Arm):
            declared += [(n, ("arms", i, "coordinates", n), "arm coordinate", False, True)
                         for n in arm.coordinates]
    found = Collector()
    for name, path, what, in_time, at_key in declared:
        found.attempt(_expression_name, name, path, what, in_time=in_time, at_key=at_key)
    found.raise_any()


def _virtual_layer(flat: FlatSystem) -> tuple[tuple[str, ...], sp.ImmutableMatrix]:
    """Virtual motor names and vTr (eqs. 25–28).

    A motor outside any twin drive is its own virtual motor (same name); a
    twin drive ``(R, L)`` gives ``sum = R + L`` and ``diff = R − L`` (H2); the
    order of the virtual motors is the flattened ``virtual_order`` (vSr, eq. 27).
    """
    motors = {motor.name: i for i, motor in enumerate(flat.motors)}   # unique (flatten)
    owner: dict[str, FlatPair] = {}
    rows: dict[str, dict[int, int]] = {}
    names_seen: set[str] = set()
    for pair in flat.pairs:
        if pair.name in names_seen:
            raise SpecError(pair.path + ("name",), f"duplicate twin drive name '{pair.name}'")
        names_seen.add(pair.name)
        for j, name in enumerate((pair.right, pair.left)):
            where = pair.path + ("motors", j)   # the motor exists (flatten checked it)
            if name in owner:
                raise SpecError(where, f"motor '{name}' is already in twin drive '{owner[name].name}'")
            owner[name] = pair
        if pair.right == pair.left:
            raise SpecError(pair.path + ("motors",), "a twin drive needs two different motors")
        if pair.sum == pair.diff:
            raise SpecError(pair.path + ("diff",), "sum and diff need different names")
        rows[pair.sum] = {motors[pair.right]: 1, motors[pair.left]: 1}
        rows[pair.diff] = {motors[pair.right]: 1, motors[pair.left]: -1}
    for name, index in motors.items():
        if name not in owner:
            rows[name] = {index: 1}
    names = list(flat.virtual_order)
    for i, name in enumerate(names):
        if name in names[:i]:
            raise SpecError(("twin_drives",), f"virtual motor name '{name}' is used twice "
                            "(a single motor keeps its own name as a virtual motor)")
    M = len(motors)
    vTr = sp.zeros(M, M)
    for i, name in enumerate(names):
        for j, value in rows[name].items():
            vTr[i, j] = value
    return tuple(names), sp.ImmutableMatrix(vTr)


def linear_row(text, names: tuple[str, ...], path: SpecPath, what: str,
               inline: dict | None = None) -> tuple[Fraction, ...]:
    """Coefficients of a linear combination such as ``"x_A - x_B"`` (exact);
    ``inline`` maps constants and named modes to their ASTs."""
    node = parse(text, names, path, inline or {})
    symbols = {n: sp.Symbol(n) for n in names}
    value = sp.expand(expr.to_sympy(node, symbols))
    row = []
    for name in names:
        coefficient = sp.diff(value, symbols[name])
        if coefficient.free_symbols or not coefficient.is_Rational:
            raise SpecError(path, f"{what} must be a linear combination of {', '.join(names[:4])}"
                            f"{', …' if len(names) > 4 else ''} with constant coefficients; "
                            f"{shorten(text)!r} is not")
        row.append(Fraction(int(coefficient.p), int(coefficient.q)))
        try:
            finite = math.isfinite(float(row[-1]))
        except OverflowError:
            finite = False
        if not finite:
            raise SpecError(path, f"the coefficient of {name} in {what} {shorten(text)!r} overflows a double")
    rest = sp.simplify(value - sum(sp.Rational(c.numerator, c.denominator) * symbols[n]
                                   for c, n in zip(row, names)))
    if rest != 0:
        raise SpecError(path, f"{what} must not have a constant term ({shorten(rest)})")
    if not any(row):
        raise SpecError(path, f"{what} {shorten(text)!r} is zero")
    return tuple(row)


def _row_expression(row: tuple[Fraction, ...], names: tuple[str, ...]) -> expr.Node:
    """The AST Σ c_i·name_i of an exact row (for inlining named modes)."""
    node = None
    for c, name in zip(row, names):
        if c:
            term = expr.Binary("*", expr.Binary("/", expr.Number(str(c.numerator)),
                                                expr.Number(str(c.denominator))), expr.Name(name))
            node = term if node is None else expr.Binary("+", node, term)
    return node


def _function_ir(function, index: int, a_names, inline) -> FunctionIR:
    path = ("functions", index)
    mode = linear_row(function.mode, a_names, path + ("mode",), "a mode", inline)
    given = tuple(sorted((k, float(v)) for k, v in function.gains.model_dump().items()))
    # gains asked for by a bandwidth are chosen by the tune stage (tune.py)
    by_bandwidth = "bandwidth_hz" in dict(given)
    return FunctionIR(function.name, index, function.kind, mode, () if by_bandwidth else given,
                      float(getattr(function, "reference", 0.0)), path, function.unit,
                      given if by_bandwidth else None)


#: the largest bound a limit may have: the harness plans a move of about
#: 1.5·(bound − value)/rate into it, which must stay a finite double
MAX_BOUND = 1e100


def _limit_ir(limit, index, r_names, v_names, a_names, release_band: float,
              path: SpecPath | None = None) -> LimitIR:
    path = ("limits", index) if path is None else path
    layer = {"motor_velocity": ("real motor", r_names),
             "virtual_position": ("virtual motor", v_names),
             "arm_position": ("arm coordinate", a_names)}[limit.kind]
    what, names = layer
    if limit.target not in names:
        raise SpecError(path + ("target",), f"unknown {what} '{limit.target}' for the "
                        f"{limit.kind} limit" + did_you_mean(limit.target, names))
    for side in ("lower", "upper"):
        bound = getattr(limit, side)
        if abs(bound) > MAX_BOUND:
            raise SpecError(path + (side,), f"bound {bound:g} is beyond ±{MAX_BOUND:g}: the "
                            "harness's drive into the limit would overflow; for a side that "
                            "needs no limit give a large finite bound such as 1e6")
    if not limit.lower < limit.upper:
        raise SpecError(path + ("upper",), f"upper bound {limit.upper} must exceed lower bound {limit.lower}")
    is_position = limit.kind != "motor_velocity"
    if is_position and limit.gains.K_p is None:
        raise SpecError(path + ("gains",), "a position limit needs gains K_p and K_v")
    if not is_position and limit.gains.K_p is not None:
        raise SpecError(path + ("gains", "K_p"), "a velocity limit takes only K_v")
    return LimitIR(limit.name, index, limit.kind, limit.target, names.index(limit.target),
                   limit.lower, limit.upper, limit.priority,
                   float(limit.gains.K_p or 0.0), limit.gains.K_v, limit.tolerance, path,
                   release_band * (limit.upper - limit.lower))


def _role_ir(role, index, function_index) -> RoleIR:
    path = ("roles", index, "functions")
    by_priority: dict[int, str] = {}
    for name, priority in role.functions.items():
        if name not in function_index:
            raise SpecError(path + (name,), f"unknown function '{name}'" +
                            did_you_mean(name, function_index), at_key=True)
        if priority in by_priority:
            raise SpecError(path + (name,), f"priority {priority} is given to both "
                            f"'{by_priority[priority]}' and '{name}'; priorities in a role "
                            "must be distinct (1 is the highest)")
        by_priority[priority] = name
    order = sorted(by_priority)
    return RoleIR(role.name, index, tuple(function_index[by_priority[p]] for p in order),
                  tuple(order), ("roles", index))


def _named_values(values: dict[str, float], names: tuple[str, ...], path: SpecPath,
                  what: str) -> tuple[float, ...]:
    found = Collector()
    for key in values:
        if key not in names:
            found.errors.append(SpecError(path + (key,), f"unknown {what} '{key}'"
                                          + did_you_mean(key, names)))
    found.raise_any()
    return tuple(float(values.get(n, 0.0)) for n in names)


def _simulation_ir(spec: Spec, ir_parts: dict) -> SimulationIR | None:
    """The simulation section; every item's mistake is reported (tier 3)."""
    sim = spec.simulation
    if sim is None:
        return None
    found = Collector()
    found.attempt(sample_count, sim.duration, spec.sample_time, ("simulation", "duration"))
    r_names, v_names, a_names, vTr = (ir_parts[k] for k in ("r", "v", "a", "vTr"))
    motors, functions, roles, limits = (ir_parts[k] for k in ("motors", "functions", "roles", "limits"))
    q_v0 = found.attempt(_named_values, sim.initial, v_names, ("simulation", "initial"), "virtual motor")
    for name in sim.plant.motors:
        if name not in r_names:
            found.errors.append(SpecError(("simulation", "plant", "motors", name), f"unknown motor "
                                          f"'{name}'" + did_you_mean(name, r_names), at_key=True))
    plant = [sim.plant.motors.get(m.name) for m in motors]
    defaults = sim.plant.motor_defaults
    found.attempt(_unique, sim.plant.springs, ("simulation", "plant", "springs"), "spring")
    springs = []
    for i, spring in enumerate(sim.plant.springs):
        mode = found.attempt(linear_row, spring.mode, a_names,
                             ("simulation", "plant", "springs", i, "mode"), "a spring's mode")
        path = ("simulation", "plant", "springs", i)
        if spring.law == "hunt_crossley" and not spring.one_sided:
            found.errors.append(SpecError(path + ("law",), f"spring '{spring.name}': a Hunt–Crossley "
                                          "tissue only pushes (one_sided: true)"))
        if spring.law == "linear" and "exponent" in spring.model_fields_set:
            found.errors.append(SpecError(path + ("exponent",), f"spring '{spring.name}': an exponent "
                                          "is a Hunt–Crossley tissue's (law: hunt_crossley)"))
        springs.append(SpringIR(spring.name, mode, spring.rest, spring.stiffness,
                                spring.damping, spring.one_sided, spring.law,
                                spring.exponent if spring.law == "hunt_crossley" else 1.0))
    forces = []
    for i, force in enumerate(sim.plant.external_forces):
        path = ("simulation", "plant", "external_forces", i)
        if force.coordinate not in a_names:
            found.errors.append(SpecError(path + ("coordinate",), f"unknown arm coordinate "
                                          f"'{force.coordinate}'" + did_you_mean(force.coordinate, a_names)))
            continue
        forces.append((a_names.index(force.coordinate),
                       found.attempt(parse, force.force, {"t"}, path + ("force",), ir_parts["inline"])))
    # each operator's hand: a two-sided spring on its coordinate and the
    # force of its intent (stiffness × x_h(t)) or its profile
    taken = {s.name for s in sim.plant.springs}
    for i, operator in enumerate(sim.plant.operators):
        path = ("simulation", "plant", "operators", i)
        if operator.name in taken:   # its spring is named after it
            found.errors.append(SpecError(path + ("name",), f"duplicate spring or operator name '{operator.name}'"))
        taken.add(operator.name)
        if operator.coordinate not in a_names:
            found.errors.append(SpecError(path + ("coordinate",), f"unknown arm coordinate "
                                          f"'{operator.coordinate}'" + did_you_mean(operator.coordinate, a_names)))
            continue
        k = a_names.index(operator.coordinate)
        springs.append(SpringIR(operator.name, tuple(Fraction(int(j == k)) for j in range(len(a_names))), 0.0,
                                operator.stiffness, operator.damping, False))
        drive = "intent" if operator.intent is not None else "force"
        node = found.attempt(parse, getattr(operator, drive), {"t"}, path + (drive,), ir_parts["inline"])
        if node is not None:
            forces.append((k, expr.Binary("*", expr.constant(operator.stiffness), node) if drive == "intent"
                           else node))
    function_index = {f.name: f.index for f in functions}
    references: list = [None] * len(functions)
    for name, text in sim.references.items():
        path = ("simulation", "references", name)
        if name not in function_index:
            found.errors.append(SpecError(path, f"unknown function '{name}'"
                                          + did_you_mean(name, function_index), at_key=True))
        elif functions[function_index[name]].latched:
            found.errors.append(SpecError(path, f"'{name}' is a {functions[function_index[name]].kind} "
                                          "function: its reference is latched when its role starts"))
        else:
            references[function_index[name]] = found.attempt(parse, text, {"t"}, path, ir_parts["inline"])
    role_index = {r.name: r.index for r in roles}
    schedule = []
    for i, switch in enumerate(sim.roles):
        if switch.role not in role_index:
            found.errors.append(SpecError(("simulation", "roles", i, "role"), f"unknown role "
                                          f"'{switch.role}'" + did_you_mean(switch.role, role_index)))
        if i and switch.at <= sim.roles[i - 1].at:
            found.errors.append(SpecError(("simulation", "roles", i, "at"),
                                          "role switches must be in time order"))
        schedule.append((switch.at, role_index.get(switch.role, 0)))
    if not schedule or schedule[0][0] > 0:
        schedule.insert(0, (0.0, 0))
    checks = []
    for i, check in enumerate(sim.checks):
        if check.function not in function_index:
            found.errors.append(SpecError(("simulation", "checks", i, "function"), f"unknown function "
                                          f"'{check.function}'" + did_you_mean(check.function, function_index)))
            continue
        stop = sim.duration if check.stop is None else check.stop
        checks.append(CheckIR(check.kind, function_index[check.function], check.start, stop, check.tolerance))
    limit_index = {l.name: l.index for l in limits}
    engaged = []
    for i, name in enumerate(sim.engaged_limits):
        if name not in limit_index:
            found.errors.append(SpecError(("simulation", "engaged_limits", i), f"unknown limit '{name}'"
                                          + did_you_mean(name, limit_index)))
            continue
        engaged.append(limit_index[name])
    bodies, contacts, body_forces = found.attempt(_bodies_ir, spec, ir_parts) or ((), (), ())
    surfaces = found.attempt(_surfaces_ir, spec, ir_parts) or ()
    interference = []
    for name, bound in sim.interference.items():
        if name not in role_index:
            found.errors.append(SpecError(("simulation", "interference", name), f"unknown role '{name}'"
                                          + did_you_mean(name, role_index), at_key=True))
            continue
        interference.append((role_index[name], bound))
    found.raise_any()
    q_r0 = tuple(float(x) for x in vTr.inv() * sp.Matrix(q_v0))
    return SimulationIR(
        sim.duration, sim.substeps, q_r0,
        tuple(p.inertia if p else m.inertia * defaults.inertia_factor for p, m in zip(plant, motors)),
        tuple(p.viscous if p else defaults.viscous for p in plant),
        tuple(p.coulomb if p else defaults.coulomb for p in plant),
        sim.plant.coulomb_smoothing, tuple(springs), tuple(forces), tuple(references),
        tuple(schedule), tuple(checks), tuple(engaged), sim.plant.gravity,
        sim.plant.link_mass_factor, bodies, contacts, body_forces, tuple(interference), surfaces,
        tuple(p.torque_constant if p and p.torque_constant is not None
              else m.torque_constant * (1.0 if p else defaults.torque_constant_factor)
              for p, m in zip(plant, motors)))


def _bodies_ir(spec: Spec, parts: dict):
    """Free bodies, contacts between arm points and bodies, forces on bodies."""
    plant = spec.simulation.plant
    base = ("simulation", "plant")
    bodies = tuple(BodyIR(b.name, b.mass, tuple(b.initial), tuple(b.inertia) if b.inertia else None,
                          (b.shape.type, tuple(b.shape.size)) if b.shape else None)
                   for b in plant.free_bodies)
    body_index = _unique(plant.free_bodies, base + ("free_bodies",), "free body")
    points = {p.name: p for p in parts["flat"].points}
    inline = parts["inline"]
    contacts = []
    for i, contact in enumerate(plant.contacts):
        path = base + ("contacts", i)
        if contact.point not in points:
            raise SpecError(path + ("point",), f"unknown point '{contact.point}'"
                            + did_you_mean(contact.point, points))
        if contact.body not in body_index:
            raise SpecError(path + ("body",), f"unknown free body '{contact.body}'")
        normal = [float(expr.to_sympy(parse(v, (), path + ("normal", k), inline), {}))
                  for k, v in enumerate(contact.normal)]
        length = sum(v * v for v in normal) ** 0.5
        if length == 0:
            raise SpecError(path + ("normal",), "the normal must not be zero")
        contacts.append(ContactIR(points[contact.point].nodes, body_index[contact.body],
                                  tuple(v / length for v in normal), contact.radius,
                                  contact.stiffness, contact.damping, contact.point, contact.friction))
    forces = []
    for i, force in enumerate(plant.body_forces):
        path = base + ("body_forces", i)
        if force.body not in body_index:
            raise SpecError(path + ("body",), f"unknown free body '{force.body}'")
        forces.append((body_index[force.body],
                       tuple(parse(v, {"t"}, path + ("force", k), inline) for k, v in enumerate(force.force))))
    return bodies, tuple(contacts), tuple(forces)


def _surfaces_ir(spec: Spec, parts: dict) -> tuple[SurfaceIR, ...]:
    """The fixed surfaces and the arm points each pushes (issue 28)."""
    plant = spec.simulation.plant
    base = ("simulation", "plant", "surfaces")
    _unique(plant.surfaces, base, "surface")
    points = {p.name: p for p in parts["flat"].points}
    inline = parts["inline"]
    surfaces = []
    for i, surface in enumerate(plant.surfaces):
        path = base + (i,)

        def numbers(key, values):
            return tuple(float(expr.to_sympy(parse(v, (), path + (key, k), inline), {}))
                         for k, v in enumerate(values))

        def unit(key):
            v = numbers(key, getattr(surface, key))
            length = sum(x * x for x in v) ** 0.5
            if length == 0:
                raise SpecError(path + (key,), f"the {key} must not be zero")
            return tuple(x / length for x in v)
        touched = []
        bodies = {b.name: i for i, b in enumerate(plant.free_bodies)}
        held = []
        for k, name in enumerate(surface.points):
            if name in bodies and name not in points:
                shape = plant.free_bodies[bodies[name]].shape
                if shape is None or shape.type != "sphere":
                    raise SpecError(path + ("points", k), f"free body '{name}' on a surface needs a sphere "
                                    "shape (shape: {type: sphere, size: [r]}): fmcc's plant touches it at "
                                    "its centre less r")
                held.append((bodies[name], shape.size[0]))
                continue
            if name not in points:
                raise SpecError(path + ("points", k), f"unknown point '{name}'"
                                + did_you_mean(name, list(points) + list(bodies)))
            touched.append((name, points[name].nodes))
        if len(set(surface.points)) != len(surface.points):
            raise SpecError(path + ("points",), f"surface '{surface.name}' names a point twice")
        shape = {}
        if surface.shape == "plane":
            shape["normal"] = unit("normal")
        elif surface.shape == "box":
            shape["half_sizes"] = tuple(surface.half_sizes)
            if surface.rotation is not None:
                roll, pitch, yaw = numbers("rotation", surface.rotation)
                R = sp.rot_axis3(-yaw) * sp.rot_axis2(-pitch) * sp.rot_axis1(-roll)   # R = Rz Ry Rx
                shape["rotation"] = tuple(float(v) for v in R)
        else:
            shape.update(radius=surface.radius, half_height=surface.half_height, axis=unit("axis"))
        surfaces.append(SurfaceIR(surface.name, surface.shape, numbers("position", surface.position),
                                  surface.stiffness, surface.damping, surface.friction, tuple(touched),
                                  bodies=tuple(held), **shape))
    return tuple(surfaces)


def _chains_ir(flat: FlatSystem, v_names: tuple[str, ...], vTr: sp.ImmutableMatrix) -> tuple[ChainIR, ...]:
    """Each chain joint's angle as a fixed ratio to the real motors: the
    angle must be linear in the virtual motors (exact, in SymPy), and
    q_v = vTr q_r turns its row into one over the real motors."""
    symbols = virtual_symbols(v_names)
    env = dict(zip(v_names, symbols))
    chains = []
    for chain in flat.chains:
        joints = []
        for joint in chain.joints:
            coupling, offset = (), 0.0
            if joint.angle is not None:
                ratio = motor_ratio(expr.to_sympy(joint.angle, env), symbols, vTr)
                if ratio is None:
                    raise SpecError(joint.path + ("angle",), "a joint's angle must be linear in the "
                                    "virtual motors (the MuJoCo plant couples it to the motors by a "
                                    "fixed ratio)")
                coupling, offset = ratio
            joints.append(ChainJointIR(joint.name, joint.type, joint.xyz, joint.rpy, joint.axis,
                                       coupling, offset))
        chains.append(ChainIR(chain.arm, chain.placement.R, chain.placement.p, tuple(joints)))
    return tuple(chains)


def _expand_limits(spec: Spec) -> list[tuple[object, SpecPath]]:
    """Limits with ``targets`` become one limit per target, NAME_TARGET, with
    consecutive priorities from the limit's own, in the list's order. The
    priorities a spec writes are kept as written: where an expansion's
    collides with another limit's, resolve refuses it at that limit's
    priority (docs/design-choices.md, "Performance limits")."""
    expanded = []
    for i, limit in enumerate(spec.limits):
        path = ("limits", i)
        if (limit.target is None) == (not limit.targets):
            raise SpecError(path, "a limit needs either 'target' or 'targets'")
        if limit.target is not None:
            expanded.append((limit, path))
            continue
        for k, target in enumerate(limit.targets):
            expanded.append((limit.model_copy(update={
                "name": f"{limit.name}_{target}", "target": target, "targets": [],
                "priority": limit.priority + k}), path))
    return expanded


def _target_groups(spec: Spec) -> dict[str, str]:
    """Each limit expanded from a ``targets:`` list, by its name: a clause
    saying which priorities its list takes, for a collision's message."""
    groups = {}
    for limit in spec.limits:
        if limit.target is None and limit.targets:
            first, last = limit.priority, limit.priority + len(limit.targets) - 1
            taken = f"priority {first}" if first == last else f"priorities {first} to {last}"
            clause = (f" ('{limit.name}' with {len(limit.targets)} targets takes {taken}, one per "
                      f"target in order: number the other limits outside them)")
            groups.update({f"{limit.name}_{target}": clause for target in limit.targets})
    return groups


def _urdf_limits(expanded: list[tuple[object, SpecPath]], flat: FlatSystem) -> list[tuple[object, SpecPath, str]]:
    """The URDF's limits (docs/robots.md, "Limits from the URDF") that no
    limit of the spec replaces (same kind and target), as spec limits with
    priorities after the spec's own, in the arms' order and chain order."""
    taken = {(limit.kind, limit.target) for limit, _ in expanded}
    priority = max((limit.priority for limit, _ in expanded), default=0)
    made = []
    for l in flat.urdf_limits:
        if (l.kind, l.joint) in taken:
            continue
        priority += 1
        gains = LimitGains(K_v=l.K_v) if l.K_p is None else LimitGains(K_p=l.K_p, K_v=l.K_v)
        made.append((Limit(name=l.name, kind=l.kind, target=l.joint, lower=l.lower, upper=l.upper,
                           priority=priority, gains=gains, tolerance=l.tolerance), l.path, l.source))
    return made


def _single_motor(row) -> int | None:
    """The real motor a constant row of fTr is a multiple of (e_k), or None."""
    nonzero = [j for j, value in enumerate(row) if value != 0]
    return nonzero[0] if len(nonzero) == 1 else None


def _position_motor(limit: LimitIR, vTr: sp.ImmutableMatrix, fk, v_names) -> int | None:
    """The real motor k whose angle alone a position limit's variable moves
    with, its row c·e_k constant (eqs. 13, 14), or None: a virtual motor
    whose row of vTr is c·e_k, or an arm coordinate linear in one such
    virtual motor (a joint angle as a coordinate, ``elbow: panda_joint3``)."""
    if limit.kind == "virtual_position":
        return _single_motor(vTr[limit.target_index, :])
    node = fk[limit.target_index]
    used = [v for v in expr.names_in(node) if v in v_names]
    if len(used) != 1:
        return None
    symbol = sp.Symbol(used[0])
    try:
        slope = sp.diff(expr.to_sympy(node, {used[0]: symbol}), symbol)
    except (KeyError, TypeError, ValueError):
        return None
    if slope.free_symbols or slope == 0:
        return None
    return _single_motor(vTr[v_names.index(used[0]), :])


def _held_by(limits: tuple[LimitIR, ...], vTr: sp.ImmutableMatrix, fk, v_names) -> tuple[LimitIR, ...]:
    """Each motor_velocity limit's ``held_by``: the first position limit (in
    priority order) whose variable moves with its motor alone. Holding that
    position at its bound holds the motor's speed at zero, so the velocity
    limit needs no function of its own while both are engaged
    (docs/design-choices.md, "A position and a velocity limit on one joint")."""
    motors = {}
    for limit in limits:
        if limit.kind != "motor_velocity":
            k = _position_motor(limit, vTr, fk, v_names)
            if k is not None:
                motors.setdefault(k, limit.index)
    return tuple(replace(limit, held_by=motors.get(limit.target_index, -1))
                 if limit.kind == "motor_velocity" else limit for limit in limits)


#: a branch's centre is a multiple of this (an eighth of a turn): the cut
#: needs no more precision, a coordinate whose box is about 0 keeps its
#: plain atan2, and cos c, sin c are exact or √½ (correctly rounded on
#: every machine, unlike libm's sin and cos)
BRANCH_STEP = math.pi / 4


def box_centre(nominal, limits) -> tuple[float, ...]:
    """The middle of the limits' box: each virtual motor a virtual_position
    limit bounds at the middle of its bounds (of their intersection, where
    several bound it), the others at their nominal values."""
    lower, upper = {}, {}
    for limit in limits:
        if limit.kind == "virtual_position":
            k = limit.target_index
            lower[k] = max(lower.get(k, -math.inf), limit.lower)
            upper[k] = min(upper.get(k, math.inf), limit.upper)
    return tuple((lower[k] + upper[k]) / 2 if k in lower and lower[k] <= upper[k] else q
                 for k, q in enumerate(nominal))


def branch_centre(node: expr.Node, v_names, centre, nominal) -> float | None:
    """Where an arm coordinate computed by atan2 (a URDF tip's roll and yaw,
    a hand-written ``atan2(...)``) has its branch centred: its value at the
    configuration ``centre`` (:func:`box_centre`), rounded to a multiple of
    ``BRANCH_STEP``, as (that multiple k, c); None for any other coordinate,
    and for an atan2 whose second argument is a square root (a tip's
    pitch: never negative, so its cut is never reached). Where the box's
    middle is far from where the robot works (its value more than a quarter
    turn from the value at ``nominal``: a box of ±10 rad, whose middle folds
    the arm back), the nominal value is the centre: grasp18 with its limits
    widened put theta's cut on its working point so."""
    if not (isinstance(node, expr.Call) and node.function == "atan2"):
        return None
    if isinstance(node.args[1], expr.Call) and node.args[1].function == "sqrt":
        return None
    import casadi as ca

    def value_at(q_v) -> float:
        return float(expr.to_casadi(node, {n: ca.DM(q) for n, q in zip(v_names, q_v)}))
    value, working = value_at(centre), value_at(nominal)
    if not math.isfinite(value):
        return None
    if math.isfinite(working) and abs(math.remainder(value - working, 2 * math.pi)) > math.pi / 2:
        value = working
    k = round(value / BRANCH_STEP)
    return k, k * BRANCH_STEP


def _cos_sin(k: int) -> tuple[float, float]:
    """cos and sin of k·π/4, exactly 0 or ±1, or ±√½ correctly rounded."""
    half = math.sqrt(0.5)
    return ((1.0, 0.0), (half, half), (0.0, 1.0), (-half, half),
            (-1.0, 0.0), (-half, -half), (0.0, -1.0), (half, -half))[k % 8]


def _centred_branches(fk, v_names, centre, nominal) -> tuple[expr.Node, ...]:
    """Each atan2 coordinate's branch centred on its value c in the middle
    of the limits' box (docs/robots.md, "Angles and their branch cut"):
    c + atan2(y cos c − x sin c, x cos c + y sin c), the angle of (x, y)
    turned by −c, which is atan2(y, x) wherever that lies in (c − π, c + π],
    and puts the cut at c ± π, half a turn from the middle of the box (for a
    joint that turns the angle by its own, a box of ±π about its middle
    leaves the cut on its bounds, not inside). c = 0 leaves the coordinate
    as it was."""
    centred = []
    for node in fk:
        found = branch_centre(node, v_names, centre, nominal)
        if not found or not found[0]:
            centred.append(node)
            continue
        k, c = found
        y, x = node.args
        cos_c, sin_c = (expr.constant(v) for v in _cos_sin(k))
        turned = expr.Call("atan2", (
            expr.Binary("-", expr.Binary("*", y, cos_c), expr.Binary("*", x, sin_c)),
            expr.Binary("+", expr.Binary("*", x, cos_c), expr.Binary("*", y, sin_c))))
        centred.append(expr.Binary("+", expr.constant(c), turned))
    return tuple(centred)


def resolve(spec: Spec, origin: Path | None = None) -> SystemIR:
    """Resolve a validated spec into the frozen :class:`SystemIR`; URDF
    paths are relative to the directory ``origin`` (the spec's)."""
    # tier 1 (the module's docstring): what every expression refers to
    _check_expression_names(spec)
    validate_uncertainty(spec.uncertainty, spec.simulation is not None)
    flat = flatten(spec, origin)
    if not flat.motors:
        raise SpecError(("motors",), "the spec declares no motors (directly or in arm types)")
    r_names = tuple(m.name for m in flat.motors)
    motors = tuple(MotorIR(m.name, i, m.model.inertia, m.model.torque_constant,
                           m.model.current_limit, m.model.friction.viscous, m.model.friction.coulomb,
                           m.model.max_speed or 0.0, m.current_source, m.model.friction.coulomb_speed)
                   for i, m in enumerate(flat.motors))
    v_names, vTr = _virtual_layer(flat)
    _unique(spec.arms, ("arms",), "arm")
    a_names, a_arms, fk = [], [], []
    for coordinate in flat.coordinates:
        if coordinate.name in a_names:
            raise SpecError(coordinate.path, f"arm coordinate '{coordinate.name}' is declared twice")
        a_names.append(coordinate.name)
        a_arms.append(coordinate.arm)
        fk.append(coordinate.nodes[0])
    if len(a_names) != len(v_names):
        raise SpecError(("arms",), f"the arms declare {len(a_names)} arm coordinates for "
                        f"{len(v_names)} virtual motors; aTv must be square (eq. 21): pass "
                        "virtual motors the kinematics does not use through as coordinates")
    a_names = tuple(a_names)
    # tier 2 (the module's docstring): each item on its own
    found = Collector()
    inline = constants_of(spec)
    for name, text in spec.modes.items():
        path = ("modes", name)
        if name in inline or name in a_names:
            found.errors.append(SpecError(path, f"mode name '{name}' is already a constant or an "
                                          "arm coordinate"))
            continue
        row = found.attempt(linear_row, text, a_names, path, "a mode", inline)
        if row is not None:
            inline[name] = _row_expression(row, a_names)
    found.raise_any()   # a function whose mode uses a failed one would fail again
    function_index = found.attempt(_unique, spec.functions, ("functions",), "function")
    functions = tuple(found.attempt(_function_ir, f, i, a_names, inline) for i, f in enumerate(spec.functions))
    expanded = found.attempt(_expand_limits, spec) or []
    urdf = _urdf_limits(expanded, flat)
    sources = [""] * len(expanded) + [source for _, _, source in urdf]
    expanded += [(limit, path) for limit, path, _ in urdf]
    seen: dict[str, SpecPath] = {}
    capitals: dict[str, str] = {}
    for limit, path in expanded:
        if limit.name in seen:
            found.errors.append(SpecError(path + ("name",), f"duplicate limit name '{limit.name}'"))
            continue
        found.attempt(_same_capitals, limit.name, capitals, path + ("name",), "limit")
        seen[limit.name] = path
    limits = [found.attempt(_limit_ir, l, i, r_names, v_names, a_names, spec.numerics.release_band, path)
              for i, (l, path) in enumerate(expanded)]
    limits = [replace(limit, path=path, source=source)
              for limit, (_, path), source in zip(limits, expanded, sources) if limit is not None]
    priorities: dict[int, str] = {}
    groups = _target_groups(spec)
    for limit in limits:
        if limit.priority in priorities:
            other = priorities[limit.priority]
            # a targets: list takes consecutive priorities, which a user
            # numbering the limits one a line does not see: say whose
            because = "".join(dict.fromkeys(groups[n] for n in (other, limit.name) if n in groups))
            found.errors.append(SpecError(limit.path + ("priority",), f"limits '{other}' and "
                                          f"'{limit.name}' have the same priority {limit.priority}"
                                          + because))
        priorities.setdefault(limit.priority, limit.name)
    # from here on a limit's index is its place in priority order
    limits = tuple(replace(limit, index=i) for i, limit in
                   enumerate(sorted(limits, key=lambda l: l.priority)))
    limits = _held_by(limits, vTr, fk, v_names)
    found.attempt(_unique, spec.roles, ("roles",), "role")
    # a function's name used twice (often a misspelt other one) would make
    # the roles' entries for it fail again: the roles wait for the names
    roles = () if function_index is None else tuple(
        found.attempt(_role_ir, r, i, function_index) for i, r in enumerate(spec.roles))
    observers = ObserversIR(spec.observers.disturbance.enabled, spec.observers.disturbance.cutoff,
                            spec.observers.reaction_force.cutoff, spec.observers.velocity.cutoff,
                            spec.observers.reaction_force.gravity)
    nominal = found.attempt(_named_values, spec.configuration.nominal, v_names,
                            ("configuration", "nominal"), "virtual motor")
    found.raise_any()   # tier 3 names what tier 2 built
    fk = _centred_branches(fk, v_names, box_centre(nominal, limits), nominal)
    parts = {"r": r_names, "v": v_names, "a": a_names, "vTr": vTr, "motors": motors,
             "functions": functions, "roles": roles, "limits": limits, "flat": flat,
             "inline": inline}
    return SystemIR(spec.name, spec.description, spec.sample_time, motors, r_names, v_names,
                    a_names, tuple(a_arms), vTr, tuple(fk), functions, limits, roles, observers,
                    spec.numerics.pivot_tolerance, spec.numerics.rank_tolerance, nominal,
                    _simulation_ir(spec, parts),
                    tuple(LinkIR(l.name, l.mass, l.position, l.rotation, l.inertia, l.axes) for l in flat.links),
                    spec.numerics.fallback_tolerance, spec.numerics.min_sigma,
                    tuple(c.path for c in flat.coordinates), spec.numerics.min_gain_margin_db,
                    spec.numerics.min_phase_margin_deg, spec.numerics.contact_stiffness,
                    flat.sources, _chains_ir(flat, v_names, vTr),
                    max_sensitivity=spec.numerics.max_sensitivity,
                    bilateral=bilateral_ir(spec, {f.name: f.index for f in functions}),
                    communication=communication_ir(spec, a_names, a_arms, v_names, vTr, fk))
