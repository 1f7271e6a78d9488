"""Issue 28, "checks judged on the truth": a force check judged on the
estimate the controller acts on and on the plant's true force, failing when
either is out of tolerance or a contact it relies on is lost
(docs/runtime.md, "Force checks on the plant's truth"), in the harness
(``make test``) and in ``fmcc simulate`` alike; and the true force agreeing
with the estimate at steady state where the observers are ideal."""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import ROOT

PRESS = ROOT / "tests" / "function_modes" / "specs" / "press_lift.yaml"
TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
LINE = re.compile(r"^FAIL force of press tracks its reference: worst error (\S+), tolerance 2; "
                  r"estimate worst error (\S+), plant worst error (\S+), "
                  r"contact table lost at t = (\S+) s for (\S+) s$", re.M)


def fmcc(*args, cache: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "FMCC_CACHE_DIR": str(cache)}
    return subprocess.run([sys.executable, "-m", "fmcc", *map(str, args)], capture_output=True, text=True,
                          env=env)


def _press_figures(line: re.Match) -> tuple[float, ...]:
    return tuple(float(v) for v in line.groups())


def test_the_estimate_passes_where_the_plant_loses_its_contact(tmp_path):
    """press_lift.yaml: the observer's gravity model is twice the carriage's
    true weight, so the estimate reads 9.81 N of push that is not there. It
    tracks its reference within 0.81 N; the true push is 2.19 N of 12 at
    best, and the tool leaves the table when the reference eases to 9 N.
    The harness and ``fmcc simulate`` both fail the check, on the plant,
    and name the lost contact."""
    directory = tmp_path / "press"
    done = fmcc("compile", PRESS, "-o", directory, cache=tmp_path / "cache")
    assert done.returncode == 0, done.stderr
    test = subprocess.run(["make", "-s", "-C", str(directory), "test"], capture_output=True, text=True)
    assert test.returncode != 0
    line = LINE.search(test.stdout)
    assert line, test.stdout
    worst, estimate, plant, lost_at, lost_for = _press_figures(line)
    assert estimate == pytest.approx(0.81, abs=0.01) and estimate < 2.0
    assert plant == pytest.approx(9.81, abs=0.01) and worst == plant
    assert 1.2 < lost_at < 1.3 and lost_for == pytest.approx(2.0 - lost_at, abs=2e-3)
    assert test.stdout.rstrip().endswith("1 passed, 1 failed")

    run = fmcc("simulate", PRESS, "--json", cache=tmp_path / "cache")
    assert run.returncode == 1, run.stderr
    (check,) = json.loads(run.stdout)["checks"]
    assert not check["passed"]
    assert check["estimate_worst_error"] == pytest.approx(estimate, abs=1e-3)
    assert check["plant_worst_error"] == pytest.approx(plant, abs=1e-3)
    assert check["worst_error"] == max(check["estimate_worst_error"], check["plant_worst_error"])
    assert check["contact_lost"]["contact"] == "table"
    assert check["contact_lost"]["t"] == pytest.approx(lost_at, abs=1e-3)
    assert check["contact_lost"]["duration"] == pytest.approx(lost_for, abs=1e-3)
    text = fmcc("simulate", PRESS, cache=tmp_path / "cache")
    assert text.returncode == 1
    assert LINE.search(text.stdout).group(0) == line.group(0), text.stdout


def test_both_engines_record_the_truth_and_judge_it_alike(tmp_path):
    """The reference records the same truth (f_true, contacts) as the C and
    gives the same figures: ``--engine both`` agrees (and fails the run)."""
    run = fmcc("simulate", PRESS, "--engine", "both", "--json", cache=tmp_path)
    assert run.returncode == 1, run.stderr
    result = json.loads(run.stdout)
    assert result["agree"], [r for r in result["figures"] + result["trajectory"] if not r["agree"]]
    columns = {row["column"] for row in result["trajectory"]}
    assert {"f_true_press", "contact_table", "touching_table"} <= columns
    for engine in ("c", "reference"):
        (check,) = result[engine]["checks"]
        assert not check["passed"] and check["contact_lost"]["contact"] == "table"


def test_estimate_and_truth_agree_at_steady_state_with_ideal_observers(tmp_path):
    """two_robot_1d with its true motors nominal (no friction, the nominal
    inertia): wherever the robots rest, the RFOB's f_F and the plant's true
    force on the grasp mode agree to 1e-8 N of 20 N; and the check passes on
    both. (The true motors of the spec, with friction and 20 % off in
    inertia, make the estimate miss 0.5 N while carrying and the true force
    2.28 N at B's limit: that spec fails on the truth.)"""
    spec = yaml.safe_load(TWO_ROBOT.read_text())
    spec["name"] = "two_robot_ideal"
    spec["simulation"]["plant"]["motors"] = {}
    path = tmp_path / "two_robot_ideal.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    table = tmp_path / "run.csv"
    run = fmcc("simulate", path, "--json", "--csv", table, cache=tmp_path / "cache")
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    (check,) = json.loads(run.stdout)["checks"]
    assert check["passed"] and check["contact_lost"] is None
    assert check["plant_worst_error"] < 0.01 and check["estimate_worst_error"] < 0.01
    with table.open() as handle:
        rows = list(csv.DictReader(handle))
    t = np.array([float(r["t"]) for r in rows])
    estimate = np.array([float(r["f_grasp"]) for r in rows])
    truth = np.array([float(r["f_true_grasp"]) for r in rows])
    for start, stop in ((1.9, 2.2), (3.45, 3.5)):   # held at B's limit; back at rest at the end
        window = (t >= start) & (t < stop)
        assert np.max(np.abs(estimate[window] - truth[window])) < 1e-8, (start, stop)
        assert np.min(np.abs(truth[window])) > 19.9


@pytest.mark.slow   # MuJoCo
def test_mujocos_own_contact_judges_the_check_on_its_plant(tmp_path):
    """On MuJoCo the truth is MuJoCo's (fmcc_set_plant_truth): the table is
    its tendon limit, and its constraint force, mapped onto the press's mode,
    is the true push. The phantom 9.81 N of press_lift's observer fails the
    check there too, and MuJoCo's own contact is the one lost; the estimate
    alone (0.81 N) would pass."""
    pytest.importorskip("mujoco")
    run = fmcc("simulate", PRESS, "--plant", "mujoco", "--json", cache=tmp_path / "cache")
    assert run.returncode == 1, run.stdout[-2000:] + run.stderr[-2000:]
    result = json.loads(run.stdout)
    (check,) = result["checks"]
    assert check["estimate_worst_error"] == pytest.approx(0.81, abs=0.01)
    assert check["plant_worst_error"] == pytest.approx(9.81, abs=0.05) and not check["passed"]
    assert check["contact_lost"]["contact"] == "table" and 1.2 < check["contact_lost"]["t"] < 1.3
    assert result["harness"]["summary"] == "1 passed, 1 failed"
    (line,) = result["harness"]["failed"]
    assert "plant worst error 9.81" in line and "contact table lost" in line, line


@pytest.mark.slow   # MuJoCo
def test_mujocos_truth_is_the_springs_push_on_two_robot_1d(tmp_path):
    """two_robot_1d on MuJoCo: the load between the sliders is a tendon
    limit, and the true grasp force, MuJoCo's constraint force through both
    motors, is within the check's tolerance of the 20 N reference (a wrong
    sign or a missing coupling would put it 20 N or more off)."""
    pytest.importorskip("mujoco")
    run = fmcc("simulate", TWO_ROBOT, "--plant", "mujoco", "--json", cache=tmp_path / "cache")
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    (check,) = json.loads(run.stdout)["checks"]
    assert check["plant_worst_error"] is not None and check["plant_worst_error"] < check["tolerance"]
    assert check["contact_lost"] is None and check["passed"]


@pytest.mark.slow   # MuJoCo
def test_mujocos_truth_of_a_two_sided_spring_is_its_tendons_force(tmp_path):
    """press_lift with the table a two-sided spring (a tendon's own
    stiffness, not its limit): MuJoCo's truth is the tendon's force along
    its Jacobian, which MuJoCo keeps sparse. It is fmcc's plant's truth to
    0.05 N (9.893 N on both: the phantom 9.81 N and the spring's pull), and
    the table, which now also pulls, is never lost."""
    pytest.importorskip("mujoco")
    two_sided = ("--set", "simulation.plant.springs[0].one_sided=false")
    checks = {}
    for plant in ("fmcc", "mujoco"):
        run = fmcc("simulate", PRESS, "--plant", plant, "--json", *two_sided, cache=tmp_path / "cache")
        assert run.returncode == 1, run.stdout[-2000:] + run.stderr[-2000:]
        (checks[plant],) = json.loads(run.stdout)["checks"]
    assert checks["mujoco"]["plant_worst_error"] == pytest.approx(checks["fmcc"]["plant_worst_error"], abs=0.05)
    assert checks["mujoco"]["plant_worst_error"] > 9.0
    assert checks["mujoco"]["estimate_worst_error"] < 2.0 and checks["mujoco"]["contact_lost"] is None
