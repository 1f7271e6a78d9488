"""Exit codes and messages at the edges (issue 27; docs/hardening.md, "Exit
codes at the edges"): a run with bad steps fails, numbers that break the
analysis are refused at the number, Ctrl-C is one line and exit 130, no
library warning precedes fmcc's line, a long expression or argument is not
echoed back, a far inertial origin is refused at check.

The command line runs in-process (conftest.run_in_process) except where the
process itself is the subject (Ctrl-C, warnings at import)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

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
