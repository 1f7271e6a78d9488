"""What every scheme's ``fmcc bench`` measures alike: building the generated
directory, running its harness, and the controller's code size, state size
and deepest stack (gcc ``-fcallgraph-info=su``: frame sizes along the worst
call path; the generated code has no recursion)."""

from __future__ import annotations

import re
import tempfile
import time
from pathlib import Path

from fmcc.build import STRICT_FLAGS, build, run_harness, run_tool
from fmcc.codegen.write import write_directory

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


def controller_figures(directory: Path, P: str, root: str) -> dict:
    """Code size, state size and stack depth (from the function ``root``) of
    the controller alone: its two files ``P.c`` and ``P_kinematics.c``, at -O2."""
    sources = [f"{P}.c", f"{P}_kinematics.c"]
    flags = list(STRICT_FLAGS) + ["-O2", "-c", "-fstack-usage", "-fcallgraph-info=su"]
    start = time.perf_counter()
    run_tool(["gcc", *flags, *sources], directory)
    gcc_s = time.perf_counter() - start
    sizes = run_tool(["size", *[s[:-2] + ".o" for s in sources]], directory).splitlines()[1:]
    text = {line.split()[-1]: int(line.split()[0]) for line in sizes}
    probe = directory / "state_size.c"
    probe.write_text(f'#include <stdio.h>\n#include "{P}.h"\n'
                     f'int main(void) {{ printf("%lu\\n", (unsigned long)sizeof({P}_state)); return 0; }}\n')
    run_tool(["gcc", *STRICT_FLAGS, "-o", "state_size", "state_size.c"], directory)
    state_bytes = int(run_tool(["./state_size"], directory, what="the state size probe"))
    graphs = [(directory / (s[:-2] + ".ci")).read_text() for s in sources]
    return {"gcc_s": gcc_s, "code_bytes": sum(text.values()), "code_bytes_controller": text[f"{P}.o"],
            "code_bytes_kinematics": text[f"{P}_kinematics.o"], "state_bytes": state_bytes,
            "stack_bytes": deepest_stack(graphs, root)}




def run_bench(files: dict[str, str], P: str, root: str, steps: int,
              extra_flags=("-O2",)) -> tuple[str, dict, float]:
    """Write, build (timed) and run ``harness --bench STEPS`` in a scratch
    directory: the harness's output, the controller's figures (stack depth
    from the function ``root``), gcc's seconds for the whole build."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp, "generated")
        write_directory(files, str(out))
        start = time.perf_counter()
        build(out, extra_flags=extra_flags)
        build_s = time.perf_counter() - start
        run = run_harness(out, "--bench", str(steps))
        return run.stdout, controller_figures(out, P, root), build_s
