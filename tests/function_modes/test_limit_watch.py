"""Every limit watched in every run (issue 28): a limit drive checks every
limit, not only the one it drives; a FAIL line says where (the run, the time,
the excursion, the function displaced); a fallback mismatch names the
table's function and the run time's; ``harness --help`` runs nothing."""

from __future__ import annotations

import re
import subprocess

import pytest

from fmcc.build import build, run_harness
from fmcc.codegen.write import write_directory
from fmcc.scheme import compile_files
from fmcc.schemes.function_modes.scheme import analyse
from fmcc.schemes.function_modes.verify.campaign import parse_output

from conftest import ROOT, run_in_process

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"


def _speed_limited_spec(tmp_path):
    """two_robot_1d with B's bound moved out to 1 m (tolerance 5 cm, so that
    its drive approaches at 1.8 m/s) and a speed limit on A at 0.45 m/s with
    no more than 1e-4 m/s past it: the scenario (at most 0.41 m/s, in the
    grasp's first squeeze) never reaches the speed, B's drive does, and the
    speed limit, which has no drive of its own (the function it displaces is
    a position function), overshoots it there."""
    text = TWO_ROBOT.read_text()
    limit = """    upper: 0.25
    priority: 1
    gains: {K_p: 600.0, K_v: 70.0}
    tolerance: 0.005            # m past the bound the harness accepts
"""
    assert limit in text and "  engaged_limits: [B_position]\n" in text
    text = text.replace(limit, """    upper: 1.0
    priority: 1
    gains: {K_p: 600.0, K_v: 70.0}
    tolerance: 0.05
  - {name: A_speed, kind: motor_velocity, target: A, lower: -0.45, upper: 0.45, priority: 2,
     gains: {K_v: 100.0}, tolerance: 0.0001}
""")
    text = text.replace("  engaged_limits: [B_position]\n", "")
    path = tmp_path / "two_robot_speed.yaml"
    path.write_text(text)
    return path


def _built(tmp_path, spec, overrides=()):
    directory = tmp_path / "generated"
    write_directory(compile_files(analyse(spec, list(overrides))), directory)
    build(directory)
    return directory


def _line(run, text):
    (line,) = [l for l in run.stdout.splitlines() if text in l]
    return line


@pytest.fixture(scope="module")
def speed_limited(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("speed_limited")
    return _built(tmp_path, _speed_limited_spec(tmp_path))


def test_a_limit_passed_in_another_limits_drive_fails_the_run(speed_limited):
    """A_speed stays within its bound in the scenario and has no drive of its
    own; in B_position's drive it goes past its tolerance, and the run fails
    with a line that names the drive, the time, the excursion and the
    function A_speed displaced."""
    scenario = run_harness(speed_limited, "--scenario")
    assert scenario.returncode == 0 and scenario.failed == 0, scenario.stdout
    assert _line(scenario, "limit A_speed held:") == \
        "PASS limit A_speed held: worst excursion 0 beyond its bound, tolerance 0.0001"
    run = run_harness(speed_limited)
    assert run.returncode == 1 and run.failed == 1, run.stdout
    line = _line(run, "limit A_speed held in every limit drive")
    assert re.fullmatch(r"FAIL limit A_speed held in every limit drive: worst excursion (\S+) beyond its bound, "
                        r"tolerance 0\.0001, in the drive of limit B_position, \S+ s into it, at t = \S+ s "
                        r"in role carry, displacing move; past its tolerance in 1 of 1 drives", line), line
    assert float(line.split("worst excursion ")[1].split()[0]) > 1e-4
    # the driven limit itself holds, and its own line is as it was
    assert _line(run, "limit B_position driven into its bound").startswith("PASS"), run.stdout
    assert _line(run, "limit B_position held in every limit drive").startswith("PASS"), run.stdout
    # fmcc verify's parser reads the line as one check (its detail holds no ': ')
    checks = parse_output(run.stdout, run.returncode)["checks"]
    assert checks["limit A_speed held in every limit drive"] is False
    assert checks["limit B_position held in every limit drive"] is True


def test_a_fallback_mismatch_names_the_table_and_the_run_time(tmp_path):
    """The table's answer for B_position edited to 'grasp' (slot 0) in the
    generated harness.c: the run time displaces 'move', and the FAIL line
    says both, with when and in which role."""
    directory = _built(tmp_path, TWO_ROBOT)
    source = (directory / "harness.c").read_text()
    table = "const int expected_slot[FMCC_ALLOC(EXPECTED)][L_ALLOC] = {\n    { 1 },\n};"
    assert table in source
    (directory / "harness.c").write_text(source.replace(table, table.replace("{ 1 }", "{ 0 }")))
    build(directory)
    run = run_harness(directory, "--scenario")
    assert run.returncode == 1, run.stdout
    line = _line(run, "run-time fallback matches the compile-time table")
    assert re.fullmatch(r"FAIL run-time fallback matches the compile-time table: \d+ mismatches in \d+ steps "
                        r"with limits active, the first at t = \S+ s in role carry, limit B_position displaced "
                        r"move, the table says grasp", line), line
    drives = run_harness(directory, "--drives")
    line = _line(drives, "limit B_position driven into its bound")
    assert line.startswith("FAIL") and "limit B_position displaced move, the table says grasp, " in line, line
    # every step with the limit active is off the edited table, counted once
    mismatches, checked, marginal = map(int, re.search(
        r"(\d+) fallback mismatches in (\d+) steps \(and (\d+) marginal", line).groups())
    assert mismatches > 0 and mismatches + marginal == checked, line


def test_the_scenario_line_says_where_a_limit_was_worst(tmp_path):
    """'limit NAME held' keeps its start (fmcc verify reads the excursion from
    it) and says when, in which role and displacing what it was worst."""
    directory = _built(tmp_path, TWO_ROBOT, ["limits.0.tolerance=0.0001"])
    run = run_harness(directory, "--scenario")
    line = _line(run, "limit B_position held:")
    assert re.fullmatch(r"FAIL limit B_position held: worst excursion 0\.00228 beyond its bound, tolerance "
                        r"0\.0001, at t = 1\.367 s in role carry, displacing move", line), line
    assert parse_output(run.stdout, run.returncode)["figures"]["excursion: B_position"] == 0.00228


def test_simulate_fails_on_a_limit_past_its_tolerance():
    """fmcc simulate's verdict: a limit past its tolerance in the scenario fails
    the run (exit 1) with a FAIL line, as the harness's 'limit NAME held' does."""
    run = run_in_process("simulate", TWO_ROBOT, "--set", "limits.0.tolerance=0.0001")
    assert run.returncode == 1, run.stdout + run.stderr
    assert ("FAIL limit B_position held: worst excursion 0.00228 beyond its bound, tolerance 0.0001, "
            "at t = 1.367 s in role carry, displacing move") in run.stdout, run.stdout
    passing = run_in_process("simulate", TWO_ROBOT, "--json")
    assert passing.returncode == 0, passing.stdout + passing.stderr
    assert "FAIL" not in passing.stdout


def _ran(stdout: str) -> bool:
    """Whether the output holds a verdict: a check's line or the closing count."""
    return re.search(r"^(PASS |FAIL |\d+ passed, \d+ failed$)", stdout, re.MULTILINE) is not None


@pytest.mark.parametrize("spec", ["two_robot_1d", "planar3_fig3a"])
def test_help_prints_the_usage_and_runs_nothing(built, spec):
    """``--help`` and ``-h`` print the usage and exit 0; an unknown option, or a
    known one without its argument, prints it to stderr and exits 2: neither
    runs the scenario (no verdict line)."""
    _, directory = built(spec)
    harness = str(directory / "harness")
    for option in ("--help", "-h"):
        done = subprocess.run([harness, option], capture_output=True, text=True, timeout=30)
        assert done.returncode == 0 and done.stdout.startswith("usage: harness"), done
        assert "--trajectory FILE" in done.stdout and not _ran(done.stdout), done.stdout
    for wrong in (["--bogus"], ["--trajectory"], ["--repeat"], ["extra"]):
        done = subprocess.run([harness, *wrong], capture_output=True, text=True, timeout=30)
        assert done.returncode == 2 and done.stdout == "", (wrong, done)
        assert "unknown option or wrong arguments" in done.stderr and "usage: harness" in done.stderr, done
