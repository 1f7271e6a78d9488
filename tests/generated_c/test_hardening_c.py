"""Generated-C hardening (issue 7, item 2): every spec's harness built with gcc
and clang under AddressSanitizer and UndefinedBehaviorSanitizer and run clean;
valgrind memcheck clean; no heap and no recursion; step fuzzing with random,
extreme and non-finite inputs; a float build against the double build.

Sanitizer builds are -O0: the CasADi kinematics of grasp18 take ~40 s to
compile under -O1 with the sanitizers and ~2 s at -O0, and the sanitizers
check the same code either way.
"""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from fmcc.codegen.render import prefix_of
from fmcc.build import STRICT_FLAGS
from fmcc.schemes.function_modes.verify.vectors import random_states, _line

# FUNCTION_SPEC_NAMES: the function scheme's step, with its --vectors mode;
# the virtual-arm controller is checked through its own harness
# (tests/virtual_arms/test_virtual_arms.py)
from conftest import FUNCTION_SPEC_NAMES, SPEC_NAMES, require_tool

#: the slow tier (pytest -m slow; CI runs it after the default tier): sanitizers, valgrind and the fuzzers build and run every spec
pytestmark = pytest.mark.slow
SANITIZE = ("-O0", "-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
            "-fno-sanitize-recover=all")
#: sequences x steps of the step fuzzer, per spec and build; FMCC_FUZZ_LONG=K
#: runs K times as many sequences (a long run outside the suite's budget)
FUZZ_SEQUENCES, FUZZ_STEPS = 60 * int(os.environ.get("FMCC_FUZZ_LONG", "1")), 100
#: largest relative difference (floor 1 in each value's unit) of the float
#: build's step from the double build's on the back-to-back states
FLOAT_TOLERANCE = 1e-2


def _make(directory: Path, target: str, cc: str, flags: tuple[str, ...], binary: Path) -> Path:
    """Build the harness of ``directory`` into ``binary`` (its own copy, so
    several builds of one directory coexist)."""
    copy = binary.parent / f"{binary.name}.src"
    shutil.copytree(directory, copy)
    subprocess.run(["make", "-s", "-B", "-C", str(copy), target, f"CC={cc}",
                    "CFLAGS=" + " ".join(STRICT_FLAGS + flags)],
                   check=True, capture_output=True, text=True)
    shutil.move(copy / target, binary)
    return binary


@pytest.mark.parametrize("cc", ["gcc", "clang"])
@pytest.mark.parametrize("name", SPEC_NAMES)
def test_harness_runs_clean_under_address_and_undefined_sanitizers(name, cc, built, tmp_path):
    require_tool(cc)
    _, directory = built(name)
    harness = _make(directory, "harness", cc, SANITIZE, tmp_path / "harness")
    symbols = subprocess.run(["nm", str(harness)], capture_output=True, text=True, check=True).stdout
    assert "__asan_init" in symbols and "__ubsan_handle" in symbols, "not a sanitized build"
    env = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=99",
           "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1:exitcode=98", "PATH": "/usr/bin:/bin"}
    # the scenario only: the limit drives run the same step code ~100 times longer
    run = subprocess.run([str(harness), "--scenario"], capture_output=True, text=True, timeout=300, env=env)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-4000:]
    assert "runtime error" not in run.stderr and "Sanitizer" not in run.stderr, run.stderr[-4000:]
    assert run.stdout.rstrip().splitlines()[-1].endswith(" passed, 0 failed")
    if name not in FUNCTION_SPEC_NAMES:
        return
    # the back-to-back mode exercises the step on states the scenario never reaches
    analysed, _ = built(name)
    lines = "\n".join(_line(*case) for case in random_states(analysed.ir, analysed.tuning, 200, seed=3)) + "\n"
    vectors = subprocess.run([str(harness), "--vectors"], input=lines, capture_output=True,
                             text=True, timeout=300, env=env)
    assert vectors.returncode == 0, vectors.stderr[-4000:]
    assert len(vectors.stdout.splitlines()) == 200


@pytest.mark.parametrize("name", SPEC_NAMES)
def test_harness_is_valgrind_memcheck_clean(name, built):
    require_tool("valgrind")
    _, directory = built(name)
    run = subprocess.run(["valgrind", "--tool=memcheck", "--error-exitcode=1", "--leak-check=full",
                          "--errors-for-leak-kinds=all", "-q", str(directory / "harness"), "--scenario"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-4000:]
    assert run.stderr.strip() == "", run.stderr[-4000:]
    assert run.stdout.rstrip().splitlines()[-1].endswith(" passed, 0 failed")


def _controller_sources(directory: Path, name: str) -> list[Path]:
    """The files a user embeds: the controller and its CasADi kinematics (not
    the plant's CasADi file, nor the harness runtime beside them)."""
    prefix = prefix_of(name)
    return sorted(p for p in directory.glob(f"{prefix}*.c") if not p.stem.endswith("_sim"))


@pytest.mark.parametrize("name", SPEC_NAMES)
def test_no_embedded_object_references_the_heap_with_either_compiler(name, built, tmp_path):
    """test_generated_c checks gcc -O2; clang and -O0 may call other symbols."""
    require_tool("clang")
    _, directory = built(name)
    for cc in ("gcc", "clang"):
        for source in _controller_sources(directory, name):
            obj = tmp_path / f"{cc}-{source.stem}.o"
            subprocess.run([cc, *STRICT_FLAGS, "-O0", "-c", str(source), "-o", str(obj)],
                           check=True, cwd=directory)
            symbols = set(subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True,
                                         check=True).stdout.split())
            heap = {"malloc", "calloc", "realloc", "free", "alloca", "aligned_alloc"} & symbols
            assert not heap, f"{cc}: {obj.name} references {heap}"


_EDGE = re.compile(r'^edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', re.M)
_NODE = re.compile(r'^node: \{ title: "([^"]+)" label: "[^"]*\\n(\d+) bytes \(([a-z,]+)\)"', re.M)


def call_graph(directory: Path, name: str, tmp_path: Path) -> tuple[dict[str, set[str]], dict[str, str]]:
    """Call edges and stack-usage kinds of the embedded C, from gcc's
    ``-fcallgraph-info=su`` (one VCG file per object)."""
    edges: dict[str, set[str]] = {}
    stack: dict[str, str] = {}
    for source in _controller_sources(directory, name):
        obj = tmp_path / (source.stem + ".o")
        subprocess.run(["gcc", *STRICT_FLAGS, "-O2", "-fcallgraph-info=su", "-c", str(source),
                        "-o", str(obj)], check=True, cwd=directory)
        text = obj.with_suffix(".ci").read_text()
        for caller, callee in _EDGE.findall(text):
            edges.setdefault(caller, set()).add(callee)
        for node, _, kind in _NODE.findall(text):
            stack[node] = kind
    return edges, stack


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the directed graph as a list of nodes, or None (iterative
    depth-first search with three colours)."""
    colour: dict[str, int] = {}
    for root in edges:
        if colour.get(root):
            continue
        colour[root] = 1
        path, iterators = [root], [iter(sorted(edges.get(root, ())))]
        while iterators:
            callee = next(iterators[-1], None)
            if callee is None:
                colour[path.pop()] = 2
                iterators.pop()
            elif colour.get(callee) == 1:
                return path[path.index(callee):] + [callee]
            elif not colour.get(callee):
                colour[callee] = 1
                path.append(callee)
                iterators.append(iter(sorted(edges.get(callee, ()))))
    return None


def test_cycle_finder_finds_cycles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"a"}}) == ["a", "a"]


@pytest.mark.parametrize("name", SPEC_NAMES)
def test_call_graph_has_no_cycle_and_no_indirect_call(name, built, tmp_path):
    _, directory = built(name)
    edges, stack = call_graph(directory, name, tmp_path)
    analysed = built(name)[0]
    # the entry point: the function scheme's step, the virtual-arm controller
    step = (prefix_of(analysed.ir.name) + "_step" if name in FUNCTION_SPEC_NAMES
            else prefix_of(analysed.system.name) + "_control")
    assert step in edges, f"{step} missing from the call graph: {sorted(edges)}"
    assert find_cycle(edges) is None, f"recursion: {' -> '.join(find_cycle(edges))}"
    callees = set().union(*edges.values())
    assert not any("indirect" in c for c in callees), "an indirect call could hide recursion"
    # every frame's size is known at compile time (no VLA, no alloca)
    unbounded = {node: kind for node, kind in stack.items() if kind not in ("static", "dynamic,bounded")}
    assert not unbounded, unbounded


_FUZZ_DRIVER = r"""
#include "{P}.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef FMCC_REAL real;
#define M {PU}_M
#define F {PU}_F
#define L {PU}_L

static const double nominal_q[M] = {{ {nominal_q} }};
static const double current_limit[M] = {{ {current_limit} }};
static const double extreme[] = {{ 0.0, -0.0, 1e300, -1e300, DBL_MAX, -DBL_MAX, DBL_MIN, 1e-310,
                                   -1e-310, 1e30, -1e30, 1e6, -1e6, 3.4e38, -3.4e38 }};
#define EXTREMES (sizeof extreme / sizeof extreme[0])

static unsigned long long seed = 88172645463325252ULL;

static unsigned long long next_random(void)
{{
    seed ^= seed << 13;
    seed ^= seed >> 7;
    seed ^= seed << 17;
    return seed;
}}

static double uniform(void)
{{
    return (double)(next_random() >> 11) * (1.0 / 9007199254740992.0);
}}

/* a value real can hold: finite values beyond its range become its largest */
static real to_real(double v)
{{
    double largest = sizeof(real) == sizeof(float) ? FLT_MAX : DBL_MAX;
    if (v > largest) {{
        v = largest;
    }} else if (v < -largest) {{
        v = -largest;
    }}
    return (real)v;
}}

static real pick(double nominal, double spread, double hostility)
{{
    if (uniform() >= hostility) {{
        return to_real(nominal + (uniform() - 0.5) * spread);
    }}
    switch (next_random() % 5) {{
    case 0:
        return (real)NAN;
    case 1:
        return (next_random() & 1) ? (real)INFINITY : -(real)INFINITY;
    case 2:
    case 3:
        return to_real(extreme[next_random() % EXTREMES]);
    default:
        return to_real(nominal + (uniform() - 0.5) * 2e3);
    }}
}}

static long violations;

static void expect(int ok, long seq, long k, const char *what, int index, double value)
{{
    if (!ok) {{
        if (violations < 20) {{
            printf("VIOLATION sequence %ld step %ld: %s[%d] = %.17g\n", seq, k, what, index, value);
        }}
        ++violations;
    }}
}}

static void expect_finite(const real *v, int n, long seq, long k, const char *what)
{{
    int i;
    for (i = 0; i < n; ++i) {{
        expect(isfinite(v[i]), seq, k, what, i, (double)v[i]);
    }}
}}

int main(int argc, char **argv)
{{
    static const double hostility[] = {{ 0.0, 0.001, 0.01, 0.1, 0.5, 1.0 }};
    long sequences = argc > 1 ? atol(argv[1]) : 100, steps = argc > 2 ? atol(argv[2]) : 100;
    long seq, k, total = 0, nonfinite = 0, saturated = 0, flagged = 0;
    int i;
    if (argc > 3) {{
        seed = strtoull(argv[3], NULL, 10) | 1ULL;
    }}
    for (seq = 0; seq < sequences; ++seq) {{
        {P}_state state;
        {P}_input input;
        {P}_output out;
        double h = hostility[seq % (long)(sizeof hostility / sizeof hostility[0])];
        double spread = (seq / 6) % 2 ? 0.2 : 2.0;
        {P}_init(&state, (int)(next_random() % {PU}_ROLES));
        for (k = 0; k < steps; ++k) {{
            int status, bad_input = 0;
            {P}_default_input(&input);
            for (i = 0; i < M; ++i) {{
                input.q_r[i] = pick(nominal_q[i], spread, h);
                bad_input |= !isfinite(input.q_r[i]);
            }}
            for (i = 0; i < F; ++i) {{
                input.ref[i] = pick((double)input.ref[i], spread, h);
                bad_input |= !isfinite(input.ref[i]);
            }}
            if (uniform() < 0.02) {{
                int role = (int)(next_random() % ({PU}_ROLES + 2)) - 1;
                int answer = {P}_set_role(&state, role);
                expect(answer == ((role >= 0 && role < {PU}_ROLES) ? 0 : -1), seq, k, "set_role", role,
                       answer);
            }}
            memset(&out, 0, sizeof out);
            status = {P}_step(&state, &input, &out);
            ++total;
            expect(status == out.status, seq, k, "returned status", 0, status);
            expect_finite(out.current, M, seq, k, "current");
            expect_finite(out.x_F, F, seq, k, "x_F");
            expect_finite(out.dx_F, F, seq, k, "dx_F");
            expect_finite(out.f_F, F, seq, k, "f_F");
            expect_finite(out.value_L, L, seq, k, "value_L");
            expect_finite(out.accel_ref, M, seq, k, "accel_ref");
            expect_finite(out.tau_dis, M, seq, k, "tau_dis");
            expect_finite(state.z_v, M, seq, k, "state z_v");
            expect_finite(state.w_dis, M, seq, k, "state w_dis");
            expect_finite(state.w_reac, M, seq, k, "state w_reac");
            expect_finite(state.latched, F, seq, k, "state latched");
            for (i = 0; i < M; ++i) {{
                /* the step clamps at the limit in its own precision (2.4 A is
                 * 2.4000000954 in float) */
                expect(fabs((double)out.current[i]) <= (double)(real)current_limit[i], seq, k,
                       "|current| > limit", i, (double)out.current[i]);
            }}
            for (i = 0; i < {PU}_N; ++i) {{
                expect(out.displaced_by[i] >= -1 && out.displaced_by[i] < L, seq, k, "displaced_by", i,
                       out.displaced_by[i]);
            }}
            expect(state.role >= 0 && state.role < {PU}_ROLES, seq, k, "role", 0, state.role);
            if (bad_input) {{
                ++nonfinite;
                expect((status & {PU}_NONFINITE_INPUT) != 0, seq, k, "non-finite input not flagged", 0,
                       status);
                for (i = 0; i < M; ++i) {{
                    expect(out.current[i] == 0, seq, k, "current on non-finite input", i,
                           (double)out.current[i]);
                }}
            }}
            saturated += (status & {PU}_SATURATED) != 0;
            flagged += status != 0;
        }}
    }}
    printf("%ld steps, %ld with non-finite input, %ld saturated, %ld with a status bit, %ld violations\n",
           total, nonfinite, saturated, flagged, violations);
    return violations != 0;
}}
"""


def build_fuzz_driver(analysed, directory: Path, tmp_path: Path, cc: str, flags: tuple[str, ...]) -> Path:
    """Write and compile the step fuzzer against the generated controller."""
    from fmcc.codegen.cfloat import c_number
    ir = analysed.ir
    P = prefix_of(ir.name)
    source = tmp_path / "step_fuzz.c"
    source.write_text(_FUZZ_DRIVER.format(
        P=P, PU=P.upper(), nominal_q=", ".join(c_number(v) for v in ir.nominal_q_r),
        current_limit=", ".join(c_number(m.current_limit) for m in ir.motors)))
    binary = tmp_path / f"step_fuzz_{cc}"
    subprocess.run([cc, *STRICT_FLAGS, *flags, f"-I{directory}", "-o", str(binary), str(source),
                    str(directory / f"{P}.c"), str(directory / f"{P}_kinematics.c"), "-lm"],
                   check=True, capture_output=True, text=True)
    return binary


def run_fuzz_driver(binary: Path, sequences: int, steps: int, seed: int = 1) -> str:
    run = subprocess.run([str(binary), str(sequences), str(steps), str(seed)], capture_output=True,
                         text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert " 0 violations" in run.stdout, run.stdout[-3000:]
    return run.stdout


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("name", FUNCTION_SPEC_NAMES)
def test_step_fuzzing_never_gives_nonfinite_or_unbounded_outputs(name, real, built, tmp_path):
    """Random, extreme (1e300, DBL_MAX, denormals) and NaN/Inf measurements and
    references, over sequences of steps so that the state carries what a bad
    step left behind; the step runs under the sanitizers."""
    analysed, directory = built(name)
    binary = build_fuzz_driver(analysed, directory, tmp_path, "gcc",
                               SANITIZE + (f"-DFMCC_REAL={real}",))
    summary = run_fuzz_driver(binary, FUZZ_SEQUENCES, FUZZ_STEPS)
    steps = int(summary.split()[0])
    assert steps == FUZZ_SEQUENCES * FUZZ_STEPS
    nonfinite = int(summary.split(", ")[1].split()[0])
    assert nonfinite > steps // 10, "the fuzzer must reach the non-finite path"


def test_step_fuzzer_catches_a_step_that_lets_nan_through(built, tmp_path):
    """The fuzzer is not vacuous: without the non-finite input check, NaN reaches the outputs."""
    analysed, directory = built("two_robot_1d")
    broken = tmp_path / "broken"
    shutil.copytree(directory, broken)
    # the step's input check is the controller runtime's (copied beside the controller)
    source = broken / "fmcc_modes_controller.h"
    text = source.read_text()
    check = re.compile(r"if \(fmcc_nonfinite_sum\(input->q_r, CTL_M\) \+ fmcc_nonfinite_sum\(input->ref, CTL_F\) != 0\) \{")
    assert len(check.findall(text)) == 1
    source.write_text(check.sub("if (0) {", text))
    binary = build_fuzz_driver(analysed, broken, tmp_path, "gcc", ("-O1",))
    run = subprocess.run([str(binary), "30", "50"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 1 and "VIOLATION" in run.stdout, run.stdout[-2000:]


def _vector_outputs(binary: Path, lines: str, count: int) -> np.ndarray:
    run = subprocess.run([str(binary), "--vectors"], input=lines, capture_output=True, text=True,
                         check=True, timeout=300)
    rows = [np.array(line.split(), dtype=float) for line in run.stdout.splitlines()]
    assert len(rows) == count
    return np.array(rows)


def _in_float(case):
    """A back-to-back state and its inputs rounded to single precision: what
    a float controller holds and reads. Left in double, the rounding of the
    inputs alone moves the float build's outputs by more than its arithmetic
    does: the pseudo-derivative (× its cutoff) and the DOB (× its cutoff)
    amplify it, 0.34 rad/s² in an acceleration of the Panda pair (velocity
    cutoff 1000 rad/s, DOB 300 rad/s, joints at 2.4 rad), against 1.2e-3
    from the same states rounded first."""
    state, q, ref = case
    single = lambda values: np.asarray(values, dtype=np.float32).astype(float)  # noqa: E731
    state = dataclasses.replace(state, z_v=single(state.z_v), w_dis=single(state.w_dis),
                                w_reac=single(state.w_reac), latched=single(state.latched))
    return state, single(q), single(ref)


@pytest.mark.parametrize("name", FUNCTION_SPEC_NAMES)
def test_float_build_agrees_with_double_build_within_its_tolerance(name, built, tmp_path):
    """``-DFMCC_REAL=float``: on the back-to-back states, rounded to single
    precision for both builds, every step that takes the same decisions
    (status, displaced slots, active limits) as the double build agrees with
    it within FLOAT_TOLERANCE (relative, floor 1 in each value's unit); at
    most 2 % decide otherwise (a limit or a fallback pivot test at a rounding
    boundary); and the float closed loop passes its checks."""
    analysed, directory = built(name)
    ir = analysed.ir
    harness = _make(directory, "harness", "gcc", ("-O0", "-DFMCC_REAL=float"), tmp_path / "harness_float")
    count = 500
    lines = "\n".join(_line(*_in_float(case)) for case in random_states(ir, analysed.tuning, count, seed=11)) + "\n"
    double = _vector_outputs(directory / "harness", lines, count)
    single = _vector_outputs(harness, lines, count)
    assert np.all(np.isfinite(single))
    M, F, L = ir.M, len(ir.functions), len(ir.limits)
    # the --vectors line: status, then these fields (fmcc/schemes/function_modes/verify/vectors.py)
    sizes = {"current": M, "x_F": F, "dx_F": F, "f_F": F, "value_L": L, "accel_ref": M,
             "tau_dis": M, "displaced_by": M, "z_v": M, "w_dis": M, "w_reac": M, "latched": F,
             "limit_active": L}
    ends = dict(zip(sizes, np.cumsum(list(sizes.values())) + 1))
    column = {key: slice(ends[key] - size, ends[key]) for key, size in sizes.items()}
    decisions = [slice(0, 1), column["displaced_by"], column["limit_active"]]
    same = np.all([np.all(double[:, c] == single[:, c], axis=1) for c in decisions], axis=0)
    assert same.mean() >= 0.98, f"{(~same).sum()} of {count} steps decide otherwise"
    a, b = double[same], single[same]
    error = np.abs(a - b) / np.maximum(1.0, np.abs(a))
    print(f"{name}: float build differs by at most {error.max():.3g}, 99th percentile "
          f"{np.percentile(error.max(axis=1), 99):.3g}; {(~same).sum()} of {count} decide otherwise")
    assert error.max() <= FLOAT_TOLERANCE, f"float build differs by {error.max():.3g}"
    # and it is a float build: it differs from the double one at float precision
    assert error.max() > 1e-6
    run = subprocess.run([str(harness), "--scenario"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0 and run.stdout.rstrip().endswith(" passed, 0 failed"), run.stdout[-3000:]
