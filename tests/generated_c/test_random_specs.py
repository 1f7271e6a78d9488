"""Every spec that compiles also builds and runs (issues 13 and 27): random
valid function-scheme specs, compiled, built with gcc and clang under the
project's strict flags, and their harness run.

The specs are drawn within the documented bounds of the spec format:

* 1 to 4 robots of every shape a user can write (random_shapes.py): 1-D
  linear motors, planar two-link arms, twin-drive parallel-link arms (arm
  types with parameters, virtual_order, point masses), URDF arms the test
  writes itself (a random serial chain of 1-4 revolute, continuous or
  prismatic joints with random axes, link offsets, inertials, placement,
  tip frame and joint ranges), example-robot-data's double pendulum, and in
  the slow tier its Panda; M = 1 upwards;
* task functions on random integer combinations of the arm coordinates
  (full rank by construction, every kind of DESIGN.md, some as named
  modes), gains as K values or by bandwidth, of 2-30 Hz below a quarter of
  the slowest observer cutoff, force gains over the mode's inertia;
  position references at the nominal posture (the scenario holds it: a far
  reference would ask for more current than the motors have, and a limit
  could not hold);
* 0 to 2 performance limits of every kind on different targets (at most
  M - 1), bounds around the nominal posture, and the URDF's joint ranges;
* 1 or 2 roles over the functions, with or without a switch in the
  scenario; sample times of 0.1-1 ms, observer cutoffs 100-1000 rad/s
  below the Nyquist frequency;
* an environment: gravity (removed from the force estimate), motor
  mismatch and friction, springs and one-sided surfaces, external forces,
  a free body touching a robot's point through a contact.

A spec may legitimately be refused (exit 1: the rank condition fails
somewhere in the workspace, a mode's loop misses its margins, or no
function can make room for a limit); everything it accepts must compile,
build without a warning the way the generated Makefile builds it (``make
harness`` with the project's strict flags) at -O0, -O1, -O2 and -O3, with
gcc and clang (-O1 alone missed issue 27's M = 1 warning, which fires at
-O2), and run its harness scenario to its summary line with exit 0. The
default tier builds a few examples every way (one spec's eight builds side
by side), the slow tier more, one build each. The counts of examples and
of refusals, by shape, are printed (``-s``); FMCC_FUZZ_LONG=K runs K times
the slow tier's examples.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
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
from generated_c import random_shapes

#: examples per run of the slow tier; FMCC_FUZZ_LONG=K runs K times as many
EXAMPLES = 80 * int(os.environ.get("FMCC_FUZZ_LONG", "1"))
#: examples of the default tier with a twin-drive arm: a handful, each built
#: eight ways
QUICK_EXAMPLES = 2
#: the builds every accepted spec must pass: each compiler at each level
COMPILERS = ("gcc", "clang")
LEVELS = ("-O0", "-O1", "-O2", "-O3")
#: robots of the default tier's specs at most (a spec of four takes
#: seconds to analyse, tens when it is refused)
QUICK_ROBOTS = 2
#: examples of the default tier that hold a random URDF chain
QUICK_URDF_EXAMPLES = 2
#: examples of the slow tier with a Panda (seconds a build)
PANDA_EXAMPLES = 1 * int(os.environ.get("FMCC_FUZZ_LONG", "1"))
#: configurations built side by side
BUILD_WORKERS = min(4, os.cpu_count() or 1)
OUTCOMES = {"ran": 0, "refused": 0}
#: the outcomes by shape (robot kind, limits, environment, role switch)
SHAPES: dict = defaultdict(lambda: {"ran": 0, "refused": 0})

KINDS = ("position", "velocity", "grasping", "force", "spring_coupling", "rigid_coupling")
#: the robots of the slow tier and of the quick tier's first test (the
#: Panda's C takes seconds a build: the slow tier only)
ROBOTS = ("linear", "planar", "twin", "urdf", "pendulum")
SLOW_ROBOTS = ROBOTS + ("panda",)


def _gains(draw, kind: str, inertia: float, fastest: float) -> dict:
    """A function's gains: a natural frequency of 2-30 Hz but at most
    ``fastest`` (rad/s), a damping of 0.7-1.2; a force gain K_f of 0.2-1
    over the mode's ``inertia`` (the force loop's gain is K_f times it)."""
    omega = min(2 * math.pi * draw(st.floats(2.0, 30.0)), fastest)
    zeta = draw(st.floats(0.7, 1.2))
    k_f = round(draw(st.floats(0.2, 1.0)) / inertia, 4)
    if kind not in ("grasping", "force") and draw(st.booleans()):
        # by bandwidth (docs/stability.md): the position and velocity kinds'
        # follow from it alone; half the natural frequency's range, as a
        # damping of 1.2 doubles ω_n for a bandwidth
        gains = {"bandwidth_hz": round(omega / (4 * math.pi), 2)}
        if kind != "velocity":
            gains["damping"] = round(zeta, 3)
        if kind == "spring_coupling":
            gains["K_f"] = k_f
        return gains
    if kind in ("position", "rigid_coupling"):
        return {"K_p": round(omega ** 2, 3), "K_v": round(2 * zeta * omega, 3)}
    if kind == "velocity":
        return {"K_v": round(omega, 3)}
    if kind == "spring_coupling":
        return {"K_p": round(omega ** 2, 3), "K_v": round(2 * zeta * omega, 3), "K_f": k_f}
    return {"K_f": k_f, "K_v": round(2 * zeta * omega, 3)}


@dataclass
class Drawn:
    """A drawn spec, the files beside it (URDFs) and its shapes (for the counts)."""
    document: dict
    files: dict
    shapes: frozenset

    def text(self) -> str:
        """The spec and its files, as a failure prints them."""
        return "".join(f"--- {name}\n{text}" for name, text in
                       [("random_spec.yaml", yaml.safe_dump(self.document, sort_keys=False)), *self.files.items()])


@st.composite
def specs(draw, robots=ROBOTS, environment: bool = True, require: str | None = None,
          most: int = 4) -> Drawn:
    """A valid function-mode spec of 1 to ``most`` robots drawn from
    ``robots`` (one of them ``require`` when given), in a drawn environment
    when ``environment``."""
    kinds = draw(st.lists(st.sampled_from(robots), min_size=1, max_size=most))
    if require and require not in kinds:
        kinds[draw(st.integers(0, len(kinds) - 1))] = require
    parts = [draw(random_shapes.ROBOTS[kind](k)) for k, kind in enumerate(kinds)]
    shapes = set(kinds)
    coordinates, at_nominal, nominal, inertias, rows = [], [], {}, {}, {}
    for part in parts:
        coordinates += list(part.coordinates)
        at_nominal += list(part.coordinates.values())
        nominal |= part.nominal
        inertias |= part.inertias
        rows |= part.rows
    M = len(coordinates)
    sample_time = draw(st.sampled_from([1e-4, 2e-4, 5e-4, 1e-3]))
    nyquist = math.pi / sample_time
    cutoffs = [round(min(draw(st.floats(100.0, 1000.0)), 0.3 * nyquist), 2) for _ in range(3)]
    motors = list(inertias)
    aTr = np.array([[rows[c].get(m, 0.0) for m in motors] for c in coordinates])
    # a unit lower-triangular integer matrix times a permutation: full rank
    order = draw(st.permutations(range(M)))
    fTa = np.zeros((M, M))
    for i in range(M):
        fTa[i, order[i]] = 1
        for j in range(i):
            fTa[i, order[j]] = draw(st.sampled_from([0, 0, 1, -1]))
    # each mode's inertia, as the analysis has it: diag(fTr⁻ᵀ J fTr⁻¹)
    fTr_inverse = np.linalg.inv(fTa @ aTr)
    mode_inertias = np.diag(fTr_inverse.T @ np.diag([inertias[m] for m in motors]) @ fTr_inverse)
    functions, modes = [], {}
    for i in range(M):
        terms = {j: int(c) for j, c in enumerate(fTa[i]) if c}
        mode = " + ".join(f"({c})*{coordinates[j]}" for j, c in sorted(terms.items()))
        if draw(st.booleans()):
            # a named mode (fTa's row, as grasp18 writes them)
            modes[f"mode{i}"], mode = mode, f"mode{i}"
        kind = draw(st.sampled_from(KINDS))
        function = {"name": f"f{i}", "kind": kind, "mode": mode,
                    "gains": _gains(draw, kind, float(mode_inertias[i]), min(cutoffs) / 4)}
        if kind == "position":
            # the scenario holds the posture: a reference far from it would
            # ask for more current than the motors have
            function["reference"] = round(sum(c * at_nominal[j] for j, c in terms.items()), 6)
        functions.append(function)
    roles = [{"name": "r0", "functions": {f["name"]: i + 1 for i, f in enumerate(functions)}}]
    if draw(st.booleans()):
        priorities = draw(st.permutations(range(1, M + 1)))
        roles.append({"name": "r1", "functions": {f["name"]: p for f, p in zip(functions, priorities)}})
    limits = [limit for part in parts for limit in part.limits]
    # at most M - 1 of them, on different targets: two limits on one
    # variable, or as many limits as functions, leave no function to displace
    targets = set()
    for i in range(draw(st.integers(0, min(2, M - 1)))):
        kind = draw(st.sampled_from(["motor_velocity", "virtual_position", "arm_position"]))
        if kind == "arm_position":
            target = draw(st.sampled_from(coordinates))
            lower, upper = -2.0, 2.0
        else:
            target = draw(st.sampled_from(motors if kind == "motor_velocity" else sorted(nominal)))
            centre = nominal[target] if kind == "virtual_position" else 0.0
            lower, upper = round(centre - 0.5, 3), round(centre + 0.5, 3)
        if target in targets:
            continue
        targets.add(target)
        gains = {"K_v": 60.0} if kind == "motor_velocity" else {"K_p": 900.0, "K_v": 60.0}
        limits.append({"name": f"L{i}", "kind": kind, "target": target, "lower": lower,
                       "upper": upper, "gains": gains, "tolerance": 0.05})
    if limits:
        shapes.add("limits")
    for priority, limit in enumerate(limits, start=1):
        limit["priority"] = priority
    simulation = {"duration": 0.3, "substeps": 4, "initial": nominal}
    observers = {"disturbance": {"enabled": draw(st.booleans()), "cutoff": cutoffs[0]},
                 "reaction_force": {"cutoff": cutoffs[1]}, "velocity": {"cutoff": cutoffs[2]}}
    if environment:
        plant, gravity, drawn = draw(random_shapes.environments(parts))
        if plant:
            simulation["plant"] = plant
        if gravity:
            observers["reaction_force"]["gravity"] = gravity
        if set(drawn) - {"mismatch"}:
            # forces from outside: without the DOB a limit's hold controller
            # cannot keep them within its tolerance (F/(m K_v) beyond)
            observers["disturbance"]["enabled"] = True
        shapes |= {"environment"} if drawn else set()
    # a switch only where nothing pushes: a switch re-latches the couplings
    # where they are, and a mode an outside force has moved jumps back (the
    # harness' bumpless check, which then fails)
    if len(roles) == 2 and not set(simulation.get("plant", {})) - {"motor_defaults"} and draw(st.booleans()):
        simulation["roles"] = [{"at": 0.0, "role": "r0"},
                               {"at": round(draw(st.floats(0.05, 0.25)), 3), "role": "r1"}]
        shapes.add("role_switch")
    document = {"fmcc": 1, "name": "random_spec", "sample_time": sample_time}
    for key, values in (("motors", [m for p in parts for m in p.motors]),
                        ("arm_types", [t for p in parts for t in p.arm_types]), ("modes", modes)):
        if values:
            document[key] = values
    document |= {"arms": [a for p in parts for a in p.arms], "functions": functions, "limits": limits,
                 "roles": roles, "observers": observers, "configuration": {"nominal": nominal},
                 "simulation": simulation}
    return Drawn(document, {name: text for p in parts for name, text in p.files.items()}, frozenset(shapes))


@pytest.fixture(scope="module", autouse=True)
def _print_outcomes():
    yield
    print(f"\nrandom specs: {sum(OUTCOMES.values())} examples, {OUTCOMES['ran']} compiled, built "
          f"and ran, {OUTCOMES['refused']} refused by check")
    for shape in sorted(SHAPES):
        print(f"  {shape:15} " + ", ".join(f"{SHAPES[shape][o]} {o}" for o in ("ran", "refused")))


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


def _build_and_run(directory, cc: str, level: str, spec_text: str) -> None:
    """One configuration in a copy of the generated ``directory`` of its
    own, so that configurations build side by side."""
    copy = directory.parent / f"{directory.name}{cc}{level}"
    shutil.copytree(directory, copy)
    _make(copy, "harness", cc, level)
    _run_harness(copy, spec_text)


def _builds_everywhere_and_runs(drawn: Drawn, work, builds=None) -> None:
    """Compile once, then build and run at each (compiler, level) of
    ``builds`` (every one when None), BUILD_WORKERS at a time."""
    builds = builds or [(cc, level) for cc in COMPILERS for level in LEVELS]
    for cc, _ in builds:
        require_tool(cc)
    for name, text in drawn.files.items():
        (work / name).write_text(text)
    path = work / "random_spec.yaml"
    path.write_text(yaml.safe_dump(drawn.document, sort_keys=False))
    directory = work / "out"
    outcome = "ran" if _compiled(path, directory) else "refused"
    if outcome == "ran":
        with ThreadPoolExecutor(BUILD_WORKERS) as pool:
            for run in [pool.submit(_build_and_run, directory, cc, level, drawn.text()) for cc, level in builds]:
                run.result()
    OUTCOMES[outcome] += 1
    for shape in drawn.shapes:
        SHAPES[shape][outcome] += 1


# no shrinking: each example is a compile and eight builds (seconds each),
# and the failing spec is printed whole
_SETTINGS = dict(deadline=None, derandomize=True, database=None, phases=(Phase.explicit, Phase.generate),
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@settings(max_examples=QUICK_EXAMPLES, **_SETTINGS)
@given(drawn=specs(require="twin", most=QUICK_ROBOTS))
def test_a_few_accepted_random_specs_build_at_every_level_and_run(drawn, tmp_path_factory):
    """Random specs with a twin-drive arm (random_shapes.twin) among their
    robots: grasp18's joints, which the default tier's other specs lack."""
    _builds_everywhere_and_runs(drawn, tmp_path_factory.mktemp("random"))


@settings(max_examples=QUICK_URDF_EXAMPLES, **_SETTINGS)
@given(drawn=specs(require="urdf", most=QUICK_ROBOTS))
def test_a_few_accepted_random_urdf_chains_build_at_every_level_and_run(drawn, tmp_path_factory):
    """Random URDF geometry (random_shapes.urdf_chain), the shape most
    likely to reach code the example specs do not."""
    _builds_everywhere_and_runs(drawn, tmp_path_factory.mktemp("random_urdf"))


@pytest.mark.slow
@settings(max_examples=EXAMPLES, **_SETTINGS)
@given(drawn=specs(), cc=st.sampled_from(COMPILERS), level=st.sampled_from(LEVELS))
def test_every_accepted_random_spec_builds_and_runs_its_harness(drawn, cc, level, tmp_path_factory):
    """One drawn (compiler, level) per example: the slow tier's budget is
    one build per spec, and over its examples every pair is reached."""
    _builds_everywhere_and_runs(drawn, tmp_path_factory.mktemp("random"), [(cc, level)])


@pytest.mark.slow
@settings(max_examples=PANDA_EXAMPLES, **_SETTINGS)
@given(drawn=specs(require="panda"), cc=st.sampled_from(COMPILERS),
       level=st.sampled_from(LEVELS))
def test_a_random_spec_with_a_panda_builds_and_runs_its_harness(drawn, cc, level, tmp_path_factory):
    """example-robot-data's Panda among random robots: apart, since its
    kinematics alone take seconds to compile."""
    _builds_everywhere_and_runs(drawn, tmp_path_factory.mktemp("random_panda"), [(cc, level)])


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


def test_a_spring_on_a_urdf_arms_tip_compiles_as_check_accepts_it(tmp_path_factory):
    """tests/robots/specs/urdf_spring_on_tip.yaml: check accepts it (exit
    0), so compile must write it and its harness run (before issue 28, the
    MuJoCo model's writer raised a SpecError in compile, exit 2 without a
    location: the model is now left out, and --plant mujoco alone refuses)."""
    spec = ROOT / "tests" / "robots" / "specs" / "urdf_spring_on_tip.yaml"
    directory = tmp_path_factory.mktemp("spring_on_tip") / "out"
    assert _compiled(spec, directory)
    _make(directory, "harness", "gcc", "-O2")
    _run_harness(directory, spec.read_text())


def test_a_mode_the_environment_does_not_touch_is_analysed_in_free_space_only(tmp_path_factory):
    """tests/function_modes/specs/contact_rounding.yaml: its force mode
    x + y moves along the wall on x while x is held, so the wall's
    stiffness on it is 0; check must accept it as it accepts the mode
    without the wall (found by the random specs: about one in ten of those
    with a spring or contact and a force-fed mode was refused so, "unstable
    in contact (|z| = 1)", on a stiffness of rounding, 2.9e-13:
    analysis/stability.py, STIFFNESS_ROUNDING)."""
    spec = ROOT / "tests" / "function_modes" / "specs" / "contact_rounding.yaml"
    if not _compiled(spec, tmp_path_factory.mktemp("contact_rounding") / "out"):
        raise VerificationError("refused")
