"""The tracking example of specs/ (issue 28): specs/ur5_track_speed.yaml, a UR5
from example-robot-data beside a conveyor follows a part at 0.1 m/s under a
0.15 rad/s speed limit on its base joint (docs/robots.md), checked, simulated
and its compiled harness run as a user would."""

from __future__ import annotations

import json
import subprocess

import pytest

from conftest import ROOT, run_in_process

SPEC = ROOT / "specs" / "ur5_track_speed.yaml"


def test_ur5_track_speed_checks_and_the_speed_limit_displaces_the_tracking():
    result = run_in_process("check", SPEC)
    assert result.returncode == 0, result.stderr
    assert "role track: rank 6 of M = 6" in result.stdout
    assert "base_speed halts 'tool_x'" in result.stdout


def test_ur5_track_speed_holds_the_speed_and_the_tool_catches_up():
    result = run_in_process("simulate", SPEC, "--json")
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    checks = figures["checks"]
    assert checks and all(c["passed"] for c in checks), checks
    limit = next(l for l in figures["limits"] if l["name"] == "base_speed")
    assert limit["engaged"] and limit["displaced"] == ["tool_x"], limit


@pytest.mark.slow
def test_ur5_track_speed_compiles_builds_and_passes_its_harness(tmp_path):
    out = tmp_path / "track"
    result = run_in_process("compile", SPEC, "-o", out)
    assert result.returncode == 0, result.stderr
    assert (out / "ur5_track_speed.xml").is_file()
    built = subprocess.run(["make", "-C", str(out), "test"], capture_output=True, text=True, timeout=600)
    assert built.returncode == 0, built.stdout + built.stderr
    assert "8 passed, 0 failed" in built.stdout, built.stdout
