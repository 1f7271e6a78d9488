"""grasp18 at Table II's gains and at the robust gains of docs/grasp18.md
(issue 29, "The examples are robust, or say plainly that they are not")."""

from __future__ import annotations

import json

import pytest

from conftest import ROOT, run_in_process

SPEC = ROOT / "specs" / "grasp18.yaml"
#: docs/grasp18.md, "The robust case"
ROBUST = ["numerics.max_sensitivity=2", "functions[0].gains.K_f=1.5", "functions[1].gains.K_f=1.4",
          "functions[8].gains.K_f=1.0", "functions[10].gains.K_f=1.0"]
WIDE_BOX = "uncertainty.motor_inertia.uniform[0]=0.7"     # J/J_n in [0.7, 1.5]


def _run(command, *settings):
    args = [command, SPEC]
    for setting in settings:
        args += ["--set", setting]
    return run_in_process(*args, "--json")


@pytest.mark.slow
def test_table_two_is_refused_over_the_wide_box_and_the_robust_gains_pass_it():
    """Table II's gains: Ms 34.5 at the grasp's plant input, refused at the
    default bound, and the box reaching 0.7 J_n refused at its entry; the
    robust gains: every Ms under 2 and the box accepted."""
    paper = _run("check", "numerics.max_sensitivity=2")
    assert paper.returncode == 1 and "sensitivity peak Ms of 34.5" in paper.stderr
    wide = _run("check", WIDE_BOX)
    assert wide.returncode == 1 and "uncertainty.motor_inertia" in wide.stderr
    robust = _run("check", *ROBUST, WIDE_BOX)
    assert robust.returncode == 0, robust.stderr
    report = json.loads(robust.stdout)
    peaks = [s["sensitivity_peak"] for role in report["roles"] for f in role["functions"]
             for s in f["stability"]["situations"].values() if s["sensitivity_peak"] is not None]
    assert max(peaks) <= 2
    assert all(r["inertia_ratio"][0] < 0.7 for r in report["stability"]["robustness"])
    # and along the scenario's path, where the grasp holds the object
    assert all(m["ok"] and m["sensitivity_peak"] <= 2
               for modes in report["stability"]["path_modes"] for m in modes["modes"])


@pytest.mark.slow
def test_table_two_is_refused_where_the_grasp_holds():
    """At the nominal configuration the arms are open; where the grasp holds
    the object its mode inertia is 2.56, not 1.85, and Table II's grasp has
    a phase margin of 8.9° there (and Ms 188): refused along the path."""
    paper = _run("check")
    assert paper.returncode == 1
    (line,) = paper.stderr.splitlines()
    assert "functions[1].gains.K_f: the mode of 'grasp' (grasping) in role 'step3', at t = 3.45 s of the " \
           "scenario's path (inertia 2.563 on the mode there), has a phase margin of 8.91 deg in contact" in line, line
    assert line.endswith("the largest K_f that keeps the margins is 6.65 (given 8)")
    nominal = [f["stability"] for role in json.loads(paper.stdout)["roles"] for f in role["functions"]
               if f["name"] == "grasp"]
    assert all(s["ok"] for s in nominal)


@pytest.mark.slow
def test_the_robust_gains_pass_the_scenario_at_three_quarters_of_the_nominal_inertia():
    result = _run("simulate", *ROBUST, "simulation.plant.motor_defaults.inertia_factor=0.75")
    assert result.returncode == 0, result.stderr[-800:]
    figures = json.loads(result.stdout)
    assert figures["checks"] and all(check["passed"] for check in figures["checks"])
