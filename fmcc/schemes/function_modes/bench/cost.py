"""``fmcc bench``: the generated step's cost, measured in one run.

The harness (``--bench``, built with ``FMCC_DENSE_VARIANT``) runs the
closed loop in chunks of samples, recording each sample's state and input,
and times three variants on the recorded states, each in its own pass so
that none evicts another's code and data between its samples: the nominal
step, the step with a performance limit forced active, and the step that
solves a dense M×M elimination. The NumPy reference is timed on the
inputs the harness recorded, stepping its own state along. Besides times:
fmcc's compile time and the controller's figures of :mod:`fmcc.bench`.
"""

from __future__ import annotations

import time

import numpy as np

from fmcc.bench import run_bench
from fmcc.codegen.render import prefix_of
from fmcc.schemes.function_modes.reference.step import ReferenceController


def _parse_run(stdout: str) -> tuple[dict[str, float], list[np.ndarray]]:
    figures, inputs = {}, []
    for line in stdout.splitlines():
        if line.startswith("input "):
            inputs.append(np.array(line.split()[1:], dtype=float))
        elif line.startswith("steps "):
            fields = line.split()
            figures = {k: float(v) for k, v in zip(fields[0::2], fields[1::2])}
    return figures, inputs


def _numpy_times(ir, tuning, inputs: list[np.ndarray]) -> np.ndarray:
    """ReferenceController.step on the recorded inputs, from its first state."""
    controller = ReferenceController(ir, tuning)
    state = controller.initial_state(ir.simulation.role_schedule[0][1] if ir.simulation else 0)
    M = ir.M
    samples = []
    for vector in inputs:
        q, ref = vector[:M], vector[M:]
        t0 = time.perf_counter_ns()
        controller.step(state, q, ref)
        samples.append(time.perf_counter_ns() - t0)
    return np.array(samples, dtype=float)


def _none_if_negative(value: float) -> float | None:
    return None if value < 0 else value


def bench(analysed, files: dict[str, str], steps: int = 100_000) -> dict:
    """The figures of ``fmcc bench`` for an analysed spec and its generated
    files (``compile_s`` is added by the caller, who timed the compile)."""
    ir = analysed.ir
    P = prefix_of(ir.name)
    stdout, controller, _ = run_bench(files, P, f"{P}_step", steps,
                                      extra_flags=("-O2", "-DFMCC_DENSE_VARIANT"))
    figures, inputs = _parse_run(stdout)
    numpy_samples = _numpy_times(ir, analysed.tuning, inputs)
    step_ns = figures["median_ns"]
    dense_ns = figures.get("dense_median_ns")
    pl_ns = _none_if_negative(figures.get("pl_median_ns", -1.0))
    numpy_ns = float(np.median(numpy_samples))
    result = {
        "spec": ir.name, "M": ir.M, "structured": analysed.derived.structure is not None,
        "steps": int(figures["steps"]),
        "step_ns_median": step_ns, "step_ns_p999": figures["p999_ns"],
        # a fixed busy loop as long as the step's median, timed as often: the
        # machine's own tail in the same run
        "noise_ns_median": figures["noise_median_ns"], "noise_ns_p999": figures["noise_p999_ns"],
        "step_pl_ns_median": pl_ns, "step_pl_ns_p999": _none_if_negative(figures.get("pl_p999_ns", -1.0)),
        "pl_steps": int(figures.get("pl_steps", 0)),
        "dense_lu_ns_median": dense_ns, "dense_lu_ns_p999": figures.get("dense_p999_ns"),
        "numpy_ns_median": numpy_ns, "numpy_steps": len(numpy_samples),
        "pl_over_step": pl_ns / step_ns if pl_ns else None,
        "dense_over_step": dense_ns / step_ns if dense_ns else None,
        "numpy_over_step": numpy_ns / step_ns,
    }
    result.update(controller)
    return result
