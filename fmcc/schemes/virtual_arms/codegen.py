"""Render the generated directory of a virtual-arm system.

Decisions are made here; the templates (``templates/*.jinja`` beside this module) loop over
the lists prepared by :func:`varm_context`. The CasADi functions go through
the shared helpers of :mod:`fmcc.codegen.casadi_c`: ``P_kinematics.c`` holds
the subsystems and Q(θ) (what a controller needs), ``P_sim.c`` the arm's
dynamics, H and the desired positions (what the harness needs).
"""

from __future__ import annotations

from fmcc.codegen.casadi_c import CasadiCall, emitted_call, generate_casadi, in_build_precision
from fmcc.codegen.cfloat import c_number, c_stated
from fmcc.codegen.render import preamble_of, prefix_of, renderer, shared_runtime
from fmcc.schemes.virtual_arms.mujoco_model import mjcf


def varm_context(derived, plan, calls: dict[str, CasadiCall]) -> dict:
    """The templates' data: ``plan`` the harness plan (pipeline.plan_harness),
    ``calls`` the emitted CasADi functions' sizes."""
    system = derived.system
    P = prefix_of(system.name)
    return {
        "preamble": preamble_of(system.name),
        "name": system.name, "P": P, "PU": P.upper(), "GUARD": P.upper() + "_H",
        "m": system.m, "n": system.n, "arm_names": [a.name for a in system.arms],
        "arms": [{"index": a.index, "name": a.name, "call": calls[P + "_" + f.name()]}
                 for a, f in zip(system.arms, derived.subsystems)],
        "potential": calls[P + "_" + derived.potential.name()],
        "desired": calls[P + "_" + derived.desired.name()],
        "mass": calls[P + "_" + derived.mass.name()],
        "bias": calls[P + "_" + derived.bias.name()],
        "energy": calls[P + "_" + derived.energy.name()],
        "g_max": c_number(system.g_max), "s0": c_number(system.s0), "alpha": c_number(system.alpha),
        "alpha_scaled": int(system.alpha_scaled_by_gprime),
        "step": c_number(system.step), "steps": int(round(system.duration / system.step)),
        "record_every": system.record_every, "settle_speed": c_number(system.settle_speed),
        # computed by the NumPy reference: embedded at a stated precision
        "h_tolerance": c_stated(plan.h_tolerance),
        "constant_goals": int(system.desired_constant),
        "initial": [c_number(v) for v in (*system.q0, *system.dq0, system.s0)],
        "checkpoints": [{"state": [c_number(v) for v in c.state], "output": [c_stated(v) for v in c.output]}
                        for c in plan.checkpoints],
    }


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
    calls = {call.symbol: call for call in (emitted_call(f, P + "_") for f in
                                            (*derived.subsystems, derived.potential, derived.desired,
                                             derived.mass, derived.bias, derived.energy))}
    context = varm_context(derived, plan, calls)
    render = renderer(__package__, context, files)
    render("controller.h.jinja", f"{P}.h")
    render("controller.c.jinja", f"{P}.c")
    # constants and maths in the build's precision (fmcc_real.h), as CasADi's are
    files[f"{P}.c"] = in_build_precision(files[f"{P}.c"])
    render("harness.c.jinja", "harness.c")
    render("Makefile.jinja", "Makefile")
    render("CMakeLists.txt.jinja", "CMakeLists.txt")
    render("binding.py.jinja", f"{P}.py")
    files.update(shared_runtime(["fmcc_bench.h", "fmcc_trajectory.h", "fmcc_targets.mk"]))
    files[f"{derived.system.name}.xml"] = mjcf(
        derived.system, context["preamble"].format(template="fmcc/schemes/virtual_arms/mujoco_model.py"))
    return dict(sorted(files.items()))
