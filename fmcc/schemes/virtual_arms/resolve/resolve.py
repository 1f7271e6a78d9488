"""Resolve a virtual-arm spec into :class:`~fmcc.schemes.virtual_arms.ir.VarmSystem`.

Checks that need more than one field: sizes per joint, attachments that name
an existing joint or link, the manipulability arm, expression names. Each
mistake is a :class:`~fmcc.errors.SpecError` at the node it concerns; the
independent ones (every link, every virtual arm, the initial posture, the
simulation step) are all reported (:class:`~fmcc.errors.Collector`); the
potential, which names an arm and reads the initial posture, is checked once
those are clean.
"""

from __future__ import annotations

from fmcc.errors import Collector, SpecError, did_you_mean
from fmcc.spec import expr
from fmcc.spec.types import sample_count
from fmcc.schemes.virtual_arms.ir import LinkIR, PotentialIR, VarmSystem, VirtualArmIR, joint_names
from fmcc.schemes.virtual_arms.spec import VarmSpec


def _per_joint(values, m: int, path, what: str) -> tuple[float, ...]:
    if len(values) != m:
        raise SpecError(path, f"{what} needs one entry per joint: {m}, got {len(values)}")
    return tuple(float(v) for v in values)


def _arm(spec: VarmSpec, i: int, links: tuple[LinkIR, ...], total_priority: float) -> VirtualArmIR:
    arm = spec.virtual_arms[i]
    path = ("virtual_arms", i)
    m = len(links)
    place = arm.attach
    found = Collector()
    link, distance = 0, 0.0
    if place.joint is not None:
        if place.joint > m:
            found.errors.append(SpecError(path + ("attach", "joint"), f"joint {place.joint} does not "
                                          f"exist: the arm has joints 1 … {m}"))
        link = place.joint - 1
    elif place.link > m:
        found.errors.append(SpecError(path + ("attach", "link"), f"link {place.link} does not exist: "
                                      f"the arm has links 1 … {m}"))
    else:
        link, distance = place.link - 1, place.fraction * links[place.link - 1].length
    desired = tuple(found.attempt(expr.parse, text, {"t"}, path + ("desired", k))
                    for k, text in enumerate(arm.desired))
    B = found.attempt(_per_joint, arm.B, m, path + ("B",), "B")
    found.raise_any()
    w = arm.priority
    return VirtualArmIR(
        index=i, name=arm.name, link=link, distance=distance, desired=desired,
        desired_constant=all(not expr.names_in(node) for node in desired),
        W=tuple(w * v for v in arm.W), B=tuple(w * v for v in B),
        priority=w, gravity_share=w / total_priority, path=path)


def _tip_arm(arms: tuple[VirtualArmIR, ...], links: tuple[LinkIR, ...]) -> int | None:
    """The arm on the end-effector (as :attr:`VarmSystem.tip_arm`, before the system exists)."""
    return next((a.index for a in arms if a.link == len(links) - 1 and a.distance == links[-1].length),
                None)


def _potential(spec: VarmSpec, arms, links, q0) -> PotentialIR:
    p = spec.potential
    path = ("potential",)
    m = len(links)
    arm = None
    if p.kind == "manipulability":
        if p.arm is None:
            arm = _tip_arm(arms, links)
            if arm is None:
                raise SpecError(path + ("kind",), "manipulability needs 'arm': no virtual arm sits "
                                "on the end-effector (link m, fraction 1)")
        else:
            names = [a.name for a in arms]
            if p.arm not in names:
                raise SpecError(path + ("arm",), f"unknown virtual arm '{p.arm}'"
                                + did_you_mean(p.arm, names))
            arm = names.index(p.arm)
    elif p.arm is not None:
        raise SpecError(path + ("arm",), "'arm' applies to the manipulability potential only")
    node = None
    if p.kind == "expression":
        if p.expression is None:
            raise SpecError(path, "missing required field 'expression' (kind: expression)")
        node = expr.parse(p.expression, set(joint_names(m)), path + ("expression",))
    elif p.expression is not None:
        raise SpecError(path + ("expression",), "'expression' applies to kind: expression only")
    reference = q0 if p.reference is None else _per_joint(p.reference, m, path + ("reference",), "reference")
    maximise = p.kind == "manipulability" if p.maximise is None else p.maximise
    ceiling = 0.0
    if maximise:
        if p.kind != "manipulability":
            raise SpecError(path + ("maximise",), "only the manipulability can be maximised "
                            "(the energy H needs an upper bound of Q)")
        ceiling = manipulability_ceiling(links, arms[arm]) + 2.0 * p.epsilon
    return PotentialIR(p.kind, p.epsilon, -1 if maximise else 1, ceiling, arm, reference, node)


def manipulability_ceiling(links: tuple[LinkIR, ...], arm: VirtualArmIR) -> float:
    """An upper bound of √det(J Jᵀ) over all θ: det(J Jᵀ) ≤ (tr(J Jᵀ)/2)² and
    tr(J Jᵀ) = Σ_i |X − o_i|² ≤ Σ_i r_i², r_i the length of the chain from
    joint i to the arm's end point."""
    reach = [sum(l.length for l in links[i:arm.link]) + arm.distance for i in range(arm.link + 1)]
    return 0.5 * sum(r * r for r in reach)


def resolve(spec: VarmSpec) -> VarmSystem:
    links = tuple(LinkIR(l.name, l.length, l.mass, l.center_of_mass, l.inertia) for l in spec.links)
    m = len(links)
    found = Collector()
    seen: dict[str, int] = {}
    for i, link in enumerate(spec.links):
        if link.name in seen:
            found.errors.append(SpecError(("links", i, "name"), f"duplicate link name '{link.name}'"))
        seen.setdefault(link.name, i)
        if link.center_of_mass > link.length:
            found.errors.append(SpecError(("links", i, "center_of_mass"), f"centre of mass "
                                          f"{link.center_of_mass} lies beyond the link's length {link.length}"))
    names: set[str] = set()
    for i, arm in enumerate(spec.virtual_arms):
        if arm.name in names:
            found.errors.append(SpecError(("virtual_arms", i, "name"),
                                          f"duplicate virtual arm name '{arm.name}'"))
        names.add(arm.name)
    total = sum(a.priority for a in spec.virtual_arms)
    arms = tuple(found.attempt(_arm, spec, i, links, total) for i in range(len(spec.virtual_arms)))
    q0 = found.attempt(_per_joint, spec.initial.q, m, ("initial", "q"), "initial.q")
    dq0 = (0.0,) * m if spec.initial.dq is None else found.attempt(
        _per_joint, spec.initial.dq, m, ("initial", "dq"), "initial.dq")
    lam = spec.lambda_dynamics
    sim = spec.simulation
    if sim.step > sim.duration:
        found.errors.append(SpecError(("simulation", "step"), "the step is longer than the duration"))
    else:
        found.attempt(sample_count, sim.duration, sim.step, ("simulation", "duration"))
    found.raise_any()   # the potential names an arm and reads q0
    return VarmSystem(
        name=spec.name, description=spec.description, gravity=spec.gravity, links=links, arms=arms,
        potential=_potential(spec, arms, links, q0), g_max=lam.g_max, s0=lam.s0, alpha=lam.alpha,
        alpha_scaled_by_gprime=lam.alpha_scaled_by_gprime, q0=q0, dq0=dq0, duration=sim.duration,
        step=sim.step, record_every=sim.record_every, settle_speed=sim.settle_speed,
        rank_tolerance=spec.numerics.rank_tolerance)
