"""The typed data of each template of the virtual-arm scheme: one frozen
dataclass per kind of generated file, built from the derived system, the
harness plan and the emitted CasADi functions' sizes.

Every decision is taken here (numbers printed for C, names, file lists);
a template only reads fields. A field a context lacks is a TypeError where
the context is built, a name a template reads that its context lacks is an
error of StrictUndefined (:func:`fmcc.codegen.render.typed_renderer`).
"""

from __future__ import annotations

from dataclasses import dataclass

from fmcc.codegen.casadi_c import CasadiCall
from fmcc.codegen.cfloat import c_number, c_stated
from fmcc.codegen.render import CMakeProject, c_string, prefix_of

#: the runtime's C source the harness links (fmcc/runtime/fmcc_varm_harness.c)
HARNESS_RUNTIME_SOURCES = ("fmcc_varm_harness.c",)
#: the runtime's headers a generated directory holds beside fmcc_real.h
#: (which the CasADi files bring)
RUNTIME_HEADERS = ("fmcc_bench.h", "fmcc_cholesky.h", "fmcc_trajectory.h", "fmcc_varm_harness.h")
#: every fixed file a generated directory copies from fmcc/runtime
RUNTIME_FILES = (*RUNTIME_HEADERS, *HARNESS_RUNTIME_SOURCES, "fmcc_targets.mk")


@dataclass(frozen=True)
class SubsystemCall:
    """Subsystem ``index`` (0-based), the virtual arm ``name``, and the
    CasADi function that computes its τⁱ, δⁱ and Xᵢ (eqs. 9–10)."""
    index: int
    name: str
    call: CasadiCall


@dataclass(frozen=True)
class ControllerHeader:
    """controller.h.jinja: the controller's declarations."""
    name: str
    P: str
    PU: str
    GUARD: str
    m: int
    n: int
    arm_names: tuple[str, ...]
    arms: tuple[SubsystemCall, ...]


@dataclass(frozen=True)
class ControllerSource:
    """controller.c.jinja: the subsystems, their sum (eq. 8) and ṡ (eq. 19);
    the constants as C literals."""
    P: str
    m: int
    n: int
    g_max: str
    s0: str
    alpha: str
    #: 1 when α is scaled by g′(s) (Section 4.2)
    alpha_scaled: int
    arms: tuple[SubsystemCall, ...]
    potential: CasadiCall


@dataclass(frozen=True)
class HarnessConfig:
    """harness_config.h.jinja: what fmcc_varm_harness.c is built for (the
    numbers as C literals)."""
    name: str
    P: str
    m: int
    n: int
    step: str
    steps: int
    record_every: int
    h_tolerance: str
    settle_speed: str
    #: how many checkpoints HarnessData holds
    checkpoints: int
    #: 1 when every X* is constant (eq. 20 holds only then)
    constant_goals: int


@dataclass(frozen=True)
class CheckpointRow:
    """A checkpoint as C literals: the state (θ, θ̇, s) and the reference's
    (τ, ṡ) there."""
    state: tuple[str, ...]
    output: tuple[str, ...]


@dataclass(frozen=True)
class HarnessData:
    """harness.c.jinja: the spec's tables and the adapters of the CasADi
    functions the harness calls."""
    name: str
    P: str
    step: str
    steps: int
    record_every: int
    checkpoints: tuple[CheckpointRow, ...]
    initial: tuple[str, ...]
    #: the trajectory file's column names, as C string literals
    columns: tuple[str, ...]
    desired: CasadiCall
    mass: CasadiCall
    bias: CasadiCall
    energy: CasadiCall


@dataclass(frozen=True)
class Makefile:
    """Makefile.jinja: the prefix and the files the harness is built from."""
    P: str
    harness_sources: tuple[str, ...]
    headers: tuple[str, ...]


@dataclass(frozen=True)
class Binding:
    """binding.py.jinja: the ctypes binding of the controller and X*(t)."""
    name: str
    P: str
    m: int
    n: int
    arm_names: tuple[str, ...]
    step: str
    desired: CasadiCall


def trajectory_columns(system) -> tuple[str, ...]:
    """The harness's ``--trajectory`` columns (read back by c_engine):
    t, θ, θ̇, s, H, then each arm's goal X_v^*(t)."""
    return ("t", *(f"theta:{k + 1}" for k in range(system.m)), *(f"dtheta:{k + 1}" for k in range(system.m)),
            "s", "H", *(f"desired:{arm.name}.{axis}" for arm in system.arms for axis in ("x", "y")))


@dataclass(frozen=True)
class VarmContexts:
    """The context of every template, one field per kind of file."""
    controller_header: ControllerHeader
    controller_source: ControllerSource
    harness_config: HarnessConfig
    harness_data: HarnessData
    makefile: Makefile
    cmake: CMakeProject
    binding: Binding


def varm_contexts(derived, plan, calls: dict[str, CasadiCall]) -> VarmContexts:
    """The templates' data: ``plan`` the harness plan (pipeline.plan_harness),
    ``calls`` the emitted CasADi functions' sizes, by symbol."""
    system = derived.system
    P = prefix_of(system.name)

    def call_of(function) -> CasadiCall:
        return calls[P + "_" + function.name()]

    arms = tuple(SubsystemCall(arm.index, arm.name, call_of(f)) for arm, f in zip(system.arms, derived.subsystems))
    arm_names = tuple(arm.name for arm in system.arms)
    step, steps = c_number(system.step), int(round(system.duration / system.step))
    return VarmContexts(
        controller_header=ControllerHeader(system.name, P, P.upper(), P.upper() + "_H", system.m, system.n,
                                           arm_names, arms),
        controller_source=ControllerSource(P, system.m, system.n, c_number(system.g_max), c_number(system.s0),
                                           c_number(system.alpha), int(system.alpha_scaled_by_gprime), arms,
                                           call_of(derived.potential)),
        harness_config=HarnessConfig(
            system.name, P, system.m, system.n, step, steps, system.record_every,
            # computed by the NumPy reference: embedded at a stated precision
            c_stated(plan.h_tolerance), c_number(system.settle_speed), len(plan.checkpoints),
            int(system.desired_constant)),
        harness_data=HarnessData(
            system.name, P, step, steps, system.record_every,
            tuple(CheckpointRow(tuple(c_number(v) for v in c.state), tuple(c_stated(v) for v in c.output))
                  for c in plan.checkpoints),
            tuple(c_number(v) for v in (*system.q0, *system.dq0, system.s0)),
            tuple(c_string(column) for column in trajectory_columns(system)),
            call_of(derived.desired), call_of(derived.mass), call_of(derived.bias), call_of(derived.energy)),
        makefile=Makefile(P, ("harness.c", *HARNESS_RUNTIME_SOURCES),
                          (*RUNTIME_HEADERS, "fmcc_real.h", "harness_config.h", f"{P}.h", f"{P}_kinematics.h",
                           f"{P}_sim.h")),
        cmake=CMakeProject(P, P.upper(), ("harness.c", *HARNESS_RUNTIME_SOURCES)),
        binding=Binding(system.name, P, system.m, system.n, arm_names, step, call_of(derived.desired)),
    )
