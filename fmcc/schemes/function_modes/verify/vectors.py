"""Back-to-back comparison of the generated step with the NumPy reference.

Random controller states and inputs are written to the harness' ``--vectors``
mode; each output line is compared with :class:`ReferenceController` on the
same state. The protocol is documented in ``fmcc/runtime/fmcc_modes_harness.c`` (``read_vector``).
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmcc.schemes.function_modes.ir import SystemIR
from fmcc.schemes.function_modes.reference.step import ReferenceController, State


@dataclass(frozen=True)
class Comparison:
    cases: int
    max_relative_error: float
    status_mismatches: int
    displacement_mismatches: int
    worst_case: int


def random_states(ir: SystemIR, tuning, count: int, seed: int = 1) -> list[tuple[State, np.ndarray, np.ndarray]]:
    """Random but plausible states: configurations around the nominal one,
    filter states near them, limits sometimes active, any role (``tuning``:
    the functions' gains, tune.py)."""
    rng = np.random.default_rng(seed)
    controller = ReferenceController(ir, tuning)
    M, F, L = ir.M, len(ir.functions), len(ir.limits)
    q0 = np.array(ir.nominal_q_r)
    cases = []
    for _ in range(count):
        q = q0 + rng.normal(0, 0.05, M)
        state = controller.initial_state(int(rng.integers(len(ir.roles))))
        state.initialized = int(rng.random() < 0.95)
        state.latch_pending = int(rng.random() < 0.2)
        state.z_v = q + rng.normal(0, 1e-4, M)
        state.w_dis = rng.normal(0, 2.0, M)
        state.w_reac = rng.normal(0, 2.0, M)
        state.latched = controller.kinematics(q)[0] + rng.normal(0, 0.01, F)
        state.limit_active = rng.choice([-1, 0, 0, 1], L) if L else np.zeros(0, int)
        ref = np.array([f.reference for f in ir.functions]) + rng.normal(0, 1.0, F)
        cases.append((state, q, ref))
    return cases


def _line(state: State, q, ref) -> str:
    numbers = [state.role, state.latch_pending, state.initialized]
    text = " ".join(str(int(v)) for v in numbers)
    reals = np.concatenate([state.z_v, state.w_dis, state.w_reac, state.latched])
    text += " " + " ".join(repr(float(v)) for v in reals)
    text += "".join(f" {int(v)}" for v in state.limit_active)
    text += " " + " ".join(repr(float(v)) for v in np.concatenate([q, ref]))
    return text


def compare(directory: str | Path, ir: SystemIR, tuning, count: int = 1000, seed: int = 1) -> Comparison:
    """Run ``count`` random states through the C step and the reference
    (with the functions' gains ``tuning``, tune.py)."""
    cases = random_states(ir, tuning, count, seed)
    lines = "\n".join(_line(*case) for case in cases) + "\n"
    result = subprocess.run([str(Path(directory) / "harness"), "--vectors"], input=lines,
                            capture_output=True, text=True, check=True, timeout=300)
    outputs = result.stdout.splitlines()
    if len(outputs) != count:
        raise AssertionError(f"harness answered {len(outputs)} of {count} vectors")
    controller = ReferenceController(ir, tuning)
    M, F, L = ir.M, len(ir.functions), len(ir.limits)
    N = M
    worst, worst_case, status_bad, displaced_bad = 0.0, -1, 0, 0
    for i, ((state, q, ref), line) in enumerate(zip(cases, outputs)):
        state = state.copy()
        out = controller.step(state, q, ref)
        fields = line.split()
        c_status = int(fields[0])
        c = np.array(fields[1:], dtype=float)
        sizes = [M, F, F, F, L, M, M, N, M, M, M, F, L]
        parts = np.split(c, np.cumsum(sizes)[:-1])
        (current, x_F, dx_F, f_F, value_L, accel, tau_dis, displaced,
         z_v, w_dis, w_reac, latched, active) = parts
        reference = [out.current, out.x_F, out.dx_F, out.f_F, out.accel_ref,
                     out.tau_dis, state.z_v, state.w_dis, state.w_reac, state.latched]
        generated = [current, x_F, dx_F, f_F, accel, tau_dis, z_v, w_dis, w_reac, latched]
        for ref_value, c_value in zip(reference, generated):
            # relative error, with a floor of 1 in the unit of each value so
            # that entries near zero are compared absolutely
            scale = np.maximum(1.0, np.abs(ref_value))
            error = float(np.max(np.abs(ref_value - c_value) / scale)) if ref_value.size else 0.0
            if error > worst:
                worst, worst_case = error, i
        status_bad += int(c_status != out.status)
        displaced_bad += int(not np.array_equal(displaced.astype(int), out.displaced_by)
                             or not np.array_equal(active.astype(int), state.limit_active))
    return Comparison(count, worst, status_bad, displaced_bad, worst_case)
