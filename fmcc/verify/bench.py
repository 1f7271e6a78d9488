"""``fmcc bench``: the generated step's cost, measured in one run.

The harness (``--bench``, built with ``FMCC_DENSE_VARIANT``) runs the
closed loop in chunks of samples, recording each sample's state and input,
and times three variants on the recorded states, each in its own pass so
that none evicts another's code and data between its samples: the nominal
step, the step with a performance limit forced active, and the step that
solves a dense M×M elimination. The NumPy reference is timed on the
inputs the harness recorded, stepping its own state along. Besides times:
fmcc's compile time and gcc's (the controller's two files at -O2), code size (``size``), the state struct's
size and the deepest stack of the step (gcc ``-fcallgraph-info=su``: frame
sizes along the worst call path; the code has no recursion).
"""

from __future__ import annotations

import re
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from fmcc.codegen.generate import prefix_of
from fmcc.codegen.write import write_directory
from fmcc.pipeline import analyse, generate_files
from fmcc.reference.step import ReferenceController
from fmcc.verify.build import STRICT_FLAGS, build, run_harness

_NODE = re.compile(r'node: \{ title: "(?P<title>[^"]+)" label: "[^"]*?\\n[^"]*?\\n(?P<bytes>\d+) bytes')
_EDGE = re.compile(r'edge: \{ sourcename: "(?P<source>[^"]+)" targetname: "(?P<target>[^"]+)"')


def deepest_stack(callgraphs: list[str], root: str) -> int:
    """Bytes of stack on the worst call path from ``root``, from gcc's
    ``.ci`` call graphs (frames of functions without a size count 0)."""
    frames: dict[str, int] = {}
    calls: dict[str, set[str]] = {}
    for text in callgraphs:
        for m in _NODE.finditer(text):
            frames[m["title"]] = int(m["bytes"])
        for m in _EDGE.finditer(text):
            calls.setdefault(m["source"], set()).add(m["target"])
    depth: dict[str, int] = {}

    def visit(name: str) -> int:
        if name not in depth:
            depth[name] = frames.get(name, 0) + max((visit(c) for c in calls.get(name, ())), default=0)
        return depth[name]
    return visit(root)


def _controller_figures(directory: Path, P: str) -> dict:
    """Code size, state size and stack depth of the controller alone."""
    sources = [f"{P}.c", f"{P}_kinematics.c"]
    flags = list(STRICT_FLAGS) + ["-O2", "-c", "-fstack-usage", "-fcallgraph-info=su"]
    start = time.perf_counter()
    subprocess.run(["gcc", *flags, *sources], cwd=directory, check=True, capture_output=True)
    gcc_s = time.perf_counter() - start
    sizes = subprocess.run(["size", *[s[:-2] + ".o" for s in sources]], cwd=directory, check=True,
                           capture_output=True, text=True).stdout.splitlines()[1:]
    text = {line.split()[-1]: int(line.split()[0]) for line in sizes}
    probe = directory / "state_size.c"
    probe.write_text(f'#include <stdio.h>\n#include "{P}.h"\n'
                     f'int main(void) {{ printf("%lu\\n", (unsigned long)sizeof({P}_state)); return 0; }}\n')
    subprocess.run(["gcc", *STRICT_FLAGS, "-o", "state_size", "state_size.c"], cwd=directory, check=True,
                   capture_output=True)
    state_bytes = int(subprocess.run(["./state_size"], cwd=directory, check=True, capture_output=True,
                                     text=True).stdout)
    graphs = [(directory / (s[:-2] + ".ci")).read_text() for s in sources]
    return {"gcc_s": gcc_s, "code_bytes": sum(text.values()), "code_bytes_controller": text[f"{P}.o"],
            "code_bytes_kinematics": text[f"{P}_kinematics.o"], "state_bytes": state_bytes,
            "stack_bytes": deepest_stack(graphs, f"{P}_step")}


def _parse_run(stdout: str) -> tuple[dict[str, float], list[np.ndarray]]:
    figures, inputs = {}, []
    for line in stdout.splitlines():
        if line.startswith("input "):
            inputs.append(np.array(line.split()[1:], dtype=float))
        elif line.startswith("steps "):
            fields = line.split()
            figures = {k: float(v) for k, v in zip(fields[0::2], fields[1::2])}
    return figures, inputs


def _numpy_times(ir, inputs: list[np.ndarray]) -> np.ndarray:
    """ReferenceController.step on the recorded inputs, from its first state."""
    controller = ReferenceController(ir)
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


def bench(spec: str, overrides=(), steps: int = 100_000) -> dict:
    start = time.perf_counter()
    analysed = analyse(spec, overrides)
    files = generate_files(analysed)
    compile_s = time.perf_counter() - start
    ir = analysed.ir
    P = prefix_of(ir.name)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp, "generated")
        write_directory(files, str(out))
        build(out, extra_flags=("-O2", "-DFMCC_DENSE_VARIANT"))
        run = run_harness(out, "--bench", str(steps))
        controller = _controller_figures(out, P)
    figures, inputs = _parse_run(run.stdout)
    numpy_samples = _numpy_times(ir, inputs)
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
        "compile_s": compile_s,
    }
    result.update(controller)
    return result
