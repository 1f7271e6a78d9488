"""Resolve validated spec models into the frozen IR.

Checks every cross-reference and raises :class:`~fmcc.errors.SpecError` on
the node at fault: names used before they are declared, duplicate names,
modes that are not linear combinations of arm coordinates, a square aTv
(eq. 21 needs as many arm coordinates as virtual motors), duplicate
priorities in a role, limits on unknown coordinates.
"""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction

import sympy as sp

from fmcc.errors import SpecError, SpecPath, did_you_mean
from fmcc.schemes.function_modes.model.ir import (BodyIR, CheckIR, ContactIR, FunctionIR, LimitIR, LinkIR, MotorIR,
                           ObserversIR, RoleIR, SimulationIR, SpringIR, SystemIR)
from fmcc.schemes.function_modes.model.flatten import FlatPair, FlatSystem, constants_of, flatten, parse
from fmcc.spec import expr
from fmcc.spec.types import sample_count
from fmcc.schemes.function_modes.models import Arm, Spec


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
    for name, path, what, in_time, at_key in declared:
        _expression_name(name, path, what, in_time=in_time, at_key=at_key)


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
                            f"{text!r} is not")
        row.append(Fraction(int(coefficient.p), int(coefficient.q)))
        try:
            finite = math.isfinite(float(row[-1]))
        except OverflowError:
            finite = False
        if not finite:
            raise SpecError(path, f"the coefficient of {name} in {what} {text!r} overflows a double")
    rest = sp.simplify(value - sum(sp.Rational(c.numerator, c.denominator) * symbols[n]
                                   for c, n in zip(row, names)))
    if rest != 0:
        raise SpecError(path, f"{what} must not have a constant term ({rest})")
    if not any(row):
        raise SpecError(path, f"{what} {text!r} is zero")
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
    gains = tuple(sorted((k, float(v)) for k, v in function.gains.model_dump().items()))
    return FunctionIR(function.name, index, function.kind, mode, gains,
                      float(getattr(function, "reference", 0.0)), path, function.unit)


#: the largest bound a limit may have: the harness plans a move of about
#: 1.5·(bound − value)/rate into it, which must stay a finite double
MAX_BOUND = 1e100


def _limit_ir(limit, index, r_names, v_names, a_names, release_band: float) -> LimitIR:
    path = ("limits", index)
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
    for key in values:
        if key not in names:
            raise SpecError(path + (key,), f"unknown {what} '{key}'" + did_you_mean(key, names))
    return tuple(float(values.get(n, 0.0)) for n in names)


def _simulation_ir(spec: Spec, ir_parts: dict) -> SimulationIR | None:
    sim = spec.simulation
    if sim is None:
        return None
    sample_count(sim.duration, spec.sample_time, ("simulation", "duration"))
    r_names, v_names, a_names, vTr = (ir_parts[k] for k in ("r", "v", "a", "vTr"))
    motors, functions, roles, limits = (ir_parts[k] for k in ("motors", "functions", "roles", "limits"))
    q_v0 = _named_values(sim.initial, v_names, ("simulation", "initial"), "virtual motor")
    q_r0 = tuple(float(x) for x in vTr.inv() * sp.Matrix(q_v0))
    for name in sim.plant.motors:
        if name not in r_names:
            raise SpecError(("simulation", "plant", "motors", name), f"unknown motor '{name}'")
    plant = [sim.plant.motors.get(m.name) for m in motors]
    defaults = sim.plant.motor_defaults
    springs = []
    for i, spring in enumerate(sim.plant.springs):
        mode = linear_row(spring.mode, a_names, ("simulation", "plant", "springs", i, "mode"),
                          "a spring's mode")
        springs.append(SpringIR(spring.name, mode, spring.rest, spring.stiffness,
                                spring.damping, spring.one_sided))
    forces = []
    for i, force in enumerate(sim.plant.external_forces):
        path = ("simulation", "plant", "external_forces", i)
        if force.coordinate not in a_names:
            raise SpecError(path + ("coordinate",), f"unknown arm coordinate '{force.coordinate}'")
        forces.append((a_names.index(force.coordinate),
                       parse(force.force, {"t"}, path + ("force",), ir_parts["inline"])))
    function_index = {f.name: f.index for f in functions}
    references: list = [None] * len(functions)
    for name, text in sim.references.items():
        path = ("simulation", "references", name)
        if name not in function_index:
            raise SpecError(path, f"unknown function '{name}'")
        if functions[function_index[name]].latched:
            raise SpecError(path, f"'{name}' is a {functions[function_index[name]].kind} "
                            "function: its reference is latched when its role starts")
        references[function_index[name]] = parse(text, {"t"}, path, ir_parts["inline"])
    role_index = {r.name: r.index for r in roles}
    schedule = []
    for i, switch in enumerate(sim.roles):
        if switch.role not in role_index:
            raise SpecError(("simulation", "roles", i, "role"), f"unknown role '{switch.role}'")
        if schedule and switch.at <= schedule[-1][0]:
            raise SpecError(("simulation", "roles", i, "at"), "role switches must be in time order")
        schedule.append((switch.at, role_index[switch.role]))
    if not schedule or schedule[0][0] > 0:
        schedule.insert(0, (0.0, 0))
    checks = []
    for i, check in enumerate(sim.checks):
        if check.function not in function_index:
            raise SpecError(("simulation", "checks", i, "function"), f"unknown function '{check.function}'")
        stop = sim.duration if check.stop is None else check.stop
        checks.append(CheckIR(check.kind, function_index[check.function], check.start, stop, check.tolerance))
    limit_index = {l.name: l.index for l in limits}
    engaged = []
    for i, name in enumerate(sim.engaged_limits):
        if name not in limit_index:
            raise SpecError(("simulation", "engaged_limits", i), f"unknown limit '{name}'")
        engaged.append(limit_index[name])
    bodies, contacts, body_forces = _bodies_ir(spec, ir_parts)
    interference = []
    for name, bound in sim.interference.items():
        if name not in role_index:
            raise SpecError(("simulation", "interference", name), f"unknown role '{name}'", at_key=True)
        interference.append((role_index[name], bound))
    return SimulationIR(
        sim.duration, sim.substeps, q_r0,
        tuple(p.inertia if p else m.inertia * defaults.inertia_factor for p, m in zip(plant, motors)),
        tuple(p.viscous if p else defaults.viscous for p in plant),
        tuple(p.coulomb if p else defaults.coulomb for p in plant),
        sim.plant.coulomb_smoothing, tuple(springs), tuple(forces), tuple(references),
        tuple(schedule), tuple(checks), tuple(engaged), sim.plant.gravity,
        sim.plant.link_mass_factor, bodies, contacts, body_forces, tuple(interference))


def _bodies_ir(spec: Spec, parts: dict):
    """Free bodies, contacts between arm points and bodies, forces on bodies."""
    plant = spec.simulation.plant
    base = ("simulation", "plant")
    bodies = tuple(BodyIR(b.name, b.mass, tuple(b.initial), tuple(b.inertia) if b.inertia else None)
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
                                  contact.stiffness, contact.damping))
    forces = []
    for i, force in enumerate(plant.body_forces):
        path = base + ("body_forces", i)
        if force.body not in body_index:
            raise SpecError(path + ("body",), f"unknown free body '{force.body}'")
        forces.append((body_index[force.body],
                       tuple(parse(v, {"t"}, path + ("force", k), inline) for k, v in enumerate(force.force))))
    return bodies, tuple(contacts), tuple(forces)


def _expand_limits(spec: Spec) -> list[tuple[object, SpecPath]]:
    """Limits with ``targets`` become one limit per target, NAME_TARGET, with
    consecutive priorities."""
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


def resolve(spec: Spec) -> SystemIR:
    """Resolve a validated spec into the frozen :class:`SystemIR`."""
    _check_expression_names(spec)
    flat = flatten(spec)
    if not flat.motors:
        raise SpecError(("motors",), "the spec declares no motors (directly or in arm types)")
    r_names = tuple(m.name for m in flat.motors)
    motors = tuple(MotorIR(m.name, i, m.model.inertia, m.model.torque_constant,
                           m.model.current_limit, m.model.friction.viscous, m.model.friction.coulomb,
                           m.model.max_speed or 0.0)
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
    inline = constants_of(spec)
    for name, text in spec.modes.items():
        path = ("modes", name)
        if name in inline or name in a_names:
            raise SpecError(path, f"mode name '{name}' is already a constant or an arm coordinate")
        row = linear_row(text, a_names, path, "a mode", inline)
        inline[name] = _row_expression(row, a_names)
    function_index = _unique(spec.functions, ("functions",), "function")
    functions = tuple(_function_ir(f, i, a_names, inline) for i, f in enumerate(spec.functions))
    expanded = _expand_limits(spec)
    seen: dict[str, SpecPath] = {}
    capitals: dict[str, str] = {}
    for limit, path in expanded:
        if limit.name in seen:
            raise SpecError(path + ("name",), f"duplicate limit name '{limit.name}'")
        _same_capitals(limit.name, capitals, path + ("name",), "limit")
        seen[limit.name] = path
    limits = [replace(_limit_ir(l, i, r_names, v_names, a_names, spec.numerics.release_band), path=path)
              for i, (l, path) in enumerate(expanded)]
    priorities: dict[int, str] = {}
    for limit in limits:
        if limit.priority in priorities:
            raise SpecError(limit.path + ("priority",), f"limits '{priorities[limit.priority]}' "
                            f"and '{limit.name}' have the same priority {limit.priority}")
        priorities[limit.priority] = limit.name
    # from here on a limit's index is its place in priority order
    limits = tuple(replace(limit, index=i) for i, limit in
                   enumerate(sorted(limits, key=lambda l: l.priority)))
    _unique(spec.roles, ("roles",), "role")
    roles = tuple(_role_ir(r, i, function_index) for i, r in enumerate(spec.roles))
    observers = ObserversIR(spec.observers.disturbance.enabled, spec.observers.disturbance.cutoff,
                            spec.observers.reaction_force.cutoff, spec.observers.velocity.cutoff,
                            spec.observers.reaction_force.gravity)
    nominal = _named_values(spec.configuration.nominal, v_names,
                            ("configuration", "nominal"), "virtual motor")
    parts = {"r": r_names, "v": v_names, "a": a_names, "vTr": vTr, "motors": motors,
             "functions": functions, "roles": roles, "limits": limits, "flat": flat,
             "inline": inline}
    return SystemIR(spec.name, spec.description, spec.sample_time, motors, r_names, v_names,
                    a_names, tuple(a_arms), vTr, tuple(fk), functions, limits, roles, observers,
                    spec.numerics.pivot_tolerance, spec.numerics.rank_tolerance, nominal,
                    _simulation_ir(spec, parts),
                    tuple(LinkIR(l.name, l.mass, l.position) for l in flat.links),
                    spec.numerics.fallback_tolerance, spec.numerics.min_sigma,
                    tuple(c.path for c in flat.coordinates))
