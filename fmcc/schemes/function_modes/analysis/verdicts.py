"""The located lines of the analysis's failing verdicts: what ``fmcc
check`` prints on stderr, why ``compile`` refuses, and the simulation's
warning."""

from __future__ import annotations

from fmcc.schemes.function_modes.analysis.closed_loop import closed_loop_errors, path_loop_errors
from fmcc.schemes.function_modes.analysis.stability import path_mode_errors, stability_errors


def located_stability_errors(analysed) -> list[str]:
    """The located lines of every mode whose loop fails at the sample time,
    and of every role whose whole loop is unstable (``fmcc check``'s stderr,
    the compile's refusal, the simulation's warning)."""
    modes = stability_errors(analysed.ir, analysed.stability)
    errors = modes + closed_loop_errors(analysed.ir, analysed.closed_loops, modes_pass=not modes)
    return [str(analysed.loaded.locate(e)) for e in errors]


def _configuration(names, values) -> str:
    return ", ".join(f"{n} = {0.0 if abs(v) < 1e-12 else v:.4g}" for n, v in zip(names, values))


def located_sigma_errors(analysed) -> list[str]:
    """One located line per role whose fTr comes closer to its singular set
    than ``numerics.min_sigma`` along its scenario path or over the limited
    joints' box, with the worst configuration (the virtual motors' values):
    at ``numerics.min_sigma`` where the spec sets it, else at the role."""
    from fmcc.errors import SpecError
    ir, loaded = analysed.ir, analysed.loaded
    numerics = getattr(loaded.spec, "numerics", None)
    set_here = numerics is not None and "min_sigma" in numerics.model_fields_set
    errors = []
    for report, role, space, along in zip(analysed.ranks, ir.roles, analysed.workspace,
                                          analysed.path_sigma or [None] * len(ir.roles)):
        if report.exact:
            continue
        where = ("numerics", "min_sigma") if set_here else role.path
        found = []
        if along is not None and along.sigma_min is not None and along.sigma_min < ir.min_sigma:
            found.append(f"{along.sigma_min:.4g} along the scenario's path, at t = {along.worst.time:.4g} s, "
                         f"{_configuration(ir.v_names, along.worst.q_v)}")
        if space.samples > 1 and space.worst_sigma_min < ir.min_sigma:
            found.append(f"{space.worst_sigma_min:.4g} over the limited joints' box ({space.samples} "
                         f"samples), at {_configuration(ir.v_names, space.worst_q_v)}")
        if found:
            errors.append(SpecError(where, (
                f"role '{role.name}': sigma_min of fTr < min_sigma {ir.min_sigma:g}: "
                + "; and ".join(found) + "; keep the path and the box (the limits) away from the "
                "singular set, or give the role a redundancy coordinate that stays independent there "
                "(docs/robots.md, \"A swivel angle\")")))
    return [str(loaded.locate(e)) for e in errors]


def located_agreement_errors(analysed) -> list[str]:
    """One located line per limit (at the first of a set) whose run-time
    exception procedure, somewhere on the scenario's path, displaces what
    the compile-time table does not list."""
    from fmcc.errors import SpecError
    ir, loaded = analysed.ir, analysed.loaded
    by_name = {l.name: l for l in ir.limits}
    first: dict = {}
    for answer in analysed.path_agreement.mismatches:
        first.setdefault((answer.role, answer.exceptions), answer)
    errors = []
    for (role, exceptions), answer in first.items():
        what = (f"halts {', '.join(repr(d) for d in answer.displaced)}" if answer.displaced
                else "finds no room")
        errors.append(SpecError(by_name[exceptions[0]].path, (
            f"role '{role}': with {' + '.join(exceptions)} active the run-time exception procedure "
            f"{what} at t = {answer.time:.4g} s of the scenario's path "
            f"({_configuration(ir.v_names, answer.q_v)}), an answer the fallback table does not list")))
    return [str(loaded.locate(e)) for e in errors]


def located_path_mode_errors(analysed) -> list[str]:
    """One located line per mode that passes at the nominal configuration
    and fails at a sample of its role's scenario path (``fmcc check``)."""
    errors = path_mode_errors(analysed.ir, analysed.path_modes, analysed.stability)
    return [str(analysed.loaded.locate(e)) for e in errors]


def located_path_loop_errors(analysed) -> list[str]:
    """One located line per role whose whole loop is unstable where its
    scenario path goes farthest from its rest point (``fmcc check``)."""
    errors = path_loop_errors(analysed.ir, analysed.path_loops, analysed.closed_loops)
    return [str(analysed.loaded.locate(e)) for e in errors]


def located_uncertainty_errors(analysed) -> list[str]:
    """One located line per ``uncertainty:`` entry whose box reaches past
    where a role's whole loop stays stable (analysis/robustness.py): the
    motors' inertia (a factor on J_n, checked at the box's two uniform
    vertices, every motor at its lowest and at its highest, against the
    role's interval, then at its mixed vertices, each arm's motors together
    at one end), the torque constant (a factor on K_tn, at the two uniform
    vertices only) and the delay (its largest, in samples, against the delay
    margin)."""
    from fmcc.errors import SpecError
    section = getattr(analysed.loaded.spec, "uncertainty", None)
    if section is None:
        return []
    ir, errors = analysed.ir, []
    # a role unstable at its rest point has its own error (at sample_time):
    # its intervals say nothing more
    unstable_at_rest = {loop.role for loop in analysed.closed_loops if not loop.ok}
    uniform_fails = set()
    for r in analysed.robustness:
        if r.role in unstable_at_rest:
            continue
        role = ir.roles[r.role].name
        for key, interval, what, unit in (("motor_inertia", r.inertia, "rotor inertia", "J_n"),
                                          ("torque_constant", r.torque_constant, "torque constant", "K_tn")):
            distribution = getattr(section, key)
            if distribution is None:
                continue
            low, high = distribution.support()
            if interval is None:
                bad = f"at every {what} of the box (it is unstable at {unit})"
            elif interval[0] is not None and low < interval[0]:
                bad = f"for a {what} below {interval[0]:.3g} {unit}"
            elif interval[1] is not None and high > interval[1]:
                bad = f"for a {what} above {interval[1]:.3g} {unit}"
            else:
                bad = None
            if bad:
                if key == "motor_inertia":
                    uniform_fails.add(r.role)
                errors.append(SpecError(("uncertainty", key), (
                    f"role '{role}': the whole closed loop is unstable {bad}, and this box reaches "
                    f"[{low:g}, {high:g}] {unit}: narrow it, or make the controller robust there "
                    f"(docs/stability.md, \"Robustness intervals\")")))
        if section.delay is not None and r.delay_margin is not None:
            largest = section.delay.support()[1]
            if largest * r.sample_time > r.delay_margin:
                errors.append(SpecError(("uncertainty", "delay"), (
                    f"role '{role}': the whole closed loop is unstable with a delay of more than "
                    f"{r.delay_margin / r.sample_time:.3g} samples, and this distribution reaches "
                    f"{largest:g}")))
    if section.motor_inertia is not None:
        low, high = section.motor_inertia.support()
        for role, lows in analysed.unstable_mixed_vertices(low, high):
            if role in unstable_at_rest or role in uniform_fails:
                continue
            arms = ", ".join(f"'{a}'" for a in lows)
            errors.append(SpecError(("uncertainty", "motor_inertia"), (
                f"role '{ir.roles[role].name}': the whole closed loop is unstable at a vertex of this box "
                f"where the rotors of arm{'s' if len(lows) > 1 else ''} {arms} are at {low:g} J_n and the "
                f"others' at {high:g} J_n: narrow it, or make the controller robust there "
                f"(docs/stability.md, \"Robustness intervals\")")))
    return [str(analysed.loaded.locate(e)) for e in errors]
