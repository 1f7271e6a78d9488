"""The single-arm URDF example of specs/: specs/ur5_reach.yaml, a UR5 from
example-robot-data (docs/robots.md), checked, simulated and its compiled
harness run as a user would."""

from __future__ import annotations

import json
import subprocess

import pytest

from conftest import ROOT, run_in_process

SPEC = ROOT / "specs" / "ur5_reach.yaml"


def test_ur5_reach_checks_with_full_rank():
    result = run_in_process("check", SPEC)
    assert result.returncode == 0, result.stderr
    assert "layer r: shoulder_pan_joint_A, shoulder_lift_joint_A" in result.stdout
    assert "role reach: rank 6 of M = 6" in result.stdout


def test_ur5_reach_simulates_with_every_check_passed():
    result = run_in_process("simulate", SPEC, "--json")
    assert result.returncode == 0, result.stderr
    checks = json.loads(result.stdout)["checks"]
    assert checks and all(c["passed"] for c in checks), checks


@pytest.mark.slow
def test_ur5_reach_compiles_builds_and_passes_its_harness(tmp_path):
    out = tmp_path / "ur5"
    result = run_in_process("compile", SPEC, "-o", out)
    assert result.returncode == 0, result.stderr
    assert (out / "ur5_reach.xml").is_file()     # the MuJoCo plant can represent it
    built = subprocess.run(["make", "-C", str(out), "test"], capture_output=True, text=True, timeout=600)
    assert built.returncode == 0, built.stdout + built.stderr
    # 12 lines: the scenario's, and per wrist limit its drive and its watch in
    # every drive (issue 28)
    assert "12 passed, 0 failed" in built.stdout, built.stdout
