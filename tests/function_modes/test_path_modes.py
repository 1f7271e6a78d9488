"""Issue 29, "the whole workspace the task uses": the per-mode analysis at
every solved sample of each role's scenario path, where σ_min and the
fallbacks are judged, not at the nominal configuration alone
(analysis/stability.py, ``path_mode_reports``; docs/stability.md).

tests/function_modes/specs/press_reach.yaml: a planar arm presses on a table
and slides its tip out. The press's mode inertia is 1.36 at the nominal pose
and 4.1 at the slide's far end: at K_f 0.75 its force loop has 35° of phase
margin at the nominal pose and 22° there (the whole loop stays stable, and
the scenario passes: the 30° it lacks is a margin, not stability)."""

from __future__ import annotations

import json

import pytest

from conftest import ROOT, run_in_process

SPEC = ROOT / "tests" / "function_modes" / "specs" / "press_reach.yaml"


def _check(*settings: str):
    args = ["check", SPEC, "--json"]
    for setting in settings:
        args += ["--set", setting]
    return run_in_process(*args)


def _press(report: dict, where: str) -> dict:
    if where == "nominal":
        (role,) = report["roles"]
        return next(f for f in role["functions"] if f["name"] == "press")["stability"]
    (modes,) = report["stability"]["path_modes"]
    assert modes["role"] == "press" and modes["samples"] == 40
    return next(m for m in modes["modes"] if m["function"] == "press")


def test_a_mode_that_passes_at_the_nominal_pose_and_not_along_the_path_is_refused_where_it_fails():
    result = _check()
    assert result.returncode == 1
    report = json.loads(result.stdout)
    nominal, along = _press(report, "nominal"), _press(report, "path")
    assert nominal["ok"] and nominal["phase_margin_deg"] > 30
    assert not along["ok"] and along["phase_margin_deg"] < 30
    assert along["t"] == pytest.approx(2.025) and along["inertia"] > 3 * nominal["inertia"]
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"{SPEC}:25:63: functions[0].gains.K_f: the mode of 'press' (force) in role 'press', "
                           "at t = 2.025 s of the scenario's path"), line
    assert "the largest K_f that keeps the margins is 0.5389 (given 0.75)" in line
    assert report["verdict_errors"] == [line]


def test_the_gain_the_line_names_passes_the_whole_path():
    result = _check("functions[0].gains.K_f=0.5")
    assert result.returncode == 0, result.stderr
    along = _press(json.loads(result.stdout), "path")
    assert along["ok"] and along["phase_margin_deg"] >= 30


def test_the_text_names_the_failing_mode_and_its_time():
    text = run_in_process("check", SPEC).stdout
    assert "    press              40 samples: press fails at t = 2.025 s" in text
