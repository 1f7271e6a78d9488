"""Render the generated directory of a function-based system.

Decisions are made here, in Python; the templates only loop over the lists
prepared by :func:`controller_context` (STYLE.md: "keep decisions in Python,
templates dumb"). Output is deterministic: no dates, no absolute paths.

The fixed C — block and dense LU, the Sherman–Morrison substitutions and the
rank test, the finiteness check, the observers — is a runtime of real headers
in ``fmcc/runtime/`` (docs/runtime.md), unit-tested on their own. They are header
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

from fmcc.codegen.casadi_c import emitted_call, generate_casadi, in_build_precision
from fmcc.codegen.cfloat import c_number
from fmcc.codegen.render import CMakeProject, c_string, prefix_of, preamble_of, renderer, shared_runtime, typed_renderer
from fmcc.schemes.function_modes.constants import LIMIT_KINDS, REJECTED_CAP, STATUS_BITS
from fmcc.schemes.function_modes.derive.structure import transpose
from fmcc.schemes.function_modes.kinds import LAWS, command_lines
from fmcc.schemes.function_modes.emit.harness import harness_contexts
from fmcc.schemes.function_modes.derive.discrete import filters
from fmcc.schemes.function_modes.mujoco.model import has_model, mjcf

#: the harness runtime (fmcc/runtime) a directory with a simulation section
#: holds: compiled as a translation unit of its own beside harness.c
HARNESS_RUNTIME = ("fmcc_modes_harness.c", "fmcc_modes_harness.h", "fmcc_report.h", "fmcc_noise.h",
                   "fmcc_bench.h", "fmcc_trajectory.h", "fmcc_targets.mk")


def _command_lines(derived, tuning) -> tuple[list[str], list[str]]:
    """One C statement per task function, printed from its kind's law
    (kinds/), and the signal arguments no law uses (to be cast to void)."""
    return command_lines(derived.ir.functions, tuning)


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
        "lean": emitted_call(derived.step_kinematics, P + "_"),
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
    their text: copied verbatim from fmcc/runtime into the generated
    directory."""
    return shared_runtime(runtime_headers(derived))

def controller_context(analysed, plan) -> dict:
    """The templates' data: ``analysed`` from the pipeline's analysis,
    ``plan`` its harness plan (None without a simulation section)."""
    derived = analysed.derived
    ir = derived.ir
    P = prefix_of(ir.name)
    flt = filters(ir)
    N = ir.M
    command_lines, unused = _command_lines(derived, analysed.tuning)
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
        "kin": emitted_call(derived.kinematics, P + "_"),
        "structured": derived.structure is not None,
        "controller_parts": controller_parts(derived),
        "nominal_step": "step_structured" if derived.structure is not None else "step_dense",
        "runtime_headers": runtime_headers(derived),
        "runtime_config": ([("FMCC_BLOCK_MAX", max(len(b.rows) for b in derived.structure.blocks))]
                           if derived.structure is not None else []),
    }
    if derived.structure is not None:
        context.update(_structure_context(derived, P))
    return context


def generate(analysed, plan) -> dict[str, str]:
    """All files of the generated directory, by name: ``analysed`` from the
    pipeline's analysis, ``plan`` its harness plan (None without a
    simulation section)."""
    derived = analysed.derived
    ir = derived.ir
    P = prefix_of(ir.name)
    context = controller_context(analysed, plan)
    files: dict[str, str] = {}
    render = renderer("function_modes", context, files)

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
        if has_model(ir):
            files[f"{ir.name}.xml"] = mjcf(ir, context["preamble"].format(template="MuJoCo model"))
        config, data = harness_contexts(derived, analysed.tuning, analysed.fallbacks, plan)
        render_typed = typed_renderer("function_modes", context["preamble"], files)
        render_typed("harness_config.h.jinja", "harness_config.h", config)
        render_typed("harness.c.jinja", "harness.c", data)
        files.update(shared_runtime(list(HARNESS_RUNTIME)))
        render("Makefile.jinja", "Makefile")
        render_typed("CMakeLists.txt.jinja", "CMakeLists.txt",
                     CMakeProject(P, P.upper(), ("harness.c", "fmcc_modes_harness.c")))
    return dict(sorted(files.items()))
