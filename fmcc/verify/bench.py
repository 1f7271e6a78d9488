"""``fmcc bench``: time the generated step against the NumPy reference.

A first version (the full benchmark with a PL-active variant and a dense-LU
variant is issue 6): the harness times the step on the scenario's own
closed-loop states; the reference is timed on the same scenario.
"""

from __future__ import annotations

import tempfile
import time

import numpy as np

from fmcc.codegen.write import write_directory
from fmcc.pipeline import analyse, generate_files
from fmcc.reference.step import ReferenceController
from fmcc.verify.build import build, run_harness


def bench(spec: str, overrides=(), steps: int = 100_000) -> dict:
    start = time.perf_counter()
    analysed = analyse(spec, overrides)
    files = generate_files(analysed)
    compile_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        out = f"{tmp}/generated"
        write_directory(files, out)
        start = time.perf_counter()
        build(out)
        gcc_s = time.perf_counter() - start
        run = run_harness(out, "--bench", str(steps))
    fields = run.stdout.split()
    figures = dict(zip(fields[0::2], fields[1::2]))
    ir = analysed.ir
    controller = ReferenceController(ir)
    state = controller.initial_state()
    q = np.array(ir.nominal_q_r)
    ref = np.array([f.reference for f in ir.functions])
    samples = []
    for _ in range(2000):
        t0 = time.perf_counter_ns()
        controller.step(state, q, ref)
        samples.append(time.perf_counter_ns() - t0)
    step_ns = float(figures["median_ns"])
    numpy_ns = float(np.median(samples))
    return {"step_ns_median": step_ns, "step_ns_p999": float(figures["p999_ns"]),
            "step_pl_ns_median": None, "dense_lu_ns_median": None,
            "numpy_ns_median": numpy_ns, "numpy_over_step": numpy_ns / step_ns,
            "compile_s": compile_s, "gcc_s": gcc_s, "steps": int(figures["steps"])}
