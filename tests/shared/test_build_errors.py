"""The one make/compiler runner (fmcc.build) and its one error policy: a
build that fails is a :class:`~fmcc.errors.BuildError` whose message is one
located line, ``DIR: make TARGET failed: <first compiler error line>``, and
every command that builds reports it with exit 2 (the machine or fmcc, not
the spec, and not a failed verification), never with a traceback."""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from fmcc.build import build, first_error_line, make, run_tool
from fmcc.errors import BuildError, EngineError

from conftest import ROOT

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
PLANAR = ROOT / "specs" / "planar3_fig3a.yaml"


def _corrupt_copy(tmp_path: Path, name: str = "two_robot_1d") -> Path:
    copy = tmp_path / name
    shutil.copytree(ROOT / "generated" / name, copy)
    source = copy / f"fmcc_{name}.c"
    source.write_text(source.read_text() + "\nthis is not C;\n")
    return copy


def test_a_corrupted_source_is_one_located_line_naming_the_compiler_error(tmp_path):
    copy = _corrupt_copy(tmp_path)
    with pytest.raises(BuildError) as caught:
        build(copy)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"{copy}: make harness failed: ")
    # the compiler's own located line, not make's "*** Error 1" summary
    assert f"fmcc_two_robot_1d.c:" in message and "error" in message and "***" not in message
    assert "this is not C" in caught.value.output or "error" in caught.value.output
    assert isinstance(caught.value, EngineError)


def test_a_missing_tool_and_a_silent_failure_are_one_line_too(tmp_path):
    with pytest.raises(BuildError, match=r": no-such-compiler failed: no-such-compiler is not installed"):
        run_tool(["no-such-compiler", "x.c"], tmp_path)
    copy = tmp_path / "two_robot_1d"
    shutil.copytree(ROOT / "generated" / "two_robot_1d", copy)
    # CC=false fails without a word: make's summary is all there is to show
    with pytest.raises(BuildError) as caught:
        make(copy, "harness", {"CC": "false"})
    assert "\n" not in str(caught.value) and "make harness failed: " in str(caught.value)


def test_the_first_error_line_skips_make_summaries_and_warnings():
    output = ("In file included from a.c:1:\n"
              "a.h:3:5: warning: unused variable 'x'\n"
              "a.c:7:1: error: expected ';' before '}' token\n"
              "make: *** [Makefile:12: harness] Error 1\n")
    assert first_error_line(output) == "a.c:7:1: error: expected ';' before '}' token"
    assert first_error_line("make: *** [Makefile:12: harness] Error 1\n").startswith("make: ***")


def _failing_compiler(tmp_path: Path) -> dict:
    """An environment whose gcc is a script that fails like a compiler."""
    tools = tmp_path / "bin"
    tools.mkdir()
    gcc = tools / "gcc"
    gcc.write_text("#!/bin/sh\necho 'fmcc_x.c:1:1: error: this gcc compiles nothing' >&2\nexit 1\n")
    gcc.chmod(gcc.stat().st_mode | stat.S_IEXEC)
    return {**os.environ, "PATH": f"{tools}{os.pathsep}{os.environ['PATH']}",
            "FMCC_CACHE_DIR": str(tmp_path / "cache")}


@pytest.mark.parametrize("command", [["simulate", TWO_ROBOT], ["bench", TWO_ROBOT, "--steps", "10"],
                                     ["simulate", PLANAR]])
def test_a_failed_build_is_exit_2_and_one_line_for_every_command_that_builds(tmp_path, command):
    run = subprocess.run([sys.executable, "-m", "fmcc", *map(str, command)], capture_output=True, text=True,
                         env=_failing_compiler(tmp_path), timeout=600)
    assert run.returncode == 2, run.stderr[-2000:]
    assert "Traceback" not in run.stderr
    (line,) = [l for l in run.stderr.splitlines() if l.startswith(f"fmcc {command[0]}: error:")]
    assert "make harness failed: fmcc_x.c:1:1: error: this gcc compiles nothing" in line
    assert not [l for l in run.stderr.splitlines() if l != line and not l.startswith("warning:")]
