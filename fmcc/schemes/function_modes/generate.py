"""Render the generated directory of a function-based system.

Decisions are made here, in Python; the templates only loop over the lists
prepared by :func:`controller_context` (STYLE.md: "keep decisions in Python,
templates dumb"). Output is deterministic: no dates, no absolute paths.

The fixed C — block and dense LU, the Sherman–Morrison substitutions and the
rank test, the finiteness check, the observers — is a runtime of real headers
in ``runtime/`` (docs/runtime.md), unit-tested on their own. They are header
only: ``static inline`` functions taking sizes and pointers, which the
controller calls with literal sizes so that gcc specialises them at -O2 at
each call site, configured by the ``#define`` s of ``runtime_config`` and the
controller's constant tables. :func:`runtime_headers` lists the ones a spec
needs; :func:`generate` copies them verbatim into the generated directory.
Where the structured and dense controllers, or those with and without limits,
differ, :func:`controller_parts` chooses the template parts to include.
"""

from __future__ import annotations


import math
from importlib.resources import files as package_files

from fmcc.codegen.casadi_c import call_info, generate_casadi, in_build_precision
from fmcc.codegen.cfloat import c_number, c_stated
from fmcc.codegen.render import c_string, prefix_of, preamble_of, renderer, shared_runtime
from fmcc.schemes.function_modes.constants import (CHECK_KINDS, DELAY_MAX, DRIVE_DURATION, DRIVE_LONGEST_RAMP,
                                                   DRIVE_MAX_RAMP, DRIVE_RAMP, LIMIT_KINDS, REJECTED_CAP,
                                                   RELEASE_SHARE, RELEASE_TIME_CONSTANTS,
                                                   SEGMENT_KINDS, STATUS_BITS)
from fmcc.schemes.function_modes.derive.plant import theta_size
from fmcc.schemes.function_modes.derive.structure import transpose
from fmcc.schemes.function_modes.functions import LAWS
from fmcc.schemes.function_modes.model.discrete import filters
from fmcc.schemes.function_modes.model.ir import FORCE_CONTROLLED
from fmcc.schemes.function_modes.mujoco_model import has_model, mjcf


#: the signals a law may use; each is an array argument of ``function_commands``
_SIGNALS = ("x", "dx", "force", "ref", "latched")


def _command_lines(derived, tuning) -> tuple[list[str], list[str]]:
    """One C statement per task function, ``u[f] = <its law>;`` with its
    gains from ``tuning`` (tune.py), and the signal arguments no law uses
    (to be cast to void)."""
    lines, used = [], set()
    for f in derived.ir.functions:
        law = LAWS[f.kind]
        signals = {name: f"{name}[{f.index}]" for name in _SIGNALS}
        used |= {name for name in _SIGNALS if "{" + name + "}" in law.c_template}
        lines.append(f"u[{f.index}] = {law.c_expression(tuning.of(f.index), signals)};  /* {f.name}: {f.kind} */")
    return lines, [name for name in _SIGNALS if name not in used]


def _moves_context(drive) -> list[dict]:
    """A drive's moves, as the harness's arrays hold them (the moves are
    computed with NumPy: embedded at a stated precision)."""
    return [{"function": f, "latched": int(latched), "delta": c_stated(delta)}
            for f, latched, delta in drive.moves]


def _drive_context(ir, drives, starts, speeds) -> dict:
    """The drives as flat arrays: drive d's moves are first[d] … first[d+1]-1;
    a drive in role r starts at starts[r]; what the harness needs to aim a
    drive again at its start and to time its ramp (analysis/drives.py; the
    speeds, from NumPy, at a stated precision)."""
    first, moves = [0], []
    for drive in drives:
        moves.extend(_moves_context(drive))
        first.append(len(moves))
    return {"count": len(drives), "role": [d.role for d in drives],
            "limit": [d.limit for d in drives], "first": first, "moves": moves,
            "aim": [d.aim for d in drives],
            "limit_is_velocity": [int(l.kind == "motor_velocity") for l in ir.limits],
            "function_is_force": [int(f.kind in FORCE_CONTROLLED) for f in ir.functions],
            "start": [c_number(t) for t in starts],
            "approach_speed": [c_stated(v) for v in speeds]}


def _singular_context(drive) -> dict | None:
    if drive is None:
        return None
    return {"role": drive.role, "moves": _moves_context(drive)}


def _step_context(plan, F: int) -> dict:
    """One step's measured figures for the harness (fmcc/reference/steps.py)."""
    roles_of = [0] * F
    for code, functions in ((SEGMENT_KINDS["spring"], plan.spring), (SEGMENT_KINDS["rigid"], plan.rigid),
                            (SEGMENT_KINDS["grasping"], plan.grasping)):
        for f in functions:
            roles_of[f] = code
    return {"name": c_string(plan.name), "window_start": c_number(plan.window_start),
            "stop": c_number(plan.stop), "roles_of": roles_of,
            "max_ratio": c_number(plan.max_ratio if plan.max_ratio is not None else -1.0)}


def expected_fallbacks(derived, table) -> list[dict]:
    """The compile-time table as (role, limit mask, slot per limit) rows for
    the harness; a set of limits whose answer changes across the workspace
    has one row per answer."""
    ir = derived.ir
    role_index = {r.name: r.index for r in ir.roles}
    limit_index = {l.name: l.index for l in ir.limits}
    rows = []
    for entry in table:
        if not entry.rank_ok:
            continue
        role = ir.roles[role_index[entry.role]]
        names = [ir.functions[f].name for f in role.functions]
        answers = [entry.displaced] + [answer for answer, _ in entry.alternatives if answer]
        for displaced in answers:
            slots = [-1] * max(1, len(ir.limits))
            mask = 0
            for limit, function in zip(entry.exceptions, displaced):
                slots[limit_index[limit]] = names.index(function)
                mask |= 1 << limit_index[limit]
            rows.append({"role": role.index, "mask": mask, "slots": slots})
    return rows


def _sparse(rows) -> dict:
    """Sparse rows as the C tables ``first``, ``col``, ``val``."""
    first, col, val = [0], [], []
    for row in rows:
        col.extend(j for j, _ in row)
        val.extend(c_number(float(v)) for _, v in row)
        first.append(len(col))
    # C forbids empty arrays
    return {"first": first, "col": col or [0], "val": val or ["0.0"]}


def _product(rows, x: str = "x", y: str = "y") -> list[str]:
    """``y = S x`` for a constant sparse S as straight-line C, one statement
    a row: the sparsity is known here, so the C has no index tables."""
    lines = []
    for i, row in enumerate(rows):
        terms = []
        for j, v in row:
            v = float(v)
            term = f"{x}[{j}]" if abs(v) == 1 else f"{c_number(abs(v))} * {x}[{j}]"
            terms.append(("- " if v < 0 else "+ ") + term)
        text = " ".join(terms) if terms else "0"
        lines.append(f"{y}[{i}] = {text[2:] if text.startswith('+ ') else text};")
    return lines


def _by_role(products: list[list[str]]) -> list[dict]:
    """One switch case per distinct product, with the roles that share it:
    roles with the same task functions share C^-1 (grasp18's four do)."""
    cases: list[dict] = []
    for role, lines in enumerate(products):
        case = next((c for c in cases if c["lines"] == lines), None)
        if case is None:
            cases.append({"roles": [role], "lines": lines})
        else:
            case["roles"].append(role)
    return cases


def controller_parts(derived) -> list[str]:
    """The templates ``controller.c.jinja`` includes, in order: the variants
    (eq. 7's structure or not, performance limits or not) are chosen here,
    so that no function body of a template branches on them."""
    structured, limits = derived.structure is not None, bool(derived.ir.limits)
    parts = ["controller_structured.c.jinja"] if structured else []
    if limits:
        parts.append("controller_limits.c.jinja")
        parts.append("controller_structured_limits.c.jinja" if structured else "controller_dense_limits.c.jinja")
    else:
        parts.append("controller_no_limits.c.jinja")
        if structured:
            parts.append("controller_structured_no_limits.c.jinja")
    return parts


def _structure_context(derived, P: str) -> dict:
    """The constant factors of eq. 7 and aTv's block layout for the template."""
    s = derived.structure
    fTa = [tuple((j, v) for j, v in enumerate(row) if v != 0) for row in derived.fTa.tolist()]
    size = [len(b.rows) for b in s.blocks]
    first = [sum(size[:k]) for k in range(len(size))]
    value = [sum(n * n for n in size[:k]) for k in range(len(size))]
    rows = [i for b in s.blocks for i in b.rows]
    arm_block, arm_position = [0] * derived.ir.M, [0] * derived.ir.M
    for k, b in enumerate(s.blocks):
        for position, i in enumerate(b.rows):
            arm_block[i], arm_position[i] = k, position
    M = derived.ir.M
    return {
        "fTa_sparse": _sparse(fTa), "vTr_sparse": _sparse(s.vTr),
        "products": {"vTr": _product(s.vTr), "vTr_inv": _product(s.vTr_inverse),
                     "vTr_inv_T": _product(s.vTr_inverse_T), "fTa": _product(fTa)},
        # C^-T serves only the fallback's transposed solve
        "role_products": {"role_inv": _by_role([_product(inverse) for inverse in s.role_inverses]),
                          **({"role_inv_T": _by_role([_product(transpose(inverse, M))
                                                      for inverse in s.role_inverses])}
                             if derived.ir.limits else {})},
        "vTr_row_norm": [c_number(math.sqrt(sum(float(v) ** 2 for _, v in row))) for row in s.vTr],
        "blocks": {"count": len(size), "max": max(size), "size": size, "first": first,
                   "by_size": [{"size": n, "ids": [k for k, m in enumerate(size) if m == n]}
                               for n in sorted(set(size))],
                   "value": value, "entries": sum(n * n for n in size), "rows": rows,
                   "cols": [j for b in s.blocks for j in b.cols],
                   "arm_block": arm_block, "arm_position": arm_position},
        "lean": call_info(derived.step_kinematics, P + "_"),
    }


def runtime_headers(derived) -> list[str]:
    """The runtime files (``runtime/``) the controller of ``derived`` includes,
    in include order: the finiteness check, the observers and the LU always,
    the rank-one fallback with performance limits."""
    headers = ["fmcc_real.h", "fmcc_finite.h", "fmcc_lu.h", "fmcc_observers.h"]
    if derived.ir.limits:
        headers.append("fmcc_rank_one.h")
    return headers


def runtime_files(derived) -> dict[str, str]:
    """The runtime files the controller of ``derived`` includes, by name, as
    their text: copied verbatim into the generated directory (fmcc_real.h
    from the shared runtime, the others from this scheme's)."""
    folder = package_files(__package__) / "runtime"
    own = [name for name in runtime_headers(derived) if name != "fmcc_real.h"]
    return {**shared_runtime(["fmcc_real.h"]),
            **{name: (folder / name).read_text(encoding="utf-8") for name in own}}


def controller_context(analysed, plan) -> dict:
    """The templates' data: ``analysed`` from the pipeline's analysis,
    ``plan`` its harness plan (None without a simulation section)."""
    derived, table = analysed.derived, analysed.fallbacks
    ir = derived.ir
    P = prefix_of(ir.name)
    flt = filters(ir)
    N = ir.M
    command_lines, unused = _command_lines(derived, analysed.tuning)
    sim = ir.simulation
    context = {
        "preamble": preamble_of(ir.name),
        "name": ir.name, "P": P, "PU": P.upper(), "GUARD": P.upper() + "_H",
        "M": ir.M, "F": len(ir.functions), "L": len(ir.limits), "L_alloc": max(1, len(ir.limits)),
        # at most one substitution per active limit and per slot: the rank-one
        # arrays hold S rows
        "N": N, "S": max(1, min(N, len(ir.limits))), "R": len(ir.roles), "sample_time": c_number(ir.sample_time),
        "r_names": ir.r_names, "v_names": ir.v_names, "a_names": ir.a_names,
        "status_bits": sorted(STATUS_BITS.items(), key=lambda kv: kv[1]),
        "functions": [{"index": f.index, "name": f.name, "upper": f.name.upper()} for f in ir.functions],
        "roles": [{"index": r.index, "upper": r.name.upper()} for r in ir.roles],
        "limits": [{"index": l.index, "name": l.name, "upper": l.name.upper()} for l in ir.limits],
        "J_n": [c_number(m.inertia) for m in ir.motors],
        "K_tn": [c_number(m.torque_constant) for m in ir.motors],
        "I_max": [c_number(m.current_limit) for m in ir.motors],
        "viscous": [c_number(m.viscous) for m in ir.motors],
        "coulomb": [c_number(m.coulomb) for m in ir.motors],
        # the plausibility bound per sample (0: none)
        "max_jump": [c_number(m.max_speed * ir.sample_time) for m in ir.motors],
        "plausibility": any(m.max_speed > 0 for m in ir.motors), "rejected_cap": REJECTED_CAP,
        "fTa": [[c_number(v) for v in row] for row in derived.fTa.tolist()],
        "default_ref": [c_number(f.reference) for f in ir.functions],
        "latch_compliance": [c_number(LAWS[f.kind].compliance(analysed.tuning.of(f.index))) for f in ir.functions],
        "role_functions": [list(r.functions) for r in ir.roles],
        "limit_kind": [LIMIT_KINDS.index(l.kind) for l in ir.limits],
        "limit_target": [l.target_index for l in ir.limits],
        "limit_lower": [c_number(l.lower) for l in ir.limits],
        "limit_upper": [c_number(l.upper) for l in ir.limits],
        "limit_K_p": [c_number(l.K_p) for l in ir.limits],
        "limit_K_v": [c_number(l.K_v) for l in ir.limits],
        "limit_band": [c_number(l.release_band) for l in ir.limits],
        "a_vel": c_number(flt.velocity.a), "g_vel": c_number(flt.velocity.gain),
        "a_dis": c_number(flt.disturbance.a), "g_dis": c_number(flt.disturbance.gain),
        "a_reac": c_number(flt.reaction.a), "g_reac": c_number(flt.reaction.gain),
        "dob_enabled": int(ir.observers.dob_enabled),
        "pivot_tolerance": c_number(ir.pivot_tolerance),
        "fallback_tolerance": c_number(ir.fallback_tolerance),
        "function_names": [c_string(f.name) for f in ir.functions],
        "role_names": [c_string(r.name) for r in ir.roles],
        # C forbids empty arrays: a spec without limits has one empty name
        "limit_names": [c_string(l.name) for l in ir.limits] or ['""'],
        "command_lines": command_lines, "unused_command_args": unused,
        "kin": call_info(derived.kinematics, P + "_"),
        "structured": derived.structure is not None,
        "controller_parts": controller_parts(derived),
        "nominal_step": "step_structured" if derived.structure is not None else "step_dense",
        "runtime_headers": runtime_headers(derived),
        "runtime_config": ([("FMCC_BLOCK_MAX", max(len(b.rows) for b in derived.structure.blocks))]
                           if derived.structure is not None else []),
    }
    if derived.structure is not None:
        context.update(_structure_context(derived, P))
    if sim is not None:
        expected = expected_fallbacks(derived, table)
        displaces_top = any(row["slots"][i] == 0 for row in expected for i in range(len(row["slots"])))
        context.update({
            "steps": int(round(sim.duration / ir.sample_time)),
            "initial_plant": [c_number(v) for v in sim.initial_plant],
            "plant_size": sim.plant_size,
            "schedule": [(c_number(t), r) for t, r in sim.role_schedule],
            "switch_latched_only": [int(latched) for latched in plan.switch_latched_only],
            "limit_tolerance": [c_number(l.tolerance) for l in ir.limits],
            "limit_engaged": [int(l.index in sim.engaged_limits) for l in ir.limits],
            "expected": expected,
            "top_kept": bool(ir.limits) and not displaces_top,
            "checks": [{"kind": CHECK_KINDS.index(c.kind), "function": c.function,
                        "start": c_number(c.start), "stop": c_number(c.stop),
                        "tolerance": c_number(c.tolerance),
                        "name": c_string(f"{c.kind} of {ir.functions[c.function].name} tracks its reference")}
                       for c in sim.checks],
            "release_checks": _release_checks(ir, analysed.tuning),
            "release_share": c_number(RELEASE_SHARE),
            "drives": _drive_context(ir, plan.drives, plan.drive_starts, plan.approach_speeds),
            "singular": _singular_context(plan.singular),
            "drive_ramp": c_number(DRIVE_RAMP), "drive_max_ramp": c_number(DRIVE_MAX_RAMP),
            "drive_longest_ramp": c_number(DRIVE_LONGEST_RAMP),
            "drive_steps": int(round(DRIVE_DURATION / ir.sample_time)),
            "steps_measured": [_step_context(step, len(ir.functions)) for step in plan.steps],
            "plant": call_info(derived.plant_step, P + "_"),
            "scenario": call_info(derived.scenario, P + "_"),
            "forces": call_info(derived.plant_forces, P + "_"),
            "theta_size": theta_size(ir.M), "delay_max": DELAY_MAX,
            "bodies": len(sim.bodies),
        })
    return context


def _slowest_pole(K_p: float, K_v: float) -> float:
    """The decay rate (1/s) of the slowest pole of a PD mode's loop
    s² + K_v s + K_p (a double integrator once the DOB has done its work)."""
    discriminant = K_v * K_v - 4 * K_p
    return (K_v - math.sqrt(discriminant)) / 2 if discriminant >= 0 else K_v / 2


def _release_checks(ir, tuning) -> list[dict]:
    """The harness's release check, one per position function a limit can
    displace: its time (RELEASE_TIME_CONSTANTS time constants of its slowest
    pole), the lag K_v/K_p of its law u = K_p (x_ref − x) − K_v ẋ per unit of
    reference speed, and the per-sample decay of that allowance after the
    reference stops (its error decays so, at the slowest pole)."""
    if not ir.limits:
        return []
    checks = []
    for f in ir.functions:
        if f.kind != "position":
            continue
        gains = tuning.of(f.index)
        slowest = _slowest_pole(gains["K_p"], gains["K_v"])
        checks.append({"function": f.index, "name": c_string(f.name),
                       "within": c_number(RELEASE_TIME_CONSTANTS / slowest),
                       "lag": c_number(gains["K_v"] / gains["K_p"]),
                       # libm's exp: stated, so that the golden is the same on any machine
                       "decay": c_stated(math.exp(-slowest * ir.sample_time))})
    return checks


def generate(analysed, plan) -> dict[str, str]:
    """All files of the generated directory, by name: ``analysed`` from the
    pipeline's analysis, ``plan`` its harness plan (None without a
    simulation section)."""
    derived = analysed.derived
    ir = derived.ir
    P = prefix_of(ir.name)
    context = controller_context(analysed, plan)
    files: dict[str, str] = {}
    render = renderer(__package__, context, files)

    render("controller.h.jinja", f"{P}.h")
    render("controller.c.jinja", f"{P}.c")
    # the controller's constants and maths in the build's precision, as
    # CasADi's are (fmcc_real.h; the float build has no double in it)
    files[f"{P}.c"] = in_build_precision(files[f"{P}.c"])
    files.update(runtime_files(derived))
    kinematics = [derived.kinematics] + ([derived.step_kinematics] if derived.structure else [])
    # one test per run of output stores: gcc takes minutes over the dense
    # kinematics' 70,000 branches at M = 180 (fmcc/codegen/casadi_c.py)
    files.update(generate_casadi(kinematics, f"{P}_kinematics", P + "_",
                                 context["preamble"].format(template="CasADi codegen"), group_stores=True))
    if ir.simulation is not None:
        files.update(generate_casadi([derived.plant_step, derived.scenario, derived.plant_forces],
                                     f"{P}_sim", P + "_",
                                     context["preamble"].format(template="CasADi codegen"), group_stores=True))
        files.update(shared_runtime(["fmcc_trajectory.h", "fmcc_targets.mk"]))
        if has_model(ir):
            files[f"{ir.name}.xml"] = mjcf(ir, context["preamble"].format(template="MuJoCo model"))
        render("harness.c.jinja", "harness.c")
        render("Makefile.jinja", "Makefile")
        render("CMakeLists.txt.jinja", "CMakeLists.txt")
    return dict(sorted(files.items()))
