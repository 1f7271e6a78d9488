"""Edges of the spec language (issue 13, items 6–11): inputs that used to
end in a traceback, a silent misreading, a wrong message or C that does not
compile, and must be refused with one located error instead. In process
(fast); the corpus in tests/invalid/ runs the same through the command line.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from fmcc.errors import SpecError, SpecErrors
from fmcc.spec import expr
from fmcc.spec.load import apply_override, load, parse_override
from fmcc.spec.yamlload import MAX_FILE_BYTES, read_yaml, read_yaml_text

ROOT = Path(__file__).resolve().parent.parent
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
    error = refused(read_yaml, "/dev/zero")
    assert f"larger than {MAX_FILE_BYTES} bytes" in error.message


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
