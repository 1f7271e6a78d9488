"""Fig. 1 of the paper end to end: check, fallback, closed loop in C and in
the reference."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from fmcc.schemes.function_modes.engines.c import c_trajectory
from fmcc.schemes.function_modes.scheme import analyse
from fmcc.schemes.function_modes.engines.measure import measure, motor_angles
from fmcc.schemes.function_modes.reference.simulate import simulate

from conftest import ROOT

SPEC = ROOT / "specs" / "two_robot_1d.yaml"


def fmcc(*args, check=False):
    return subprocess.run([sys.executable, "-m", "fmcc", *map(str, args)], capture_output=True,
                          text=True, timeout=300, check=check)


def test_check_json_has_the_documented_keys():
    result = fmcc("check", SPEC, "--json", check=True)
    report = json.loads(result.stdout)
    assert {"spec", "M", "N", "layers", "q", "roles", "limits", "fallbacks"} <= set(report)
    assert report["M"] == report["N"] == 2
    assert set(report["layers"]) == {"r", "v", "a", "f"}
    role = report["roles"][0]
    assert {"name", "rank", "rank_ok", "sigma_min", "functions"} <= set(role)
    assert role["rank"] == 2 and role["rank_ok"] and role["exact"]
    assert [(f["name"], f["priority"], f["row"]) for f in role["functions"]] == \
        [("grasp", 1, [1.0, -1.0]), ("move", 2, [0.5, 0.5])]
    limit = report["limits"][0]
    assert (limit["kind"], limit["target"], limit["row"]) == ("arm_position", "x_B", [0.0, 1.0])


def test_position_limit_on_B_halts_moving_and_keeps_grasping():
    """Fig. 1(c): x_PL = x_B replaces the lowest-priority function (move)."""
    report = json.loads(fmcc("check", SPEC, "--json", check=True).stdout)
    (entry,) = report["fallbacks"]
    assert entry["exceptions"] == ["B_position"]
    assert entry["displaced"] == ["move"] and entry["kept"] == ["grasp"] and entry["rank_ok"]
    text = fmcc("check", SPEC, check=True).stdout
    assert "B_position halts 'move'; keeps grasp" in text


def test_check_text_lists_every_kept_function():
    """The text names every function the fallback keeps, as --json does."""
    spec = ROOT / "tests" / "function_modes" / "specs" / "planar_grasp_tilt.yaml"
    (entry,) = json.loads(fmcc("check", spec, "--json", check=True).stdout)["fallbacks"]
    assert entry["displaced"] == ["move_x"] and entry["kept"] == ["grasp", "tilt", "move_y"]
    text = fmcc("check", spec, check=True).stdout
    assert "carry: B_position: B_position halts 'move_x'; keeps grasp, tilt, move_y\n" in text + "\n"


def test_fallback_skips_a_candidate_that_breaks_the_rank():
    """Step 6 of the procedure: a limit whose row duplicates the lowest-priority
    function's cannot take its place, nor can one that would duplicate the
    next; the first slot that keeps the rank wins."""
    from fmcc.schemes.function_modes.fallback.search import run_fallback
    from fmcc.schemes.function_modes.analysis.rank import numeric_rank
    rows = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    full = lambda rows, slot: numeric_rank(np.array(rows), 1e-9) == 3
    # a limit on e_3 takes the lowest-priority slot at once
    assert [s.slot for s in run_fallback(list(rows), [np.array([0, 0, 2.0])], [0], full).substitutions] == [2]
    # e_1 + e_2 lies in the span of slots 0 and 1: slot 2 fails, slot 1 wins
    assert [s.slot for s in run_fallback(list(rows), [np.array([1.0, 1.0, 0])], [0], full).substitutions] == [1]
    # two limits where the second finds no room
    result = run_fallback(list(rows), [np.array([1.0, 0, 0]), np.array([2.0, 0, 0])], [0, 1], full)
    assert not result.ok and result.failed_limit == 1


def test_set_switches_the_disturbance_observer_off():
    analysed = analyse(SPEC, ["observers.disturbance.enabled=false"])
    assert not analysed.ir.observers.dob_enabled
    result = fmcc("check", SPEC, "--set", "observers.disturbance.enabled=maybe")
    assert result.returncode == 2 and result.stderr.count("\n") == 1
    assert "--set" in result.stderr and "enabled" in result.stderr


@pytest.fixture(scope="module")
def c_run():
    """The closed loop run by the generated C (fmcc simulate's engine)."""
    analysed = analyse(SPEC)
    trajectory = c_trajectory(analysed.loaded, lambda: analysed)
    return analysed, trajectory


def test_closed_loop_grasps_carries_and_respects_the_limit(c_run):
    analysed, trajectory = c_run
    figures = measure(analysed.ir, trajectory)
    (limit,) = figures["limits"]
    assert limit["engaged"] and limit["displaced"] == ["move"]
    assert limit["max_excursion"] <= limit["tolerance"]
    (check,) = figures["checks"]
    assert check["passed"], check
    assert figures["bad_steps"] == 0
    # the load was carried before the limit: the centre moved by > 0.1 m
    centre = trajectory.group("x")[:, 1]
    assert centre.max() - centre[0] > 0.1
    # and the limit was released when the reference came back
    assert trajectory.group("slot")[-1, 1] == -1


@pytest.mark.slow   # the NumPy closed loop: a minute
def test_generated_harness_trajectory_matches_the_reference(c_run):
    analysed, trajectory = c_run
    reference = simulate(analysed.derived, analysed.tuning)
    ir = analysed.ir
    assert list(trajectory.groups) == list(reference.groups)
    assert motor_angles(ir, trajectory).shape == motor_angles(ir, reference).shape
    # same algorithm, same plant: agreement to rounding over 3.5 s of closed loop
    assert np.max(np.abs(motor_angles(ir, trajectory) - motor_angles(ir, reference))) < 1e-9
    assert np.array_equal(trajectory.column("status"), reference.column("status"))
    assert np.array_equal(trajectory.group("slot"), reference.group("slot"))


def test_simulate_command_writes_json_csv_and_plot(tmp_path):
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    result = fmcc("simulate", SPEC, "--json", "--csv", csv, "--plot", png)
    assert result.returncode in (0, 1), result.stderr
    figures = json.loads(result.stdout)
    assert "steps" in figures and figures["steps"][0]["name"] == "carry"
    assert csv.read_text().startswith("t,role,status")
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_schema_is_json_schema():
    schema = json.loads(fmcc("schema", check=True).stdout)
    assert schema["title"] == "fmcc spec" and "motors" in schema["$defs"]["Spec"]["properties"]


def test_usage_errors_exit_2():
    assert fmcc("check").returncode == 2
    result = fmcc("check", ROOT / "specs" / "missing.yaml")
    assert result.returncode == 2 and "cannot read" in result.stderr and "Traceback" not in result.stderr


def test_a_limit_that_finds_no_room_is_rejected(tmp_path):
    """Two position limits on the same row (e_B): with both active, no task
    function's place can take the second without losing the rank condition."""
    spec = ROOT / "tests" / "function_modes" / "specs" / "no_room.yaml"
    check = fmcc("check", spec)
    assert check.returncode == 1
    assert "carry: B_position + B_box: no function can make room for B_box" in check.stdout
    out = tmp_path / "out"
    result = fmcc("compile", spec, "-o", out)
    assert result.returncode == 1 and not out.exists()
    assert result.stderr.strip() == ("error: no function can make room for limit 'B_box' "
                                     "(exceptions B_position, B_box) in role 'carry'")
    assert "Traceback" not in result.stderr


def test_harness_drives_the_limit_into_its_bound(built):
    """``harness --drives``: the moving function carries B into its limit
    (Fig. 1(c)); the limit engages, displaces what the table says, and holds."""
    from fmcc.build import run_harness
    _, directory = built("two_robot_1d")
    run = run_harness(directory, "--drives")
    assert run.returncode == 0 and run.failed == 0 and run.passed == 3, run.stdout
    assert "PASS limit B_position driven into its bound: engaged in 1 of 1 roles" in run.stdout
    assert "PASS limit B_position held in every limit drive: " in run.stdout


@pytest.mark.parametrize("overrides, failing", [
    # a tolerance tighter than the drive's overshoot
    (["limits.0.tolerance=0.0001"], "worst excursion"),
    # a limit far out: the drive carries B 50 m, its ramp capped at DRIVE_LONGEST_RAMP,
    # so faster than its approach speed and too fast to hold it there
    (["limits.0.lower=-50.0", "limits.0.upper=50.0"], "worst excursion 0.225"),
])
def test_limit_drive_check_can_fail(tmp_path, overrides, failing):
    """The drive's checks are not vacuous: a limit that is not held within its
    tolerance fails ``harness --drives``."""
    from fmcc.codegen.write import write_directory
    from fmcc.schemes.function_modes.pipeline import generate_files
    from fmcc.build import build, run_harness
    directory = tmp_path / "generated"
    write_directory(generate_files(analyse(ROOT / "specs" / "two_robot_1d.yaml", overrides)), directory)
    build(directory)
    run = run_harness(directory, "--drives")
    assert run.returncode == 1 and run.failed >= 1, run.stdout
    line = next(l for l in run.stdout.splitlines() if "B_position driven into its bound" in l)
    assert line.startswith("FAIL") and failing in line, line


def _two_limit_spec(tmp_path):
    """two_robot_1d with a position limit on A as well as on B: with both
    robots at their bounds the pair displaces both task functions (issue 13,
    item 4)."""
    text = (ROOT / "specs" / "two_robot_1d.yaml").read_text()
    marker = "    tolerance: 0.005            # m past the bound the harness accepts\n"
    assert marker in text
    text = text.replace(marker, marker + "  - {name: A_position, kind: arm_position, target: x_A, lower: -0.5, "
                        "upper: 0.5, priority: 2, gains: {K_p: 600.0, K_v: 70.0}, tolerance: 0.01}\n", 1)
    path = tmp_path / "two_limits.yaml"
    path.write_text(text)
    return path


def test_a_pair_of_limits_may_displace_every_task_function(tmp_path):
    """The pair leaves no task function: check reports it (no IndexError),
    the generated C builds under the strict flags at every optimisation level
    (gcc once warned 'c[0] is used uninitialized') and agrees with the
    reference on states where both limits are active."""
    from fmcc.build import build, run_harness
    from fmcc.codegen.write import write_directory
    from fmcc.schemes.function_modes.pipeline import generate_files
    from fmcc.schemes.function_modes.verify.vectors import compare
    spec = _two_limit_spec(tmp_path)
    text = fmcc("check", str(spec))
    assert text.returncode == 0, text.stderr
    assert "B_position + A_position: B_position halts 'move', A_position halts 'grasp'; keeps no task function" \
        in text.stdout
    report = json.loads(fmcc("check", str(spec), "--json").stdout)
    pair = next(e for e in report["fallbacks"] if len(e["exceptions"]) == 2)
    assert pair["rank_ok"] and pair["kept"] == [] and sorted(pair["displaced"]) == ["grasp", "move"]
    analysed = analyse(spec)
    directory = tmp_path / "generated"
    write_directory(generate_files(analysed), directory)
    for level in ("-O0", "-O1", "-O3", "-O2"):
        (directory / "harness").unlink(missing_ok=True)   # make does not see CFLAGS change
        build(directory, extra_flags=(level,))
    run = run_harness(directory)
    assert run.returncode == 0 and run.failed == 0 and run.passed > 0, run.stdout[-2000:]
    result = compare(directory, analysed.ir, analysed.tuning, count=400, seed=11)
    assert result.max_relative_error <= 1e-9, result
    assert result.status_mismatches == 0 and result.displacement_mismatches == 0, result
