"""The virtual-arm scheme's chain (DESIGN.md, "Pipeline"):

1. load     — :func:`fmcc.spec.load.load` (the model picked by ``scheme``; by the registry,
   :func:`fmcc.schemes.load`, or this scheme's :func:`~fmcc.schemes.virtual_arms.scheme.analyse`)
2. resolve  — :func:`fmcc.schemes.virtual_arms.resolve.resolve.resolve`: models → frozen VarmSystem
3. derive   — :func:`fmcc.schemes.virtual_arms.derive.derive.derive`: CasADi functions
4. analyse  — :func:`fmcc.schemes.virtual_arms.analysis.cases.case_reports`: Section 3.3's cases
   and, for a compile, the harness plan (:func:`plan_harness`)
5. generate — :func:`fmcc.schemes.virtual_arms.emit.generate.generate`: C sources and build files
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmcc.errors import SpecError, SpecErrors
from fmcc.schemes.virtual_arms.reference import step as ref
from fmcc.spec.load import LoadedSpec
from fmcc.spec.numeric import numerics_refused
from fmcc.schemes.virtual_arms.analysis.cases import CaseReport, case_reports
from fmcc.schemes.virtual_arms.derive.derive import DerivedVarm, derive
from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.schemes.virtual_arms.resolve.resolve import resolve


@dataclass(frozen=True)
class AnalysedVarm:
    loaded: LoadedSpec
    derived: DerivedVarm
    cases: tuple[CaseReport, CaseReport]

    @property
    def system(self) -> VarmSystem:
        return self.derived.system


def check_potential(system: VarmSystem) -> None:
    """Q(θ) > 0 with a finite ∂Q/∂θ at the initial posture (eq. 6): eq. 19
    divides by Q and eq. 9 pushes along ∂Q/∂θ from the first sample, so a
    potential outside its domain there (``sqrt(q1 - 3)`` at q1 < 3) or
    non-positive is refused before anything runs, located at the potential."""
    theta = np.array(system.q0)
    path = ("potential", "expression") if system.potential.kind == "expression" else ("potential", "kind")
    at = "[" + ", ".join(f"{v:.6g}" for v in theta) + "]"
    try:
        with np.errstate(all="raise"):
            Q, grad = ref.potential(system, theta)
    except (ValueError, ZeroDivisionError, OverflowError, FloatingPointError, np.linalg.LinAlgError) as error:
        raise SpecError(path, f"the potential is not defined at the initial posture q = {at}: "
                        f"a function is outside its domain there ({error})") from None
    if not (np.isfinite(Q) and np.all(np.isfinite(grad))):
        raise SpecError(path, f"the potential is not finite at the initial posture q = {at} "
                        f"(Q = {Q:.6g}, dQ/dq = {np.array2string(np.asarray(grad), precision=6)})")
    if system.potential.sign > 0 and Q <= 0:
        raise SpecError(path, f"the potential Q = {Q:.6g} at the initial posture q = {at} must be "
                        "positive (eq. 6; eq. 19 divides by Q): raise epsilon or change the expression")


def analyse_loaded(loaded: LoadedSpec) -> AnalysedVarm:
    try:
        system = resolve(loaded.spec)
        check_potential(system)
        derived = derive(system)
    except (SpecError, SpecErrors) as error:
        raise loaded.locate(error) from None
    with numerics_refused(loaded, "the case analysis (Section 3.3)"):
        cases = case_reports(system)
    return AnalysedVarm(loaded, derived, cases)


#: relative rise of H per integration step the harness accepts (RK4 rounding
#: and truncation; measured rises are below 1e-10·H(0), docs/virtual-arms.md)
H_TOLERANCE = 1e-9
#: the recorded states at which the harness compares with the reference
CHECKPOINT_COUNT = 4


@dataclass(frozen=True)
class Checkpoint:
    """A state (θ, θ̇, s) and what the reference controller computes there
    (τ, ṡ)."""
    state: tuple[float, ...]
    output: tuple[float, ...]


@dataclass(frozen=True)
class VarmHarnessPlan:
    """What the generated harness checks, decided before codegen."""
    checkpoints: tuple[Checkpoint, ...]
    #: the largest rise of H per integration step it accepts
    h_tolerance: float


def checkpoints(system: VarmSystem, count: int = CHECKPOINT_COUNT, seed: int = 5) -> tuple[Checkpoint, ...]:
    """Seeded states around the initial one and what the reference computes there."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(count):
        theta = np.array(system.q0) + rng.uniform(-0.5, 0.5, system.m)
        dtheta = rng.uniform(-1, 1, system.m)
        s = system.s0 + rng.uniform(-0.5, 0.5)
        out = ref.control(system, theta, dtheta, s, ref.desired(system, 0.0))
        rows.append(Checkpoint(tuple(float(v) for v in (*theta, *dtheta, s)),
                               tuple(float(v) for v in (*out.tau, out.sdot))))
    return tuple(rows)


def plan_harness(analysed: AnalysedVarm) -> VarmHarnessPlan:
    system = analysed.system
    h0 = ref.energy(system, np.array(system.q0), np.array(system.dq0), system.s0,
                    ref.desired(system, 0.0))
    return VarmHarnessPlan(checkpoints(system), H_TOLERANCE * max(1.0, abs(float(h0))))


def generate_files(analysed) -> dict[str, str]:
    """The generated directory's files, ``fmcc.hash`` included."""
    from fmcc.scheme import compile_files
    return compile_files(analysed)
