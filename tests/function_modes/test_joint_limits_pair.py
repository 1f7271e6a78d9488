"""A position and a velocity limit on one joint (issue 28, item 7): engaged
together they share one slot, held by the position limit, at the compile
time table and in the generated step alike (docs/design-choices.md, "A
position and a velocity limit on one joint"). Until then both limits of a
joint were refused ("no function can make room"), so URDF ``velocity: true``
was unusable."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fmcc.build import build, run_harness
from fmcc.codegen.write import write_directory
from fmcc.scheme import compile_files
from fmcc.schemes.function_modes.fallback.search import run_fallback
from fmcc.schemes.function_modes.scheme import analyse
from fmcc.schemes.function_modes.verify.vectors import compare

from conftest import ROOT, run_in_process

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
PANDA = ROOT / "tests" / "robots" / "specs" / "panda_reach.yaml"
NO_ROOM = ROOT / "tests" / "function_modes" / "specs" / "no_room.yaml"


def _pair_spec(tmp_path, speed_priority: int = 2):
    """two_robot_1d with a speed limit of ±0.15 m/s on B beside B_position
    (x_B: B, so both rows are e_B), the load carried out and back at
    0.1 m/s: the scenario stays below the speed, B_position's drive, at its
    approach speed 0.21 m/s, does not."""
    text = TWO_ROBOT.read_text()
    limit = "    tolerance: 0.005            # m past the bound the harness accepts\n"
    move = "    move: 0.06 + 0.2*min(max(t - 0.5, 0), 1) - 0.2*min(max(t - 2.2, 0), 1)\n"
    assert limit in text and move in text and "  duration: 3.5\n" in text
    priority = "    priority: 1\n"
    text = text.replace(priority, f"    priority: {3 - speed_priority}\n")
    text = text.replace(limit, limit + f"""  - {{name: B_speed, kind: motor_velocity, target: B, lower: -0.15, upper: 0.15,
     priority: {speed_priority}, gains: {{K_v: 100.0}}, tolerance: 0.01}}
""")
    text = text.replace(move, "    move: 0.06 + 0.1*min(max(t - 0.5, 0), 2) - 0.1*min(max(t - 2.7, 0), 2)\n")
    text = text.replace("  duration: 3.5\n", "  duration: 5.0\n")
    path = tmp_path / f"two_robot_pair_{speed_priority}.yaml"
    path.write_text(text)
    return path


def _panda_spec(tmp_path):
    """panda_reach with the URDF's velocity limits on (13 limits)."""
    text = PANDA.read_text()
    old = "limits: {exclude: [panda_joint1_position], tolerance: 0.03,"
    assert old in text
    path = tmp_path / "panda_velocity.yaml"
    path.write_text(text.replace(old, "limits: {exclude: [panda_joint1_position], velocity: true, tolerance: 0.03,"))
    return path


def _line(run, text):
    (line,) = [l for l in run.stdout.splitlines() if text in l]
    return line


# the procedure itself (fallback/search.py), on two functions' rows

ROWS = [np.array([1.0, -1.0]), np.array([0.5, 0.5])]   # grasp, move
E_B = np.array([0.0, 1.0])


@pytest.mark.parametrize("held_by, position", [
    ((-1, 0), 0),    # the position limit first (B_position 1, B_speed 2)
    ((1, -1), 1),    # the velocity limit first: its turn, the position's row and hold
])
def test_the_pair_takes_one_slot_with_the_position_limits_hold(held_by, position):
    limits = (0, 1)
    result = run_fallback(ROWS, [E_B, E_B], limits,
                          full_rank=lambda rows, slot: abs(np.linalg.det(np.array(rows))) > 1e-12,
                          held_by=held_by)
    assert result.ok
    assert [(s.limit, s.slot, s.holder) for s in result.substitutions] == [
        (0, 1, position), (1, 1, position)]
    # without the pairing the second finds no room, as before issue 28
    before = run_fallback(ROWS, [E_B, E_B], limits,
                          full_rank=lambda rows, slot: abs(np.linalg.det(np.array(rows))) > 1e-12)
    assert before.failed_limits == (1,)


def test_a_velocity_limit_alone_keeps_its_own_row():
    result = run_fallback(ROWS, [E_B], (1,), held_by=(-1, 0),
                          full_rank=lambda rows, slot: abs(np.linalg.det(np.array(rows))) > 1e-12)
    assert [(s.limit, s.slot, s.holder) for s in result.substitutions] == [(1, 1, 1)]


def test_which_limits_are_paired(tmp_path):
    ir = analyse(_pair_spec(tmp_path)).ir
    assert [(l.name, l.held_by) for l in ir.limits] == [("B_position", -1), ("B_speed", 0)]
    # a twin drive's sum or an arm coordinate not linear in one motor is not
    # one motor's: grasp18's speed limits stay unpaired
    grasp18 = analyse(ROOT / "specs" / "grasp18.yaml", depth=1).ir
    assert all(l.held_by == -1 for l in grasp18.limits)


@pytest.mark.parametrize("speed_priority", [2, 1])
def test_check_accepts_the_pair_and_says_who_holds_it(tmp_path, speed_priority):
    spec = _pair_spec(tmp_path, speed_priority)
    result = run_in_process("check", spec)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "B_speed is held by B_position's hold" in result.stdout
    report = json.loads(run_in_process("check", spec, "--json").stdout)
    (pair,) = [e for e in report["fallbacks"] if len(e["exceptions"]) == 2]
    assert pair["rank_ok"] and pair["displaced"] == ["move", "move"] and pair["kept"] == ["grasp"]
    assert pair["held_by"] == {"B_speed": "B_position"}
    assert {l["name"]: l.get("held_by") for l in report["limits"]} == {"B_position": None,
                                                                       "B_speed": "B_position"}


def test_two_position_limits_on_one_row_are_still_refused_in_one_message(tmp_path):
    """no_room's second limit is a position limit on B (not paired): still
    refused; with the role written twice the error says so once."""
    text = NO_ROOM.read_text()
    role = "  - name: carry\n    functions: {grasp: 1, move: 2}\n"
    assert role in text
    spec = tmp_path / "no_room_twice.yaml"
    spec.write_text(text.replace(role, role + "  - name: carry_again\n    functions: {grasp: 1, move: 2}\n"))
    result = run_in_process("compile", spec, "-o", tmp_path / "out")
    assert result.returncode == 1
    assert result.stderr.strip() == ("error: no function can make room for limit 'B_box' (exceptions "
                                     "B_position, B_box) in roles 'carry', 'carry_again'")


@pytest.fixture(scope="module")
def pair_built(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("pair")
    analysed = analyse(_pair_spec(tmp_path))
    directory = tmp_path / "generated"
    write_directory(compile_files(analysed), directory)
    build(directory)
    return analysed, directory


def test_make_test_passes_and_the_speed_limit_engages_in_a_drive(pair_built):
    _, directory = pair_built
    run = run_harness(directory)
    assert run.returncode == 0 and run.failed == 0 and run.passed == 12, run.stdout
    assert "0 mismatches in" in _line(run, "run-time fallback matches the compile-time table")
    line = _line(run, "limit B_speed held in every limit drive")
    # past its bound (engaged) in B_position's drive, and within its tolerance
    assert line.startswith("PASS") and "in the drive of limit B_position" in line, line
    assert float(line.split("worst excursion ")[1].split()[0]) > 0, line
    assert "0 fallback mismatches" in _line(run, "limit B_position driven into its bound")


def test_the_generated_step_agrees_with_the_reference_on_the_pair(pair_built):
    """Random states, a quarter of them with both limits engaged: the same
    displacements (displaced_by names the position limit) and outputs."""
    analysed, directory = pair_built
    result = compare(directory, analysed.ir, analysed.tuning, count=400, seed=28)
    assert result.max_relative_error <= 1e-9, result
    assert result.status_mismatches == 0 and result.displacement_mismatches == 0, result


def test_panda_with_urdf_velocity_limits_checks_and_passes_make_test(tmp_path):
    spec = _panda_spec(tmp_path)
    check = run_in_process("check", spec)
    assert check.returncode == 0, check.stdout[-3000:] + check.stderr
    assert check.stdout.count("is held by") == 6     # joints 2-7: a position limit and a velocity limit
    directory = tmp_path / "generated"
    write_directory(compile_files(analyse(spec)), directory)
    build(directory)
    run = run_harness(directory)
    assert run.returncode == 0 and run.failed == 0, run.stdout[-3000:]
    assert "PASS run-time fallback matches the compile-time table: 0 mismatches" in run.stdout
