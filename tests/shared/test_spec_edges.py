"""Edges of the spec language (issue 13, items 6–11): inputs that used to
end in a traceback, a silent misreading, a wrong message or C that does not
compile, and must be refused with one located error instead. In process
(fast); the corpus in tests/function_modes/invalid/ runs the same through the command line.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from fmcc.errors import SpecError, SpecErrors
from fmcc.schemes import load
from fmcc.spec import expr
from fmcc.spec.load import apply_override, parse_override
from fmcc.spec.yamlload import MAX_FILE_BYTES, read_yaml, read_yaml_text

ROOT = Path(__file__).resolve().parents[2]
TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
VARM = ROOT / "specs" / "planar3_fig3a.yaml"


def refused(function, *args) -> SpecError:
    """The one located error ``function(*args)`` raises."""
    with pytest.raises((SpecError, SpecErrors)) as info:
        function(*args)
    error = info.value
    if isinstance(error, SpecErrors):
        assert len(error.errors) == 1, str(error)
        error = error.errors[0]
    assert error.location is not None, str(error)
    return error


def edited(tmp_path: Path, base: Path, old: str, new: str) -> tuple[Path, int]:
    """``base`` with its first ``old`` replaced by ``new``, and the line of the change."""
    text = base.read_text()
    assert old in text, old
    text = text.replace(old, new, 1)
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path, text[:text.index(new)].count("\n") + 1


# --- item 10: recursion and unbounded reads ---------------------------------

@pytest.mark.parametrize("text", ["a: &x [*x]\n", "a: &x {b: [1, *x]}\n"])
def test_a_recursive_alias_is_refused(text):
    error = refused(read_yaml_text, text, "f.yaml")
    assert "cycle" in error.message and error.location.line == 1


def test_aliases_cannot_nest_past_the_depth_limit():
    # each level is shallow, but every alias adds the depth of the node it names
    lines = ["a0: &a0 [[[[[[[[1]]]]]]]]"]
    lines += [f"a{i}: &a{i} [[[[[[[[*a{i - 1}]]]]]]]]" for i in range(1, 10)]
    error = refused(read_yaml_text, "\n".join(lines) + "\n", "f.yaml")
    assert "nesting deeper" in error.message


def test_a_deep_set_value_is_refused():
    document = read_yaml(TWO_ROBOT)
    error = refused(apply_override, document, "description=" + "[" * 3000 + "]" * 3000)
    assert "nesting deeper" in error.message and error.path == ("description",)


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_a_device_is_read_with_a_hard_limit():
    # in a child with 1 GB of address space: a reader without the limit
    # fails there with a MemoryError instead of filling the machine's memory
    import resource
    import subprocess
    import sys

    def limit_memory():
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))
    child = subprocess.run(
        [sys.executable, "-c", "from fmcc.spec.yamlload import read_yaml\n"
         "try:\n    read_yaml('/dev/zero')\nexcept ValueError as e:\n    print(e)"],
        capture_output=True, text=True, timeout=60, preexec_fn=limit_memory)
    assert f"larger than {MAX_FILE_BYTES} bytes" in child.stdout, child.stderr[-2000:]


def test_a_pipe_is_read_with_a_hard_limit(tmp_path):
    fifo = tmp_path / "spec.yaml"
    os.mkfifo(fifo)
    pid = os.fork()
    if pid == 0:  # the writer: more than the limit, then gone
        try:
            with open(fifo, "wb") as stream:
                stream.write(b"#" * (MAX_FILE_BYTES + 10))
        finally:
            os._exit(0)
    try:
        error = refused(read_yaml, fifo)
    finally:
        os.waitpid(pid, 0)
    assert "larger than" in error.message


# --- item 11: YAML 1.2 floats, --set paths, built-in names ------------------

@pytest.mark.parametrize("text, value", [
    ("1e-4", 1e-4), ("1.0e5", 1e5), ("-.5", -0.5), ("+.5", 0.5), ("2E+3", 2e3), (".5e1", 5.0),
    ("1.0e-4", 1e-4), ("3", 3), ("09", "09"), ("1e", "1e"), ("e5", "e5"), ("'1e-4'", "1e-4"),
])
def test_floats_resolve_as_yaml_1_2_does(text, value):
    data = read_yaml_text(f"a: {text}\n", "f.yaml").data["a"]
    assert data == value and type(data) is type(value)


def test_an_unquoted_exponent_is_a_sample_time(tmp_path):
    spec, _ = edited(tmp_path, TWO_ROBOT, "sample_time: 1.0e-4", "sample_time: 1e-4")
    assert load(spec).spec.sample_time == 1e-4
    assert load(TWO_ROBOT, ["sample_time=2e-4"]).spec.sample_time == 2e-4


@pytest.mark.parametrize("value, words", [
    ('"1e-4"', "write 1e-4 without quotes"),
    ("'0.5'", "write 0.5 without quotes"),
    ("inf", "not the string 'inf'"),
    ("nan", "not the string 'nan'"),
])
def test_a_string_is_said_to_be_quoted_only_when_it_is(tmp_path, value, words):
    spec, line = edited(tmp_path, TWO_ROBOT, "sample_time: 1.0e-4", f"sample_time: {value}")
    error = refused(load, spec)
    assert words in error.message and error.location.line == line
    assert ("without quotes" in error.message) == (value[0] in "'\"")


@pytest.mark.parametrize("text, column", [
    ("motors[0.inertia=1", 7), ("motors[0]].inertia=1", 10), ("motors..inertia=1", 7),
    (".motors=1", 1), ("motors[0]inertia=1", 10), ("motors[-1].inertia=1", 7), ("=1", 1),
])
def test_a_malformed_set_path_is_refused(text, column):
    error = refused(parse_override, text)
    assert "malformed path" in error.message and error.location.column == column


@pytest.mark.parametrize("text, path", [
    ("motors[0].inertia=1", ("motors", 0, "inertia")),
    ("motors.0.inertia=1", ("motors", 0, "inertia")),
    ("observers.disturbance.enabled=false", ("observers", "disturbance", "enabled")),
    ("simulation.references.move=0.1", ("simulation", "references", "move")),
])
def test_well_formed_set_paths(text, path):
    assert parse_override(text)[0] == path


@pytest.mark.parametrize("old, new, path", [
    ("sample_time:", "constants: {pi: 3.0}\nsample_time:", ("constants", "pi")),
    ("sample_time:", "constants: {sin: 3.0}\nsample_time:", ("constants", "sin")),
    ("sample_time:", "constants: {t: 3.0}\nsample_time:", ("constants", "t")),
    ("{name: B, inertia", "{name: pi, inertia", ("motors", 1, "name")),
    ("coordinates: {x_A: A}", "coordinates: {pi: A}", ("arms", 0, "coordinates", "pi")),
])
def test_a_declared_name_may_not_shadow_a_built_in(tmp_path, old, new, path):
    spec, line = edited(tmp_path, TWO_ROBOT, old, new)
    error = refused(_analyse, spec)
    assert error.path == path and "not allowed" in error.message
    assert error.location.line == line


def test_an_arm_type_parameter_may_not_shadow_pi():
    from function_modes.test_spec_language import BASE, resolved
    with pytest.raises(SpecError, match="built-in constant pi") as info:
        resolved(BASE.replace("parameters: [offset]", "parameters: [pi]")
                 .replace("offset + l", "pi + l").replace("{offset: ", "{pi: "))
    assert info.value.path == ("arm_types", 0, "parameters", 0)


def _analyse(path, overrides=()):
    loaded = load(path, overrides)
    return loaded.scheme.analyse(loaded)


# --- item 6: names the header spells in capitals ----------------------------

@pytest.mark.parametrize("old, new, path", [
    ("  - name: move\n", "  - name: GRASP\n", ("functions", 1, "name")),
    ("  - name: carry\n    functions: {grasp: 1, move: 2}",
     "  - name: carry\n    functions: {grasp: 1, move: 2}\n  - name: Carry\n    functions: {grasp: 1, move: 2}",
     ("roles", 1, "name")),
    ("    tolerance: 0.005 ", "    tolerance: 0.005\n  - {name: b_POSITION, kind: motor_velocity, target: A, "
     "lower: -1, upper: 1, priority: 2, gains: {K_v: 1.0}}\n#", ("limits", 1, "name")),
])
def test_names_that_differ_only_in_case_are_refused(tmp_path, old, new, path):
    spec, _ = edited(tmp_path, TWO_ROBOT, old, new)
    error = refused(_analyse, spec)
    assert error.path == path and "only in case" in error.message


def test_expanded_limit_names_that_differ_only_in_case_are_refused(tmp_path):
    spec, _ = edited(tmp_path, TWO_ROBOT, "    tolerance: 0.005 ",
                     "    tolerance: 0.005\n  - {name: b, kind: motor_velocity, targets: [A, B], "
                     "lower: -1, upper: 1, priority: 2, gains: {K_v: 1.0}}\n"
                     "  - {name: B, kind: motor_velocity, targets: [A], "
                     "lower: -1, upper: 1, priority: 4, gains: {K_v: 1.0}}\n#")
    error = refused(_analyse, spec)
    assert "'B_A' differs from 'b_A' only in case" in error.message


# --- item 7: sample counts and sample times C can hold ----------------------

@pytest.mark.parametrize("override, path, words", [
    ("sample_time=1.0e-300", ("sample_time",), "greater than or equal to 0.000001"),
    ("sample_time=1.0e-320", ("sample_time",), "greater than or equal to 0.000001"),
    ("simulation.duration=1.0e+308", ("simulation", "duration"), "counts at most"),
    ("simulation.duration=1.0e+6", ("simulation", "duration"), "1e+10 samples"),
])
def test_the_sample_count_is_bounded(override, path, words):
    error = refused(_analyse, TWO_ROBOT, [override])
    assert error.path == path and words in error.message


@pytest.mark.parametrize("override, path, words", [
    ("simulation.step=1.0e-320", ("simulation", "step"), "greater than or equal to 0.000001"),
    ("simulation.duration=1.0e+308", ("simulation", "duration"), "counts at most"),
])
def test_the_virtual_arm_step_count_is_bounded(override, path, words):
    from fmcc.schemes.virtual_arms.resolve.resolve import resolve
    error = refused(lambda: resolve_located(load(VARM, [override]), resolve))
    assert error.path == path and words in error.message


def resolve_located(loaded, resolve):
    try:
        return resolve(loaded.spec)
    except SpecError as error:
        raise loaded.locate(error) from None


# --- item 8: constants that are not finite doubles --------------------------

@pytest.mark.parametrize("text, words", [
    ("1e308*10*x", "1e308*10 overflows"), ("x*1e999", "1e999 overflows"),
    ("acos(2)*x", "acos(2) is undefined"), ("x/(1 - 1)^(-1)", "is undefined"),
    ("exp(1000)*x", "exp(1000) overflows"), ("log(0) + x", "log(0) is undefined"),
])
def test_a_constant_part_must_be_a_finite_double(text, words):
    with pytest.raises(SpecError, match="must be a finite number") as info:
        expr.parse(text, {"x"}, ("e",))
    assert words in info.value.message


def test_inlined_constants_are_checked_after_inlining(tmp_path):
    spec, line = edited(tmp_path, TWO_ROBOT, "sample_time:", "constants: {k: 1.0e+300}\nsample_time:")
    for override, path in [("functions[1].mode=k*k*(x_A + x_B)", ("functions", 1, "mode")),
                           ("simulation.references.move=k^2*t", ("simulation", "references", "move"))]:
        error = refused(_analyse, spec, [override])
        assert error.path == path and "overflows a double" in error.message


def test_a_mode_coefficient_must_be_a_finite_double(tmp_path):
    error = refused(_analyse, TWO_ROBOT, ["functions[1].mode=1e200*x_A*1e200 + x_B"])
    assert error.path == ("functions", 1, "mode") and "coefficient of x_A" in error.message


@pytest.mark.parametrize("side", ["lower", "upper"])
def test_a_limit_bound_must_leave_the_drive_finite(side):
    value = "-1.7e+308" if side == "lower" else "1.7e+308"
    error = refused(_analyse, TWO_ROBOT, [f"limits[0].{side}={value}"])
    assert error.path == ("limits", 0, side) and "beyond" in error.message


def test_a_virtual_arm_desired_position_must_be_finite(tmp_path):
    from fmcc.schemes.virtual_arms.resolve.resolve import resolve
    error = refused(lambda: resolve_located(load(VARM, ["virtual_arms[0].desired[1]=1e308*10 + t"]),
                                            resolve))
    assert error.path == ("virtual_arms", 0, "desired", 1) and "overflows" in error.message


# --- item 9: kinematics not finite at the nominal configuration -------------

@pytest.mark.parametrize("fk, words", [
    ("acos(A + 2)", "x_A is nan"), ("sqrt(A)", "dx_A/dA (aTv) is inf"), ("log(A)", "x_A is -inf"),
])
def test_kinematics_not_finite_at_the_nominal_configuration(tmp_path, fk, words):
    spec, line = edited(tmp_path, TWO_ROBOT, "coordinates: {x_A: A}", f"coordinates: {{x_A: {fk}}}")
    error = refused(_analyse, spec)
    assert error.path == ("arms", 0, "coordinates", "x_A") and error.location.line == line
    assert "not finite at the nominal configuration (A = 0, B = 0.1)" in error.message
    assert words in error.message
    # elsewhere it is defined: sqrt(A) at A = 0.5 passes the check
    if fk == "sqrt(A)":
        _analyse(spec, ["configuration.nominal.A=0.5", "simulation.initial.A=0.5"])
