"""URDF values read strictly (issue 27): numbers in the XML Schema grammar
only, finite; axes normalised without overflow and refused when zero or
denormal; inertias of the links the chain moves positive-definite and within
the triangle inequality; ``package://`` inside its package; joint names
without a trailing newline and short enough for the names derived from them.

Each case is tests/robots/invalid/two_link.urdf (the base of
test_invalid_urdf.py) with one value changed, written beside a copy of
valid.yaml: ``fmcc check`` exits 2 with one line located at the URDF
element, no traceback. Then a property test of the reader itself.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from conftest import run_in_process
from fmcc.robots.urdf import UrdfError, read_robot
from function_modes.test_invalid_specs import ERROR_LINE

INVALID = Path(__file__).resolve().parent / "invalid"
BASE_URDF = (INVALID / "two_link.urdf").read_text()
BASE_SPEC = (INVALID / "valid.yaml").read_text()
#: an inertial for link 'upper', which the shoulder moves
INERTIAL = '<link name="upper"><inertial><mass value="1"/><inertia {}/></inertial></link>'


def _write(tmp_path: Path, urdf: str, spec: str = BASE_SPEC) -> Path:
    (tmp_path / "two_link.urdf").write_text(urdf)
    (tmp_path / "valid.yaml").write_text(spec)
    return tmp_path / "valid.yaml"


def _refusal(spec: Path) -> tuple[str, int, str]:
    """The one located line of a refused ``check``: (file name, line, message)."""
    result = run_in_process("check", spec)
    context = f"exit {result.returncode}\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}"
    assert result.returncode == 2 and "Traceback" not in result.stderr, context
    lines = result.stderr.splitlines()
    assert len(lines) == 1, context
    match = ERROR_LINE.match(lines[0])
    assert match, context
    return Path(match["file"]).name, int(match["line"]), match["msg"]


def _line_of(text: str, marker: str) -> int:
    return text[:text.index(marker)].count("\n") + 1


# (what the shoulder's line `old` becomes, a word of the message)
VALUE_CASES = [
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 1_0 0"/>', "finite numbers"),          # float() reads 10
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 \uff11 0"/>', "finite numbers"),       # full-width 1
    ('<origin xyz="0 0 0.1"', '<origin xyz="0 0 0_1"', "finite numbers"),
    ('<origin xyz="0 0 0.1"', '<origin xyz="0 0 INF"', "finite numbers"),
    ('<origin xyz="0 0 0.1"', '<origin xyz="0 0 NaN"', "finite numbers"),
    ('<origin xyz="0 0 0.1"', '<origin xyz="0 0 1e400"', "finite numbers"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 1e-320 0"/>', "denormal"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', "zero axis"),
    ('name="shoulder"', 'name="shoulder&#10;"', "cannot name a motor"),
    ('name="shoulder"', f'name="{"s" * 60}"', "more than the 64"),
]


@pytest.mark.parametrize("old, new, keyword", VALUE_CASES, ids=[c[1] for c in VALUE_CASES])
def test_a_bad_joint_value_is_refused_at_its_element(old, new, keyword, tmp_path):
    urdf = BASE_URDF.replace(old, new, 1)
    # the nominal configuration names the joint's motor, where it can
    renamed = new.split('"')[1]
    spec = BASE_SPEC.replace("shoulder_A", renamed + "_A") if renamed.isidentifier() else BASE_SPEC
    file, line, message = _refusal(_write(tmp_path, urdf, spec))
    assert file == "two_link.urdf", message
    marker = new if "name=" not in new else "<joint " + new
    assert line == _line_of(urdf, marker), message
    assert keyword in message, message


def test_a_huge_axis_is_normalised_not_lost(tmp_path):
    """1e200² overflows: the old reader made the axis zero, the rotation cos(q)·I."""
    urdf = BASE_URDF.replace('<axis xyz="0 1 0"/>', '<axis xyz="1e200 1e200 0"/>', 1)
    path = tmp_path / "arm.urdf"
    path.write_text(urdf)
    shoulder = next(j for j in read_robot(path).joints if j.name == "shoulder")
    assert shoulder.axis == pytest.approx((1 / math.sqrt(2), 1 / math.sqrt(2), 0.0), abs=1e-15)


@pytest.mark.parametrize("tensor, keyword", [
    ('ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="-1"', "negative moment"),
    ('ixx="1" ixy="2" ixz="0" iyy="1" iyz="0" izz="1"', "not positive-definite"),
    ('ixx="0.01" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"', "triangle inequality"),
], ids=["negative", "not_positive_definite", "triangle"])
def test_an_impossible_inertia_of_a_moved_link_is_refused_at_check(tensor, keyword, tmp_path):
    urdf = BASE_URDF.replace('<link name="upper"/>', INERTIAL.format(tensor), 1)
    file, line, message = _refusal(_write(tmp_path, urdf))
    assert file == "two_link.urdf" and line == _line_of(urdf, "<inertia "), message
    assert keyword in message, message


def test_a_thin_rod_within_rounding_is_accepted(tmp_path):
    """Exporters write a zero moment as -5e-19 (ANYmal's hatch): not refused."""
    tensor = 'ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="-5e-19"'
    urdf = BASE_URDF.replace('<link name="upper"/>', INERTIAL.format(tensor), 1)
    result = run_in_process("check", _write(tmp_path, urdf))
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("reference", [
    "package://example-robot-data//etc/passwd",
    # enough ``..`` to reach / from wherever the package is installed
    "package://example-robot-data/robots/" + "../" * 40 + "etc/passwd",
])
def test_a_package_path_may_not_leave_its_package(reference, tmp_path):
    spec = BASE_SPEC.replace("file: two_link.urdf", f"file: {reference}")
    file, line, message = _refusal(_write(tmp_path, BASE_URDF, spec))
    assert file == "valid.yaml" and line == _line_of(spec, "file: package"), message
    assert "leads out of package 'example-robot-data'" in message, message


#: XSD 1.1's decimal and double lexical spaces (§3.3.3, §3.3.5), written out
#: here independently of the reader's pattern, less INF and NaN
XSD = re.compile(r"[+-]?([0-9]+|[0-9]+\.[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?", re.ASCII)

# the reader on random numbers and axes: a clean value or a located refusal
ASCII_NUMBER = st.from_regex(r"\A[+-]?([0-9]{1,4}(\.[0-9]{0,4})?|\.[0-9]{1,4})([eE][+-]?[0-9]{1,3})?\Z")
NUMBER_TEXT = st.one_of(ASCII_NUMBER, st.text(max_size=8),
                        st.sampled_from(["INF", "-INF", "NaN", "0_3", "\uff13", "1e999", " 1 ", "0x1"]))
MAGNITUDE = st.floats(min_value=1e-320, max_value=1e300)
AXIS = st.tuples(*[st.one_of(st.just(0.0), MAGNITUDE, MAGNITUDE.map(lambda v: -v))] * 3)


def _read_joint(tmp_path: Path, origin: str, axis: str):
    """The shoulder as the reader makes it of ``origin`` and ``axis``, or the
    UrdfError it raises (any other exception fails the test)."""
    urdf = (BASE_URDF.replace('xyz="0 0 0.1"', f'xyz="{origin}"', 1)
            .replace('<axis xyz="0 1 0"/>', f'<axis xyz="{axis}"/>', 1))
    path = tmp_path / "arm.urdf"
    path.write_bytes(urdf.encode("utf-8", "surrogatepass"))
    try:
        return next(j for j in read_robot(path).joints if j.name == "shoulder")
    except UrdfError as error:
        assert error.location.file == str(path) and error.location.line >= 1
        assert "\n" not in str(error)
        return None


@settings(max_examples=150, deadline=None)
@given(number=NUMBER_TEXT, axis=AXIS)
@example(number="0_3", axis=(1e200, 1e200, 0.0))
@example(number="1e3", axis=(5e-324, 0.0, 0.0))
def test_the_reader_gives_a_clean_value_or_a_located_refusal(number, axis, tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("urdf")
    if any(c in number for c in '"<&') or any(0xD800 <= ord(c) < 0xE000 for c in number):
        number = "1"     # an XML syntax error is another test's subject
    joint = _read_joint(tmp_path, f"0 0 {number}", " ".join(repr(a) for a in axis))
    good_axis = max(abs(a) for a in axis) >= sys.float_info.min
    text = number.strip(" \t\r\n")
    good_number = XSD.fullmatch(text) is not None and math.isfinite(float(text))
    assert (joint is not None) == (good_axis and good_number), (number, axis)
    if joint is not None:
        assert all(math.isfinite(v) for v in joint.xyz + joint.rpy + joint.axis)
        assert math.sqrt(sum(a * a for a in joint.axis)) == pytest.approx(1.0, abs=1e-12)
        assert joint.xyz[2] == float(text)


def test_a_link_inside_a_package_may_not_point_out_of_it(tmp_path, monkeypatch):
    """A package found on ROS_PACKAGE_PATH: its own files resolve, a link in
    it to a file outside does not (the real path must stay inside)."""
    package, outside = tmp_path / "packages" / "arm_pkg", tmp_path / "outside"
    (package / "urdf").mkdir(parents=True)
    outside.mkdir()
    (package / "urdf" / "arm.urdf").write_text(BASE_URDF)
    (outside / "arm.urdf").write_text(BASE_URDF)
    (package / "urdf" / "elsewhere.urdf").symlink_to(outside / "arm.urdf")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "packages"))
    inside = BASE_SPEC.replace("file: two_link.urdf", "file: package://arm_pkg/urdf/arm.urdf")
    (tmp_path / "spec").mkdir()
    result = run_in_process("check", _write(tmp_path / "spec", BASE_URDF, inside))
    assert result.returncode == 0, result.stderr
    spec = BASE_SPEC.replace("file: two_link.urdf", "file: package://arm_pkg/urdf/elsewhere.urdf")
    file, line, message = _refusal(_write(tmp_path / "spec", BASE_URDF, spec))
    assert file == "valid.yaml" and line == _line_of(spec, "file: package"), message
    assert "leads out of package 'arm_pkg'" in message, message
