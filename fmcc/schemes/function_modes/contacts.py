"""The plant's contacts, as the harness's checks and ``fmcc simulate``'s
figures name them and decide which a force check relies on (issue 28,
docs/trajectory-format.md). From the IR alone and light on imports: a warm
``fmcc simulate`` reads it with the figure view of the IR, without CasADi."""

from __future__ import annotations

from fmcc.spec import expr


def contact_names(ir) -> tuple[str, ...]:
    """The plant's contacts, in the order of derive/plant.py's ``plant_truth``'s outputs
    and of the trajectory's ``contact`` and ``touching`` groups: every spring
    by its name, then every free-body contact as ``POINT/BODY`` (a ``/``
    no spec name has, so the two never clash; a pair named twice gets
    ``#2``, ``#3`` …), then every surface's arm point as ``SURFACE/POINT``, then every
    surface's free body as ``SURFACE/BODY``."""
    sim = ir.simulation
    names = [s.name for s in sim.springs]
    seen: dict[str, int] = {}
    for c in sim.contacts:
        name = f"{c.point_name}/{sim.bodies[c.body].name}"
        seen[name] = seen.get(name, 0) + 1
        names.append(name if seen[name] == 1 else f"{name}#{seen[name]}")
    names.extend(f"{surface.name}/{point}" for surface, point, _ in surface_pairs(sim))
    names.extend(f"{surface.name}/{sim.bodies[b].name}" for surface, b, _ in surface_bodies(sim))
    return tuple(names)


def surface_pairs(sim):
    """Every (surface, point name, point) a surface pushes, in the order of
    :func:`contact_names`'s surface contacts."""
    return [(surface, name, point) for surface in sim.surfaces
            for name, point in surface.points]


def surface_bodies(sim):
    """Every (surface, free body, its sphere's radius) a surface holds up,
    after all the surfaces' points in :func:`contact_names`."""
    return [(surface, body, radius) for surface in sim.surfaces for body, radius in surface.bodies]


def relied_contacts(ir, function: int) -> tuple[int, ...]:
    """The contacts (indices into :func:`contact_names`) whose force a force
    check of ``function`` relies on: a spring on mode c whose force reaches
    the function's mode (fTa_f · c ≠ 0, exact), and a free-body contact
    whose arm point moves with a virtual motor that a coordinate of the
    mode moves with (its force then reaches the mode through aTr⁻ᵀ J_pointᵀ).
    Decided from the IR alone, so the harness's table and ``fmcc simulate``'s
    figures (which read the IR without its exact matrices) agree."""
    sim = ir.simulation
    mode = ir.functions[function].mode
    relied = [i for i, spring in enumerate(sim.springs)
              if any(a * b for a, b in zip(mode, spring.mode))]
    moved = set()
    for coefficient, node in zip(mode, ir.fk):
        if coefficient:
            moved |= expr.names_in(node)
    for i, contact in enumerate(sim.contacts):
        if any(expr.names_in(node) & moved for node in contact.point):
            relied.append(len(sim.springs) + i)
    first = len(sim.springs) + len(sim.contacts)
    for i, (_, _, point) in enumerate(surface_pairs(sim)):
        if any(expr.names_in(node) & moved for node in point):
            relied.append(first + i)
    return tuple(relied)
