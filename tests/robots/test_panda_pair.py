"""Two URDF-described Panda arms carrying a box (issue 16;
specs/panda_pair_carry.yaml, docs/robots.md "The Panda pair").

check: rank 14 of 14 in every role, every mode's loop and every role's whole
loop stable; the closed loop of the generated C: the squeeze holds its 20 N
and the box is lifted 8 cm, in the fmcc plant.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SPEC = Path(__file__).resolve().parents[2] / "specs" / "panda_pair_carry.yaml"

pytestmark = pytest.mark.slow


def fmcc(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fmcc", *args], capture_output=True, text=True)


def test_check_finds_rank_14_in_every_role_and_every_loop_stable():
    run = fmcc("check", str(SPEC), "--json")
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert report["M"] == 14 and len(report["roles"]) == 3
    assert all(role["rank"] == 14 and role["rank_ok"] and role["workspace"]["ok"]
               for role in report["roles"])
    loops = report["stability"]["closed_loop"]
    assert [l["role"] for l in loops] == ["approach", "carry", "hold"]
    assert all(l["stable"] and l["rest_point"]["solved"] for l in loops)
    # in the carry the box is held between the hands, and in the loop
    assert loops[1]["rest_point"]["held_bodies"] == [] and loops[1]["states"] > loops[0]["states"]
    # the fallback table covers every limit in every role
    singles = {(e["role"], e["exceptions"][0]) for e in report["fallbacks"] if len(e["exceptions"]) == 1}
    assert singles == {(r["name"], l["name"]) for r in report["roles"] for l in report["limits"]}


def test_the_pair_squeezes_the_box_and_lifts_it():
    run = fmcc("simulate", str(SPEC), "--json")
    assert run.returncode == 0, run.stderr
    figures = json.loads(run.stdout)
    assert figures["bad_steps"] == 0
    assert all(check["passed"] for check in figures["checks"]), figures["checks"]
    carry = next(step for step in figures["steps"] if step["name"] == "carry")
    # 0.97 N mean at the squeeze's K_f 0.3 (issue 29: at 1.5 its sensitivity
    # at the currents was 8.6), which lags the lift more than K_f 1.5 did
    assert carry["grasp_force_error"] < 1.2
