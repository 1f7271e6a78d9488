"""A corpus of invalid specs: each file in tests/function_modes/invalid/ is specs/two_robot_1d.yaml
with exactly one mistake. ``fmcc check`` and ``fmcc compile`` must both reject
it with exit code 2 and one located line on stderr,
``FILE:LINE:COL: PATH: message``, pointing at the line of the mistake, with no
traceback and (for compile) no output directory left behind. The files of
``SEVERAL`` hold several independent mistakes, and each gets its own line.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import run_in_process

HERE = Path(__file__).resolve().parent
INVALID = HERE / "invalid"
BASE = HERE.parents[1] / "specs" / "two_robot_1d.yaml"

ERROR_LINE = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+):(?P<col>\d+): (?P<path>\S+): (?P<msg>.+)$")


def one_located_line(result) -> re.Match:
    """A run refused with exit 2 and one located line, no traceback: the line's parts."""
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    found = ERROR_LINE.match(lines[0])
    assert found, lines[0]
    return found

# (file in tests/function_modes/invalid/, line of the mistake, a word the message must contain)
CASES = [
    # YAML itself
    ("yaml_syntax_error.yaml", 17, "YAML syntax error"),
    ("yaml_tab_indent.yaml", 17, "YAML syntax error"),
    ("yaml_bad_indent.yaml", 23, "YAML syntax error"),
    ("duplicate_yaml_key.yaml", 32, "duplicate key"),
    ("python_tag_object_apply.yaml", 8, "not allowed"),
    ("alias_bomb.yaml", 15, "aliases"),
    ("alias_bomb_small.yaml", 8, "nodes after alias expansion"),
    ("recursive_alias.yaml", 9, "cycle"),
    ("unquoted_expression_in_flow_mapping.yaml", 66, "quote the expression"),
    # shapes, types and ranges (pydantic)
    ("spec_version_2.yaml", 6, "unsupported spec version"),
    ("unknown_key_top_level.yaml", 10, "unknown key 'author'"),
    ("unknown_key_motor.yaml", 12, "unknown key 'gear_ratio'"),
    ("unknown_key_gains.yaml", 25, "unknown key 'K_i'"),
    ("misspelt_required_key.yaml", 9, "did you mean 'sample_time'"),
    ("wrong_type_inertia.yaml", 12, "valid number"),
    ("wrong_type_inertia_list.yaml", 13, "valid number"),
    ("quoted_number.yaml", 12, "not a string"),
    ("bool_inertia.yaml", 12, "not a boolean"),
    ("spec_version_true.yaml", 6, "not a boolean"),
    ("nan_sample_time.yaml", 9, "finite"),
    ("missing_torque_constant.yaml", 13, "missing required field 'torque_constant'"),
    ("missing_observers.yaml", 6, "missing required field 'observers'"),
    ("negative_inertia.yaml", 12, "greater than 0"),
    ("invalid_name.yaml", 7, "pattern"),
    ("unknown_function_kind.yaml", 28, "unknown kind 'impedance'"),
    ("zero_priority_in_role.yaml", 45, "greater than or equal to 1"),
    ("sample_time_too_small.yaml", 10, "greater than or equal to 0.000001"),
    # expressions
    ("undeclared_name_in_mode.yaml", 29, "unknown name 'x_C'"),
    ("python_code_in_mode.yaml", 29, "unexpected character"),
    ("attribute_access_in_mode.yaml", 29, "unexpected character '.'"),
    ("lambda_in_mode.yaml", 29, "unexpected character ':'"),
    ("unknown_function_in_expression.yaml", 29, "'foo' is not an allowed function"),
    ("nonlinear_mode.yaml", 29, "linear combination"),
    ("nonlinear_mode_sin.yaml", 29, "linear combination"),
    ("constant_term_in_mode.yaml", 29, "constant term"),
    ("zero_mode.yaml", 29, "is zero"),
    ("overflowing_constant_in_mode.yaml", 25, "1e308*10 overflows a double"),
    ("overflowing_constant_squared.yaml", 19, "1e+300^2 overflows a double"),
    ("python_power_in_mode.yaml", 30, "the power is '^'"),
    # cross-references (resolve)
    ("duplicate_function_name.yaml", 27, "duplicate function name 'grasp'"),
    ("duplicate_motor_name.yaml", 13, "duplicate motor name 'A'"),
    # two springs of one name: one column of the CSV, one tendon of MuJoCo's model
    ("duplicate_spring_name.yaml", 68, "duplicate spring name 'load'"),
    ("duplicate_priority_in_role.yaml", 45, "priority"),
    ("role_unknown_function.yaml", 45, "unknown function 'carry'"),
    ("limit_unknown_coordinate.yaml", 36, "unknown arm coordinate 'x_C'"),
    ("limit_lower_not_below_upper.yaml", 38, "must exceed lower bound"),
    ("position_limit_without_kp.yaml", 40, "needs gains K_p"),
    ("simulation_unknown_function_reference.yaml", 66, "unknown function 'mvoe' (did you mean 'move'?)"),
    ("case_colliding_function_names.yaml", 28, "differs from 'grasp' only in case"),
    ("constant_named_pi.yaml", 10, "built-in constant pi"),
    ("mode_named_t.yaml", 10, "'t' is the time"),
    ("overflowing_limit_bounds.yaml", 38, "beyond ±1e+100"),
    ("duration_too_many_samples.yaml", 57, "the generated harness counts at most"),
    # the kinematics at the nominal configuration, at the arm coordinate
    ("kinematics_nan_at_nominal.yaml", 18, "not finite at the nominal configuration"),
    ("kinematics_infinite_derivative_at_nominal.yaml", 18, "dx_A/dA (aTv) is inf"),
    # the rank condition (eq. 9); reported at the role's entry for the function
    ("dependent_modes.yaml", 45, "depends on higher-priority"),
    ("too_few_functions_in_role.yaml", 45, "rank condition"),
    # fTr singular at the nominal configuration whatever the functions: said there
    ("nominal_on_singular_set.yaml", 54, "configuration.nominal (A = 0, B = 0.1) lies on the singular "
     "set of fTr: the factor (10*B - 1)**2 of det(aTv) over x_B is 0 there"),
]

# Several independent mistakes in one file: every one on its own located
# line, in file order, and nothing else. A mistake of a later stage that
# uses what an earlier one rejects is not reported (the misspelt reference
# 'mvoe' of several_cross_reference_mistakes.yaml waits for the functions,
# fmcc/schemes/function_modes/resolve/resolve.py).
SEVERAL = [
    ("several_shape_mistakes.yaml", [(13, "greater than 0"), (26, "unknown key 'K_i'")]),
    ("several_cross_reference_mistakes.yaml", [(30, "unknown name 'x_C'"), (39, "must exceed lower bound"),
                                               (46, "unknown function 'carry'"),
                                               (54, "unknown virtual motor 'C'")]),
]

# Mistakes the package does not report as this contract asks (yet). Strict:
# once the package is fixed they XPASS and fail, so move them up to CASES.
KNOWN_ISSUES = [
    pytest.param("yaml_unclosed_flow_mapping.yaml", 17, "YAML syntax error", marks=pytest.mark.xfail(
        strict=True, reason="reported at 18:9 (problem mark), not at the '{' opened on line 17")),
]


def start_fmcc(*args: str | Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "fmcc", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(process: subprocess.Popen) -> subprocess.CompletedProcess:
    try:
        stdout, stderr = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        raise
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


def run_fmcc(*args: str | Path) -> subprocess.CompletedProcess:
    return finish(start_fmcc(*args))


def assert_rejected(result: subprocess.CompletedProcess, spec: Path, line: int, keyword: str) -> None:
    assert_rejected_all(result, spec, [(line, keyword)])


def assert_rejected_all(result: subprocess.CompletedProcess, spec: Path,
                        expected: list[tuple[int, str]]) -> None:
    """Exit 2 and exactly one located line per (line, keyword), in order."""
    context = f"exit {result.returncode}\nstderr:\n{result.stderr}\nstdout:\n{result.stdout}"
    assert "Traceback" not in result.stderr, context
    assert result.returncode == 2, context
    lines = result.stderr.splitlines()
    assert len(lines) == len(expected) and all(l.strip() for l in lines), \
        f"expected {len(expected)} line(s) on stderr\n{context}"
    for text, (line, keyword) in zip(lines, expected):
        match = ERROR_LINE.match(text)
        assert match, f"not FILE:LINE:COL: PATH: message\n{context}"
        assert match["file"] == str(spec), context
        assert int(match["line"]) == line, context
        assert keyword in match["msg"], f"expected {keyword!r} in the message\n{context}"


@pytest.mark.parametrize("name, expected", SEVERAL, ids=[c[0] for c in SEVERAL])
def test_every_independent_mistake_is_reported(name: str, expected, tmp_path: Path) -> None:
    spec = INVALID / name
    assert_rejected_all(run_in_process("check", spec), spec, expected)
    assert_rejected_all(run_in_process("compile", spec, "-o", tmp_path / "out"), spec, expected)
    assert list(tmp_path.iterdir()) == [], "a failed compile left files behind"


def check_case(name: str, line: int, keyword: str, tmp_path: Path) -> None:
    spec = INVALID / name
    assert spec.is_file(), spec

    out = tmp_path / "out"
    # a spec that would run a command is run as a subprocess, whose output
    # (an os.system's too) is captured whole
    run = run_fmcc if name == "python_tag_object_apply.yaml" else run_in_process
    assert_rejected(run("check", spec), spec, line, keyword)
    result = run("compile", spec, "-o", out)
    assert_rejected(result, spec, line, keyword)
    assert not out.exists(), "a failed compile left an output directory"
    assert list(tmp_path.iterdir()) == [], "a failed compile left files behind"
    if name == "python_tag_object_apply.yaml":  # os.system("echo hi") must not have run
        assert "hi" not in result.stdout


@pytest.mark.parametrize("name, line, keyword", CASES, ids=[c[0] for c in CASES])
def test_invalid_spec(name: str, line: int, keyword: str, tmp_path: Path) -> None:
    check_case(name, line, keyword, tmp_path)


@pytest.mark.parametrize("name, line, keyword", KNOWN_ISSUES, ids=[p.values[0] for p in KNOWN_ISSUES])
def test_invalid_spec_known_issue(name: str, line: int, keyword: str, tmp_path: Path) -> None:
    check_case(name, line, keyword, tmp_path)


def test_corpus_is_complete() -> None:
    """Every file in tests/function_modes/invalid/ is in a table, and differs from the valid spec."""
    listed = {c[0] for c in CASES} | {p.values[0] for p in KNOWN_ISSUES} | {c[0] for c in SEVERAL}
    present = {p.name for p in INVALID.glob("*.yaml")}
    assert present == listed
    assert len(CASES) >= 20
    base = BASE.read_text()
    for name in present:
        assert (INVALID / name).read_text() != base, name


def test_base_spec_is_valid(tmp_path: Path) -> None:
    """The corpus' mutations are of a spec that checks cleanly."""
    result = run_fmcc("check", BASE)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


def test_failed_compile_keeps_existing_output(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("earlier output\n")
    spec = INVALID / "dependent_modes.yaml"
    result = run_fmcc("compile", spec, "-o", out)
    assert_rejected(result, spec, 45, "depends")
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert (out / "keep.txt").read_text() == "earlier output\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
