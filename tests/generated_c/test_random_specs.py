"""Every spec that compiles also builds and runs (issue 13): random valid
function-scheme specs, compiled, built with gcc under the project's strict
flags, and their harness run.

The specs are drawn within the documented bounds of the spec format:

* 1 to 4 robots, each a 1-D linear motor or a planar two-link arm (two
  revolute motors, link lengths 0.2-0.5 m, started away from the elbow
  singularity);
* task functions on random integer combinations of the arm coordinates
  (full rank by construction, every kind of DESIGN.md), gains from a
  bandwidth of 5-30 Hz and a damping of 0.7-1.2, position references at the
  nominal posture (the scenario holds it: a far reference would ask for
  more current than the motors have, and a limit could not hold);
* 0 to 2 performance limits of every kind on random targets, bounds around
  the nominal posture;
* 1 or 2 roles over the functions, sample times of 0.1-1 ms, observer
  cutoffs 100-1000 rad/s below the Nyquist frequency.

* M = 1 upwards: a single linear motor is a robot like any other.

A spec may legitimately be refused (exit 1: the rank condition fails
somewhere in the workspace, or no function can make room for a limit); everything it accepts must compile, build
without a warning the way the generated Makefile builds it (``make harness``
with the project's strict flags) at -O0, -O1, -O2 and -O3, with gcc and clang
(-O1 alone missed issue 27's M = 1 warning, which fires at -O2), and run its
harness to its summary line with exit 0. The default tier builds a few
examples, the slow tier more. The count of examples and of refusals is
printed (``-s``).
"""

from __future__ import annotations

import math
import os
import subprocess

import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from fmcc.build import STRICT_FLAGS
from fmcc.codegen.write import write_directory
from fmcc.errors import VerificationError
from fmcc.scheme import compile_files
from fmcc.schemes import load

from conftest import ROOT, require_tool

#: examples per run of the slow tier; FMCC_FUZZ_LONG=K runs K times as many
EXAMPLES = 40 * int(os.environ.get("FMCC_FUZZ_LONG", "1"))
#: examples of the default tier: a handful, each built eight ways
QUICK_EXAMPLES = 3
#: the builds every accepted spec must pass: each compiler at each level
COMPILERS = ("gcc", "clang")
LEVELS = ("-O0", "-O1", "-O2", "-O3")
OUTCOMES = {"ran": 0, "refused": 0}

KINDS = ("position", "velocity", "grasping", "force", "spring_coupling", "rigid_coupling")


def _gains(kind: str, omega: float, zeta: float) -> dict:
    if kind in ("position", "rigid_coupling"):
        return {"K_p": round(omega ** 2, 3), "K_v": round(2 * zeta * omega, 3)}
    if kind == "velocity":
        return {"K_v": round(omega, 3)}
    if kind == "spring_coupling":
        return {"K_p": round(omega ** 2, 3), "K_v": round(2 * zeta * omega, 3), "K_f": 1.0}
    return {"K_f": round(1 + zeta, 3), "K_v": round(2 * zeta * omega, 3)}


@st.composite
def specs(draw) -> dict:
    robots = draw(st.lists(st.sampled_from(["linear", "planar"]), min_size=1, max_size=4))
    motors, arms, coordinates, nominal, at_nominal = [], [], [], {}, []
    for k, robot in enumerate(robots):
        inertia = draw(st.floats(0.05, 2.0))
        if robot == "linear":
            motors.append({"name": f"m{k}", "inertia": round(inertia, 4), "torque_constant": 2.0,
                           "current_limit": 30.0})
            arms.append({"name": f"robot{k}", "coordinates": {f"x{k}": f"m{k}"}})
            coordinates.append(f"x{k}")
            nominal[f"m{k}"] = round(draw(st.floats(-0.2, 0.2)), 3)
            at_nominal.append(nominal[f"m{k}"])
        else:
            l1, l2 = (round(draw(st.floats(0.2, 0.5)), 3) for _ in range(2))
            for j in (1, 2):
                motors.append({"name": f"q{k}_{j}", "inertia": round(inertia * 0.1, 5),
                               "torque_constant": 0.5, "current_limit": 20.0})
            a, b = f"q{k}_1", f"q{k}_2"
            arms.append({"name": f"robot{k}", "coordinates": {
                f"x{k}": f"{l1}*cos({a}) + {l2}*cos({a} + {b})",
                f"y{k}": f"{l1}*sin({a}) + {l2}*sin({a} + {b})"}})
            coordinates += [f"x{k}", f"y{k}"]
            nominal[a] = round(draw(st.floats(-1.0, 1.0)), 3)
            nominal[b] = round(draw(st.floats(0.8, 2.0)), 3)
            q1, q2 = nominal[a], nominal[b]
            at_nominal += [l1 * math.cos(q1) + l2 * math.cos(q1 + q2),
                           l1 * math.sin(q1) + l2 * math.sin(q1 + q2)]
    M = len(coordinates)
    # a unit lower-triangular integer matrix times a permutation: full rank
    order = draw(st.permutations(range(M)))
    functions = []
    for i in range(M):
        terms = {order[i]: 1}
        for j in range(i):
            c = draw(st.sampled_from([0, 0, 1, -1]))
            if c:
                terms[order[j]] = c
        mode = " + ".join(f"({c})*{coordinates[j]}" for j, c in sorted(terms.items()))
        kind = draw(st.sampled_from(KINDS))
        omega = 2 * math.pi * draw(st.floats(5.0, 30.0))
        zeta = draw(st.floats(0.7, 1.2))
        function = {"name": f"f{i}", "kind": kind, "mode": mode, "gains": _gains(kind, omega, zeta)}
        if kind == "position":
            # the scenario holds the posture: a reference far from it would
            # ask for more current than the motors have
            function["reference"] = round(sum(c * at_nominal[j] for j, c in terms.items()), 6)
        functions.append(function)
    roles = [{"name": "r0", "functions": {f["name"]: i + 1 for i, f in enumerate(functions)}}]
    if draw(st.booleans()):
        priorities = draw(st.permutations(range(1, M + 1)))
        roles.append({"name": "r1", "functions": {f["name"]: p for f, p in zip(functions, priorities)}})
    limits = []
    for i in range(draw(st.integers(0, 2))):
        kind = draw(st.sampled_from(["motor_velocity", "virtual_position", "arm_position"]))
        if kind == "arm_position":
            target = draw(st.sampled_from(coordinates))
            lower, upper = -2.0, 2.0
        else:
            target = draw(st.sampled_from([m["name"] for m in motors]))
            centre = nominal[target] if kind == "virtual_position" else 0.0
            lower, upper = round(centre - 0.5, 3), round(centre + 0.5, 3)
        gains = {"K_v": 60.0} if kind == "motor_velocity" else {"K_p": 900.0, "K_v": 60.0}
        limits.append({"name": f"L{i}", "kind": kind, "target": target, "lower": lower,
                       "upper": upper, "priority": i + 1, "gains": gains, "tolerance": 0.05})
    sample_time = draw(st.sampled_from([1e-4, 2e-4, 5e-4, 1e-3]))
    nyquist = math.pi / sample_time
    cutoff = lambda: round(min(draw(st.floats(100.0, 1000.0)), 0.3 * nyquist), 2)  # noqa: E731
    return {
        "fmcc": 1, "name": "random_spec", "sample_time": sample_time,
        "motors": motors, "arms": arms, "functions": functions, "limits": limits, "roles": roles,
        "observers": {"disturbance": {"enabled": draw(st.booleans()), "cutoff": cutoff()},
                      "reaction_force": {"cutoff": cutoff()}, "velocity": {"cutoff": cutoff()}},
        "configuration": {"nominal": nominal},
        "simulation": {"duration": 0.3, "substeps": 4, "initial": nominal},
    }


@pytest.fixture(scope="module", autouse=True)
def _print_outcomes():
    yield
    print(f"\nrandom specs: {sum(OUTCOMES.values())} examples, {OUTCOMES['ran']} compiled, built "
          f"and ran, {OUTCOMES['refused']} refused by check")


def _make(directory, rule: str, cc: str, level: str) -> None:
    """``make RULE`` in a generated directory as its Makefile builds it, with
    CC and the optimisation level given; a warning fails (-Werror)."""
    run = subprocess.run(["make", "-s", "-B", "-C", str(directory), rule, f"CC={cc}",
                          "CFLAGS=" + " ".join(STRICT_FLAGS + (level,))],
                         capture_output=True, text=True)
    assert run.returncode == 0, f"make {rule} CC={cc} {level}:\n" + run.stderr[-3000:]


def _run_harness(directory, spec_text: str) -> None:
    run = subprocess.run([str(directory / "harness"), "--scenario"], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, spec_text + run.stdout[-3000:] + run.stderr[-2000:]
    assert run.stdout.rstrip().splitlines()[-1].endswith(" passed, 0 failed"), run.stdout[-2000:]


def _compiled(path, directory) -> bool:
    """Compile the spec at ``path`` into ``directory``; False when it is
    refused as check would refuse it (exit 1)."""
    loaded = load(path)
    try:
        # compile refuses what check would (exit 1): the rank condition, or
        # a limit no function can make room for
        files = compile_files(loaded.scheme.analyse(loaded))
    except VerificationError:
        return False
    write_directory(files, directory)
    return True


def _builds_everywhere_and_runs(document: dict, work, builds=None) -> None:
    """Compile, then build and run at each (compiler, level) of ``builds``
    (every one when None)."""
    builds = builds or [(cc, level) for cc in COMPILERS for level in LEVELS]
    for cc, _ in builds:
        require_tool(cc)
    path = work / "random_spec.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    directory = work / "out"
    if not _compiled(path, directory):
        OUTCOMES["refused"] += 1
        return
    for cc, level in builds:
        _make(directory, "harness", cc, level)
        _run_harness(directory, path.read_text())
    OUTCOMES["ran"] += 1


# no shrinking: each example is a compile and eight builds (seconds each),
# and the failing spec is printed whole
_SETTINGS = dict(deadline=None, derandomize=True, database=None, phases=(Phase.explicit, Phase.generate),
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@settings(max_examples=QUICK_EXAMPLES, **_SETTINGS)
@given(document=specs())
def test_a_few_accepted_random_specs_build_at_every_level_and_run(document, tmp_path_factory):
    _builds_everywhere_and_runs(document, tmp_path_factory.mktemp("random"))


@pytest.mark.slow
@settings(max_examples=EXAMPLES, **_SETTINGS)
@given(document=specs(), cc=st.sampled_from(COMPILERS), level=st.sampled_from(LEVELS))
def test_every_accepted_random_spec_builds_and_runs_its_harness(document, cc, level, tmp_path_factory):
    """One drawn (compiler, level) per example: the slow tier's budget is
    one build per spec, and over its examples every pair is reached."""
    _builds_everywhere_and_runs(document, tmp_path_factory.mktemp("random"), [(cc, level)])


@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("level", LEVELS)
def test_the_smallest_system_builds_at_every_level(cc, level, tmp_path_factory):
    """One motor, one position function (M = 1: tests/function_modes/specs/
    one_motor.yaml) passes check and compile, so its C must build: issue 27
    found gcc -O2 -Werror refusing it ('y' may be used uninitialized in
    fmcc_lu_solve_factored). Both the harness and the bench's dense variant
    (harness_bench), as the generated Makefile builds them, and the harness
    runs its scenario."""
    require_tool(cc)
    work = tmp_path_factory.mktemp("one_motor")
    directory = work / "out"
    spec = ROOT / "tests" / "function_modes" / "specs" / "one_motor.yaml"
    assert _compiled(spec, directory)
    for rule in ("harness", "harness_bench"):
        _make(directory, rule, cc, level)
    _run_harness(directory, spec.read_text())
