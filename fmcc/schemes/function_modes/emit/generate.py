"""Render the generated directory of a function-based system: the thin
entry that renders each file from its typed context and copies the runtime.

The controller's data is :mod:`.controller` (``fmcc_NAME.h``,
``fmcc_NAME.c``, the Makefile), the harness's :mod:`.harness`; the fixed C is
the runtime in ``fmcc/runtime/`` (docs/runtime.md), which
:func:`runtime_files` and ``HARNESS_RUNTIME`` copy verbatim into the
directory. Output is deterministic: no dates, no absolute paths.
"""

from __future__ import annotations

from fmcc.codegen.casadi_c import generate_casadi, in_build_precision
from fmcc.codegen.render import CMakeProject, prefix_of, preamble_of, shared_runtime, typed_renderer
from fmcc.schemes.function_modes.emit.controller import (controller_header, controller_source, makefile,
                                                         runtime_headers)
from fmcc.schemes.function_modes.emit.harness import harness_contexts
from fmcc.schemes.function_modes.kinds import command_lines
from fmcc.errors import SpecError, format_path
from fmcc.schemes.function_modes.mujoco.model import mjcf, unavailable

#: the harness runtime (fmcc/runtime) a directory with a simulation section
#: holds: compiled as a translation unit of its own beside harness.c
HARNESS_RUNTIME = ("fmcc_modes_harness.c", "fmcc_modes_harness.h", "fmcc_report.h", "fmcc_noise.h",
                   "fmcc_bench.h", "fmcc_trajectory.h", "fmcc_targets.mk")


def runtime_files(derived) -> dict[str, str]:
    """The runtime files the controller of ``derived`` includes, by name, as
    their text: copied verbatim from fmcc/runtime into the generated
    directory."""
    return shared_runtime(runtime_headers(derived))


def mujoco_unavailable(name: str, reason, preamble: str) -> str:
    """The note that stands where ``NAME.xml`` would: the MuJoCo plant's
    reason, at the spec's node (the spec file's name and line are left out,
    so the directory's bytes do not depend on where the spec was)."""
    return (f"{preamble}\n\n"
            f"No MuJoCo model ({name}.xml): the MuJoCo plant cannot represent this spec.\n"
            f"{format_path(reason.path)}: {reason.message}\n\n"
            "Everything else here is complete: `make test` runs the harness on fmcc's own plant,\n"
            "and so does `fmcc simulate SPEC`. `fmcc simulate SPEC --plant mujoco` refuses the\n"
            "spec with the line above, located in the spec (docs/mujoco.md).\n")


def generate(analysed, plan) -> dict[str, str]:
    """All files of the generated directory, by name: ``analysed`` from the
    pipeline's analysis, ``plan`` its harness plan (None without a
    simulation section)."""
    derived = analysed.derived
    ir = derived.ir
    P = prefix_of(ir.name)
    preamble = preamble_of(ir.name)
    files: dict[str, str] = {}
    render = typed_renderer("function_modes", preamble, files)

    render("controller.h.jinja", f"{P}.h", controller_header(derived))
    # one C statement per task function, printed from its kind's law (kinds/)
    lines, unused = command_lines(derived.ir.functions, analysed.tuning)
    render("controller.c.jinja", f"{P}.c", controller_source(derived, analysed.tuning, lines, unused))
    # the controller's constants and maths in the build's precision, as
    # CasADi's are (fmcc_real.h; the float build has no double in it)
    files[f"{P}.c"] = in_build_precision(files[f"{P}.c"])
    files.update(runtime_files(derived))
    kinematics = [derived.kinematics] + ([derived.step_kinematics] if derived.structure else [])
    # one test per run of output stores: gcc takes minutes over the dense
    # kinematics' 70,000 branches at M = 180 (fmcc/codegen/casadi_c.py)
    files.update(generate_casadi(kinematics, f"{P}_kinematics", P + "_",
                                 preamble.format(template="CasADi codegen"), group_stores=True))
    if ir.simulation is not None:
        files.update(generate_casadi([derived.plant_step, derived.scenario, derived.plant_forces,
                                      derived.plant_truth],
                                     f"{P}_sim", P + "_",
                                     preamble.format(template="CasADi codegen"), group_stores=True))
        # the MuJoCo model where that plant can represent the spec; where it
        # cannot, its limitation must not stop compile (issue 28): a note
        # in the model's place says why, and only --plant mujoco refuses
        reason = unavailable(ir)
        if reason is None:
            try:
                files[f"{ir.name}.xml"] = mjcf(ir, preamble.format(template="MuJoCo model"))
            except SpecError as refused:   # MuJoCo's own compiler said no
                reason = refused
        if reason is not None:
            files[f"{ir.name}.mujoco-unavailable.txt"] = mujoco_unavailable(ir.name, reason,
                                                                            preamble.format(template="MuJoCo model, unavailable"))
        config, data = harness_contexts(derived, analysed.tuning, analysed.fallbacks, plan)
        render("harness_config.h.jinja", "harness_config.h", config)
        render("harness.c.jinja", "harness.c", data)
        files.update(shared_runtime(list(HARNESS_RUNTIME)))
        render("Makefile.jinja", "Makefile", makefile(derived))
        render("CMakeLists.txt.jinja", "CMakeLists.txt",
               CMakeProject(P, P.upper(), ("harness.c", "fmcc_modes_harness.c")))
    return dict(sorted(files.items()))
