"""The bimanual example of specs/ (issue 28): specs/ur5_pair_carry.yaml, two
UR5s from example-robot-data squeeze a bar, lift it 5 cm and move it 5 cm
sideways (docs/robots.md, "The UR5 pair"), checked, simulated and its compiled
harness run as a user would. Simulating two 6-joint chains with the bar takes
about 10 s, so every test here is in the slow tier."""

from __future__ import annotations

import json
import subprocess

import pytest

from conftest import ROOT, run_in_process

SPEC = ROOT / "specs" / "ur5_pair_carry.yaml"

pytestmark = pytest.mark.slow


def test_ur5_pair_carry_checks_with_full_rank_in_both_roles():
    result = run_in_process("check", SPEC)
    assert result.returncode == 0, result.stderr
    assert "role approach: rank 12 of M = 12" in result.stdout
    assert "role carry: rank 12 of M = 12" in result.stdout


def test_ur5_pair_carry_squeezes_lifts_and_moves_the_bar():
    result = run_in_process("simulate", SPEC, "--json")
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    assert figures["bad_steps"] == 0
    checks = figures["checks"]
    assert len(checks) == 3 and all(c["passed"] for c in checks), checks


def test_ur5_pair_carry_compiles_builds_and_passes_its_harness(tmp_path):
    out = tmp_path / "pair"
    result = run_in_process("compile", SPEC, "-o", out)
    assert result.returncode == 0, result.stderr
    assert (out / "ur5_pair_carry.xml").is_file()
    built = subprocess.run(["make", "-C", str(out), "test"], capture_output=True, text=True, timeout=600)
    assert built.returncode == 0, built.stdout + built.stderr
    assert "37 passed, 0 failed" in built.stdout, built.stdout
