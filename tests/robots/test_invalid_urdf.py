"""Invalid URDF/spec combinations: each file in tests/robots/invalid/ is
valid.yaml (a two-link URDF arm, checked below to pass) with one mistake, in
the spec or in the URDF it names. ``fmcc check`` and ``fmcc compile`` must
reject it with exit 2 and one line ``FILE:LINE:COL: PATH: message`` located
in the file at fault (the URDF, naming the spec's field as well, or the
spec, naming the URDF's place where there is one), no traceback, and no
output directory.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import run_in_process
from function_modes.test_invalid_specs import ERROR_LINE

HERE = Path(__file__).resolve().parent
INVALID = HERE / "invalid"

# (spec, file the error is located in, its line, a word of the message)
CASES = [
    ("missing_file.yaml", "missing_file.yaml", 9, "no URDF file"),
    ("unknown_package.yaml", "unknown_package.yaml", 9, "unknown package 'no_such_robot_description'"),
    ("missing_tip_link.yaml", "missing_tip_link.yaml", 11, "the URDF has no link 'gripper'"),
    ("motor_not_a_joint.yaml", "motor_not_a_joint.yaml", 14, "is not a movable joint"),
    ("tip_not_below_base.yaml", "two_link.urdf", 5, "is not below link 'fore'"),
    # expat reports an unclosed tag where the mismatching end tag is
    ("not_xml.yaml", "not_xml.urdf", 21, "not well-formed XML"),
    ("loop.yaml", "loop.urdf", 27, "has two parents"),
    ("mimic_joint.yaml", "mimic.urdf", 15, "mimic joints are not supported"),
    ("missing_link.yaml", "missing_link.urdf", 22, "names link 'gripper'"),
    ("bad_origin.yaml", "bad_origin.urdf", 18, "expected 3 finite numbers"),
]


def test_the_base_case_is_valid():
    result = run_in_process("check", INVALID / "valid.yaml")
    assert result.returncode == 0, result.stderr
    assert "rank 2 of M = 2" in result.stdout


@pytest.mark.parametrize("spec, at_fault, line, keyword", CASES, ids=[c[0] for c in CASES])
def test_invalid_urdf_case_is_located(spec, at_fault, line, keyword, tmp_path):
    for args in (("check", INVALID / spec), ("compile", INVALID / spec, "-o", tmp_path / "out")):
        result = run_in_process(*args)
        context = f"exit {result.returncode}\nstderr:\n{result.stderr}"
        assert result.returncode == 2 and "Traceback" not in result.stderr, context
        lines = result.stderr.splitlines()
        assert len(lines) == 1, context
        match = ERROR_LINE.match(lines[0])
        assert match, context
        assert Path(match["file"]).name == at_fault and int(match["line"]) == line, context
        assert keyword in match["msg"], context
        # the other file is named too, where the error has a place in both
        other = "spec's field is at" if at_fault.endswith(".urdf") else "(in "
        if at_fault.endswith(".urdf") or "tip_link" in spec:
            assert other in match["msg"], context
    assert list(tmp_path.iterdir()) == [], "a failed compile left files behind"
