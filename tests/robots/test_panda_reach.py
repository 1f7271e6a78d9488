"""A URDF arm end to end: tests/robots/specs/panda_reach.yaml, one Panda
from example-robot-data with seven coordinates (hand position, ZYX Euler
angles, joint 3) and seven position functions."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from conftest import run_in_process

SPEC = Path(__file__).resolve().parent / "specs" / "panda_reach.yaml"


def test_panda_reach_checks_with_full_rank():
    result = run_in_process("check", SPEC)
    assert result.returncode == 0, result.stderr
    assert "layer r: panda_joint1_A, panda_joint2_A" in result.stdout   # motors named after joints
    assert "role reach: rank 7 of M = 7" in result.stdout


@pytest.mark.slow
def test_panda_reach_compiles_builds_and_passes_its_harness(tmp_path):
    out = tmp_path / "panda"
    result = run_in_process("compile", SPEC, "-o", out)
    assert result.returncode == 0, result.stderr
    built = subprocess.run(["make", "-C", str(out), "test"], capture_output=True, text=True, timeout=600)
    assert built.returncode == 0, built.stdout + built.stderr
    assert "0 failed" in built.stdout and "-Werror" in built.stdout, built.stdout
