"""Render the generated directory of a virtual-arm system.

Decisions are made in :mod:`~fmcc.schemes.virtual_arms.emit.contexts`: each
template (``templates/*.jinja`` beside this module) renders one typed
context and loops over the lists prepared there. The fixed C of the harness
is the runtime in ``fmcc/runtime`` (fmcc_varm_harness.c, fmcc_cholesky.h),
copied verbatim. The CasADi functions go through
the shared helpers of :mod:`fmcc.codegen.casadi_c`: ``P_kinematics.c`` holds
the subsystems and Q(θ) (what a controller needs), ``P_sim.c`` the arm's
dynamics, H and the desired positions (what the harness needs).
"""

from __future__ import annotations

from fmcc.codegen.casadi_c import emitted_call, generate_casadi, in_build_precision
from fmcc.codegen.render import preamble_of, prefix_of, shared_runtime, typed_renderer
from fmcc.schemes.virtual_arms.emit.contexts import RUNTIME_FILES, varm_contexts
from fmcc.schemes.virtual_arms.mujoco.model import mjcf


def casadi_calls(derived) -> dict:
    """Symbol → the work sizes of each CasADi function as emitted."""
    P = prefix_of(derived.system.name)
    return {call.symbol: call for call in (emitted_call(f, P + "_") for f in
                                           (*derived.subsystems, derived.potential, derived.desired,
                                            derived.mass, derived.bias, derived.energy))}


def generate(derived, plan) -> dict[str, str]:
    """All files of the generated directory, by name (``plan``: the harness
    plan of pipeline.plan_harness)."""
    P = prefix_of(derived.system.name)
    casadi_banner = preamble_of(derived.system.name).format(template="CasADi codegen")
    files: dict[str, str] = {}
    files.update(generate_casadi([*derived.subsystems, derived.potential], f"{P}_kinematics", P + "_",
                                 casadi_banner))
    files.update(generate_casadi([derived.desired, derived.mass, derived.bias, derived.energy],
                                 f"{P}_sim", P + "_", casadi_banner))
    calls = casadi_calls(derived)
    contexts = varm_contexts(derived, plan, calls)
    preamble = preamble_of(derived.system.name)
    render = typed_renderer("virtual_arms", preamble, files)
    render("controller.h.jinja", f"{P}.h", contexts.controller_header)
    render("controller.c.jinja", f"{P}.c", contexts.controller_source)
    # constants and maths in the build's precision (fmcc_real.h), as CasADi's are
    files[f"{P}.c"] = in_build_precision(files[f"{P}.c"])
    render("harness_config.h.jinja", "harness_config.h", contexts.harness_config)
    render("harness.c.jinja", "harness.c", contexts.harness_data)
    render("Makefile.jinja", "Makefile", contexts.makefile)
    render("CMakeLists.txt.jinja", "CMakeLists.txt", contexts.cmake)
    render("binding.py.jinja", f"{P}.py", contexts.binding)
    files.update(shared_runtime(list(RUNTIME_FILES)))
    files[f"{derived.system.name}.xml"] = mjcf(
        derived.system, preamble.format(template="fmcc/schemes/virtual_arms/mujoco/model.py"))
    return dict(sorted(files.items()))
