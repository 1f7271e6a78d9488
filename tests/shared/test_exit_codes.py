"""Exit codes and messages at the edges (issue 27; docs/hardening.md, "Exit
codes at the edges"): a run with bad steps fails, numbers that break the
analysis are refused at the number, Ctrl-C is one line and exit 130, no
library warning precedes fmcc's line, a long expression or argument is not
echoed back, a far inertial origin is refused at check.

The command line runs in-process (conftest.run_in_process) except where the
process itself is the subject (Ctrl-C, warnings at import)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from conftest import ROOT, run_in_process  # noqa: E402

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
LOCATED = re.compile(r"^(?P<file>.+?):(?P<line>\d+):(?P<col>\d+): (?P<path>.+?): \S.*$")


def one_located_line(stderr: str) -> re.Match:
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    match = LOCATED.match(lines[0])
    assert match, lines[0]
    return match


# -- 1. a run with bad steps fails ------------------------------------------

#: robots A and B started 2e308 m apart: the plant's first step overflows and
#: every later one is NaN, the controller flags its input non-finite; the
#: check's window (from 0.4 s) is after the run's end, so it passes
BLOWN_UP = ["--set", "simulation.initial.A=1e308", "--set", "simulation.initial.B=-1e308",
            "--set", "simulation.duration=0.3"]


@pytest.mark.parametrize("engine", ["c", "reference"])
def test_a_run_with_bad_steps_is_exit_1_with_the_harness_line(engine):
    """Before: exit 0 with every step after the first bad (bad_steps in the
    JSON only), as a URDF link of mass 1e300 gave in the review."""
    done = run_in_process("simulate", TWO_ROBOT, "--engine", engine, *BLOWN_UP)
    assert done.returncode == 1, done
    assert done.stdout.splitlines()[0] == "FAIL outputs finite and solvable: 2999 of 3000 steps bad"
    # the check itself passes (its window, from 0.4 s, is past the run's end)
    assert "PASS force of grasp tracks its reference: worst error 0," in done.stdout
    as_json = run_in_process("simulate", TWO_ROBOT, "--engine", engine, "--json", *BLOWN_UP)
    assert as_json.returncode == 1 and '"bad_steps": 2999' in as_json.stdout


# -- 5. a long expression, a long argument ---------------------------------

def test_an_expression_past_the_limit_says_the_limit_and_is_not_echoed():
    long = "x_A+" * 25_000 + "x_A"                      # 100 kB
    done = run_in_process("check", TWO_ROBOT, "--set", f"functions[0].mode={long}")
    assert done.returncode == 2
    match = one_located_line(done.stderr)
    assert match["file"].startswith("--set functions[0].mode=x_A+x_A") and match["file"].endswith("…")
    assert match["path"] == "functions[0].mode"
    assert "an expression may have at most 2000 characters; this one has 100003" in done.stderr
    assert len(done.stderr) < 300, len(done.stderr)


def test_a_long_expression_in_the_file_is_refused_with_the_limit(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text(TWO_ROBOT.read_text().replace("mode: x_A - x_B ", "mode: " + "x_A+" * 600 + "x_A "))
    done = run_in_process("check", spec)
    assert done.returncode == 2
    match = one_located_line(done.stderr)
    assert (match["file"], match["path"]) == (str(spec), "functions[0].mode")
    assert "at most 2000 characters; this one has 2403" in done.stderr, done.stderr


@pytest.mark.parametrize("argument", [
    # a parse error deep in an expression under the limit: the part around it
    "functions[0].mode=" + "x_A+" * 300 + "$" + "+x_B" * 100,
    "functions[0].mode=" + "x_A+" * 300 + "nope" * 100,
    # an argument without '=', a malformed path, an unknown long key
    "functions[0]." + "m" * 100_000,
    "functions[0" + "]" * 100_000 + "=1",
    "functions[0]." + "k" * 100_000 + "=1",
    # a value that is no number where one is expected
    "motors[0].inertia=" + "a" * 100_000,
])
def test_no_message_echoes_more_than_60_characters_of_the_input(argument):
    done = run_in_process("check", TWO_ROBOT, "--set", argument)
    assert done.returncode == 2
    one_located_line(done.stderr)
    # the message quotes at most ~60 characters of the argument, in each place it does
    longest = max(len(run) for run in re.findall(r"(?:x_A\+|\+x_B|nope|m|k|a|\]){4,}", done.stderr))
    assert longest <= 60, done.stderr
    assert len(done.stderr) < 700, done.stderr


# -- 2. numbers that break the analysis ------------------------------------

#: the numeric fields of two_robot_1d's motors, observers, gains and plant
NUMERIC_FIELDS = [
    *(f"motors[{i}].{name}" for i in (0, 1) for name in ("inertia", "torque_constant", "current_limit")),
    *(f"observers.{name}.cutoff" for name in ("disturbance", "reaction_force", "velocity")),
    "functions[0].gains.K_f", "functions[0].gains.K_v", "functions[0].reference",
    "functions[1].gains.K_p", "functions[1].gains.K_v", "functions[1].reference",
    "limits[0].gains.K_p", "limits[0].gains.K_v", "limits[0].lower", "limits[0].upper",
    *(f"simulation.plant.motors.{m}.{name}" for m in "AB" for name in ("inertia", "viscous", "coulomb")),
    "simulation.plant.springs[0].stiffness", "simulation.plant.springs[0].damping",
    "simulation.plant.springs[0].rest", "simulation.plant.motor_defaults.inertia_factor",
    "simulation.plant.link_mass_factor", "simulation.plant.gravity",
    "simulation.initial.A", "simulation.initial.B",
]
EXTREMES = ["1e-300", "1e300", "5e-324"]
ANALYSIS_EXAMPLES = 10


def check_extreme(field: str, value: str) -> None:
    """``check`` with one field set to an extreme: exit 0 or 1, or 2 with
    one line located at that ``--set`` value; never an exception."""
    done = run_in_process("check", TWO_ROBOT, "--set", f"{field}={value}")
    assert done.returncode in (0, 1, 2), done
    assert "Traceback" not in done.stderr and "Warning" not in done.stderr, done.stderr
    if done.returncode == 2:
        match = one_located_line(done.stderr)
        assert match["file"] == f"--set {field}={value}", done.stderr
        assert match["path"] == field, done.stderr


@pytest.mark.parametrize("field, value, words", [
    ("simulation.plant.motors.A.inertia", "1e-300", "the plant's zero-order hold overflows"),
    # the per-mode model has the contact's damping since issue 29: it meets it first
    ("simulation.plant.springs[0].damping", "1e300", "the per-mode stability analysis"),
    # (a torque constant of 1e300 was here: its hold, h·B ≈ 1e296, is finite,
    # and the analysis' own matrix exponential computes it since 2026-12-25,
    # where SciPy's scaling by ‖A‖₁ overflowed)
    ("motors[1].inertia", "1e-300", "overflows a double"),
    ("motors[1].inertia", "5e-324", "at least 2.23e-308 (the smallest normal double)"),
])
def test_numbers_that_broke_the_analysis_are_refused_at_the_value(field, value, words):
    """Before: a LinAlgError traceback from the closed loop's eigvals (the
    first three), a RuntimeWarning and exit 0 (the denormal)."""
    done = run_in_process("check", TWO_ROBOT, "--set", f"{field}={value}")
    assert done.returncode == 2, done
    match = one_located_line(done.stderr)
    assert (match["file"], match["path"]) == (f"--set {field}={value}", field)
    assert words in done.stderr


@settings(max_examples=ANALYSIS_EXAMPLES, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(NUMERIC_FIELDS), st.sampled_from(EXTREMES))
def test_extreme_numbers_end_cleanly(field, value):
    check_extreme(field, value)


@pytest.mark.slow
@pytest.mark.parametrize("value", EXTREMES)
@pytest.mark.parametrize("field", NUMERIC_FIELDS)
def test_every_extreme_number_ends_cleanly(field, value):
    check_extreme(field, value)


# -- 3. Ctrl-C at any moment ------------------------------------------------

#: the installed command (pyproject.toml's [project.scripts], in the
#: environment that runs the tests)
COMMAND = Path(sys.executable).with_name("fmcc")
SIGINT_DELAYS = (0.05, 0.2, 0.5, 1.0)


def interrupted_run(argv: list[str], delay: float, env: dict) -> subprocess.CompletedProcess:
    """``argv`` started, SIGINT sent ``delay`` seconds later (while it
    imports, loads or analyses), run to its end. An interrupt that lands
    while CPython itself starts (``site`` and the .pth files, ~40 ms, most
    of it an editable install's finder) or finds the package for the
    console script's ``from fmcc.__main__ import main``, before any line of
    fmcc runs, is CPython's traceback; one that lands before CPython has put
    its own handler in (the interpreter's first milliseconds, longer on a
    loaded machine: CI's run of 2026-12-25 met one at 0.05 s) ends the
    process by the signal with nothing written. Those cases are sent again
    a little later (docs/hardening.md, "Exit codes at the edges"); one that
    keeps happening is asserted on."""
    for attempt in range(5):
        # SIGINT as a terminal's: a runner started in the background ignores
        # it, the child would inherit that, and Python would then not turn it
        # into KeyboardInterrupt at all
        process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                   env=env, cwd=ROOT,
                                   preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        time.sleep(delay + 0.02 * attempt)
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=300)
        silent_death = process.returncode == -signal.SIGINT and not out and not err
        if not (before_fmcc_runs(err) or silent_death):
            break
    return subprocess.CompletedProcess(argv, process.returncode, out, err)


def before_fmcc_runs(stderr: str) -> bool:
    """Whether a KeyboardInterrupt traceback is from before fmcc's first line."""
    if "<frozen runpy>" in stderr and "fmcc/__main__.py" not in stderr:
        return True         # python -m fmcc: runpy finding the package
    # the console script's import of fmcc.__main__, or CPython's import
    # system loading that file (its frozen frames only: no line of fmcc ran)
    return "<frozen site>" in stderr or bool(re.search(
        r'in <module>\n\s+from fmcc.__main__ import main\n(\s+\^+\n)?'
        r'(\s+File "<frozen importlib[._a-z]*>", line \d+, in \w+\n)*KeyboardInterrupt\n$', stderr))


@pytest.mark.parametrize("delay", SIGINT_DELAYS)
@pytest.mark.parametrize("command, spec", [("simulate", "two_robot_1d"), ("check", "grasp18")])
def test_ctrl_c_at_any_moment_is_one_line_and_exit_130(tmp_path, command, spec, delay):
    """Before: a KeyboardInterrupt traceback while the modules imported
    (the first second) and anywhere in main but fmcc verify's campaign."""
    if not COMMAND.exists():
        pytest.skip(f"the fmcc command is not installed beside {sys.executable}")
    # a cold cache: simulate compiles and builds, busy the whole time
    env = {**os.environ, "FMCC_CACHE_DIR": str(tmp_path / "cache")}
    done = interrupted_run([str(COMMAND), command, f"specs/{spec}.yaml"], delay, env)
    assert "Traceback" not in done.stderr, done.stderr
    if done.returncode in (0, 1):
        return              # it finished before the signal
    assert done.returncode == 130, done
    assert done.stderr == f"fmcc {command}: interrupted\n", done.stderr


def test_ctrl_c_under_python_m_fmcc_is_the_same(tmp_path):
    env = {**os.environ, "FMCC_CACHE_DIR": str(tmp_path / "cache")}
    for delay in (0.2, 1.0):
        done = interrupted_run([sys.executable, "-m", "fmcc", "check", "specs/grasp18.yaml"], delay, env)
        # or, rarely, death by SIGINT after the line (a shell shows 130 for it
        # too): CPython re-raises the signal at exit when it saw the interrupt
        # escape some code it ran (docs/hardening.md)
        assert done.returncode in (130, -signal.SIGINT), done
        assert done.stderr == "fmcc check: interrupted\n", done


#: a command that presses Ctrl-C (SIGINT to itself) inside code that loses
#: the interrupt, as libraries were seen to under load; then {after}
LOSING_COMMAND = """
import os, signal, sys
import fmcc.__main__ as entry
import fmcc.cli

def lost(args):
    try:
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(10_000_000):       # the handler runs within a few bytecodes
            pass
    except KeyboardInterrupt:
        pass
    {after}
    return 0

fmcc.cli.COMMANDS["check"] = lost
sys.argv = ["fmcc", "check", "spec.yaml"]
sys.exit(entry.main())
"""


@pytest.mark.parametrize("after", [
    # a pybind11 module's init turns it into ImportError, and a library's
    # `try: import … except ImportError` drops it; the command imports on
    "import xml.dom.minidom; print('ran on')",
    # the same, and the command runs to its end without another import
    "print('verdict')",
    # CasADi's DM.__array__: "SystemError: … returned a result with an
    # exception set", raised where the interrupt landed
    "raise SystemError('returned a result with an exception set')",
])
def test_an_interrupt_a_library_loses_is_still_one_line_and_130(after):
    """Before: the command ran to its end (exit 0 or 1, its verdicts), or a
    SystemError or "ImportError: initialization failed" traceback; seen in
    4 of 60 interrupts of check and simulate under load."""
    script = LOSING_COMMAND.format(after=after)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode in (130, -signal.SIGINT), done
    assert done.stderr == "fmcc check: interrupted\n", done.stderr
    assert "ran on" not in done.stdout      # the next import raised it again


def test_ctrl_c_ignored_by_the_parent_stays_ignored():
    """A command started with SIGINT ignored (``fmcc … &`` from a script)
    is not stopped by it: fmcc/__main__.py takes SIGINT only where it is
    Python's default."""
    script = ("import os, signal, sys, time\n"
              "import fmcc.__main__\n"
              "os.kill(os.getpid(), signal.SIGINT)\n"
              "time.sleep(0.2)\n"
              "print('still running')\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=120,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert (done.returncode, done.stdout) == (0, "still running\n"), done


def test_ctrl_c_inside_main_is_130_in_process(monkeypatch):
    """``fmcc.cli.main`` itself (the tests' and an embedding program's way
    in): an interrupt in any command is its line and 130."""
    import fmcc.cli

    def interrupt(args):
        raise KeyboardInterrupt
    for command in ("check", "compile", "simulate", "bench", "report"):
        monkeypatch.setitem(fmcc.cli.COMMANDS, command, interrupt)
        extra = ["-o", "x"] if command in ("compile", "report") else []
        done = run_in_process(command, TWO_ROBOT, *extra)
        assert (done.returncode, done.stderr) == (130, f"fmcc {command}: interrupted\n")


# -- 4. no library warning before fmcc's line --------------------------------

def python_w_default(*args) -> subprocess.CompletedProcess:
    """``python -W default -m fmcc ARGS``: every warning shown, as a user's
    PYTHONWARNINGS or a debug build would."""
    return subprocess.run([sys.executable, "-W", "default", "-m", "fmcc", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)


def test_an_error_case_prints_one_line_and_no_warning():
    """Before: exit 0 after NumPy's "RuntimeWarning: overflow encountered in
    divide" from the reference step (a torque constant of 5e-324)."""
    done = python_w_default("check", TWO_ROBOT, "--set", "motors[0].torque_constant=5e-324")
    assert done.returncode == 2
    one_located_line(done.stderr)


def test_a_blown_up_run_prints_no_warning():
    """Before: "RuntimeWarning: invalid value encountered in multiply" from
    the closed loop's rest point, and exit 0."""
    done = python_w_default("simulate", TWO_ROBOT, "--engine", "reference", *BLOWN_UP)
    assert done.returncode == 1
    assert done.stderr == "", done.stderr


def test_a_normal_run_prints_no_warning():
    done = python_w_default("check", TWO_ROBOT)
    assert done.returncode == 0
    assert "Warning" not in done.stderr, done.stderr


# -- 6. a far inertial origin ----------------------------------------------

ONE_LINK_URDF = """<?xml version="1.0"?>
<robot name="one_link">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <mass value="0.5"/>
      <origin xyz="{origin} 0 0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/>
    </inertial>
  </link>
  <link name="hand"/>
  <joint name="j" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <joint name="fixed_hand" type="fixed">
    <parent link="arm"/>
    <child link="hand"/>
    <origin xyz="0.3 0 0"/>
  </joint>
</robot>
"""
ONE_LINK_SPEC = """fmcc: 1
name: one_link
sample_time: 1.0e-3
arm_types:
  - name: single
    urdf: {file: one_link.urdf, base: base, tip: hand, motor: {inertia: 0.05, torque_constant: 1.0},
           limits: {position: false}}
    coordinates: {angle: j}
arms:
  - {name: A, type: single}
functions:
  - {name: turn, kind: position, mode: angle_A, gains: {K_p: 400.0, K_v: 40.0}}
roles:
  - {name: hold, functions: {turn: 1}}
observers:
  disturbance: {enabled: true, cutoff: 300.0}
  reaction_force: {cutoff: 100.0}
  velocity: {cutoff: 1000.0}
configuration:
  nominal: {j_A: 0.0}
simulation:
  duration: 0.5
  initial: {j_A: 0.0}
  references:
    turn: 0.2*min(t/0.2, 1)
  checks:
    - {kind: position, function: turn, start: 0.4, tolerance: 0.01}
"""


def one_link(tmp_path: Path, origin: str) -> Path:
    (tmp_path / "one_link.urdf").write_text(ONE_LINK_URDF.format(origin=origin))
    spec = tmp_path / "spec.yaml"
    spec.write_text(ONE_LINK_SPEC)
    return spec


@pytest.mark.parametrize("origin", ["1e6", "1e308"])
def test_a_far_inertial_origin_is_refused_at_check_at_the_urdf_element(tmp_path, origin):
    """Before: check passed; a 1e6 m origin failed simulate and compile with
    an unlocated line, a 1e308 m one gave a self-contradicting singular-set
    message."""
    spec = one_link(tmp_path, origin)
    for command in (["check"], ["compile", "-o", tmp_path / "out"]):
        done = run_in_process(*command, spec)
        assert done.returncode == 2, done
        match = one_located_line(done.stderr)
        assert (match["file"].endswith("one_link.urdf"), match["line"]) == (True, "7"), done.stderr
        assert f"centre of mass {float(origin):.3g} m from its frame" in done.stderr
        assert "farther than 1000 m" in done.stderr
    assert not (tmp_path / "out").exists()


def test_a_near_inertial_origin_is_read(tmp_path):
    assert run_in_process("check", one_link(tmp_path, "0.1")).returncode == 0


def test_an_error_raised_after_ctrl_c_is_the_interrupt(monkeypatch):
    """pydantic-core's pattern check turned an interrupt landing in it into
    "string should match pattern '<unprintable str object>'", and the
    command printed those located lines before its "interrupted": after a
    press, an error is the interrupt's (seen once in 24 runs under load)."""
    import fmcc
    import fmcc.cli
    from fmcc.errors import SpecError

    def lost(args):
        monkeypatch.setattr(fmcc, "PRESSED", [True])
        raise SpecError(("motors", 0, "name"), "string should match pattern '<unprintable str object>'")
    monkeypatch.setitem(fmcc.cli.COMMANDS, "check", lost)
    done = run_in_process("check", TWO_ROBOT)
    assert (done.returncode, done.stderr) == (130, "fmcc check: interrupted\n")
