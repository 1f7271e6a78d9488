"""``fmcc replay``: a log through the generated step (docs/logs.md, "Replay").

A log that fmcc's own harness wrote replays bit for bit; a log with one
sample edited is reported at that sample, at its line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest


from conftest import ROOT, run_in_process

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
GRASP18 = ROOT / "specs" / "grasp18.yaml"


def run(*argv) -> tuple[int, str, str]:
    done = run_in_process(*argv)
    return done.returncode, done.stdout, done.stderr


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("replay")
    found = {}
    for suffix in ("csv", "h5"):
        path = folder / f"two_robot.{suffix}"
        code, _, err = run("simulate", TWO_ROBOT, "--log", path)
        assert code == 0, err
        found[suffix] = path
    return found


def replayed(spec, log, *extra) -> tuple[int, dict]:
    code, out, err = run("replay", spec, log, "--json", *extra)
    assert code in (0, 1), err
    return code, json.loads(out)


@pytest.mark.parametrize("suffix", ["csv", "h5"])
def test_a_harness_log_replays_bit_for_bit(logs, suffix):
    code, result = replayed(TWO_ROBOT, logs[suffix])
    assert code == 0
    assert result["samples"] == 35000 and result["mismatches"] == 0 and result["first_mismatch"] is None
    assert result["largest_difference"] == 0.0
    # what the step did: the scenario carries the load past B's limit
    limit = result["limits"][0]
    assert limit["name"] == "B_position" and limit["active_samples"] > 0 and limit["displaced"] == ["move"]


def test_the_harness_writes_the_same_log_itself(built, logs, tmp_path):
    """``./harness --log FILE``: the log a robot's controller would record
    (measured positions, commanded currents) written by the generated
    harness, byte for byte the one ``fmcc simulate --log`` converts from
    its trajectory."""
    import subprocess
    _, directory = built("two_robot_1d")
    log = tmp_path / "harness.csv"
    done = subprocess.run([str(directory / "harness"), "--log", str(log)], capture_output=True, text=True,
                          cwd=directory, timeout=120)
    assert done.returncode == 0 and done.stdout.rstrip().endswith(" passed, 0 failed"), done.stdout + done.stderr
    assert log.read_bytes() == logs["csv"].read_bytes()
    unwritable = subprocess.run([str(directory / "harness"), "--log", str(tmp_path / "no" / "such.csv")],
                                capture_output=True, text=True, cwd=directory, timeout=120)
    assert (unwritable.returncode, unwritable.stderr) == (2, f"cannot write {tmp_path / 'no' / 'such.csv'}\n")


@pytest.mark.parametrize("role", [float("nan"), 1e300, 0.5, -1.0])
def test_the_harness_refuses_a_role_out_of_range_once(built, tmp_path, role):
    """The C side of --replay on a row fmcc's reader would refuse (a role
    out of range, NaN, not whole): one line, exit 2. Before: a second,
    wrong "cannot read" line, and a NaN converted to int (undefined)."""
    import subprocess
    _, directory = built("two_robot_1d")
    given, out = tmp_path / "in.bin", tmp_path / "out"
    np.array([[0.0, 0.0, 0.0, 0.12], [1e-4, role, 0.0, 0.12]]).tofile(given)
    done = subprocess.run([str(directory / "harness"), "--replay", str(given), str(out)], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert done.stderr.startswith("sample 1: role ") and done.stderr.endswith(" out of range\n")


@pytest.mark.parametrize("column, change", [("I_A", 1e-9), ("q_B", 1e-7)])
def test_one_edited_sample_is_reported_at_its_line(logs, tmp_path, column, change):
    """A current edited: that sample alone differs. A position edited: the
    step's current at that sample differs first (and its observers carry
    the change on)."""
    lines = logs["csv"].read_text().split("\n")
    index = lines[0].split(",").index(column)
    line = 5002                             # sample 5000, t = 0.5 s
    fields = lines[line - 1].split(",")
    fields[index] = repr(float(fields[index]) + change)
    lines[line - 1] = ",".join(fields)
    edited = tmp_path / "edited.csv"
    edited.write_text("\n".join(lines))
    code, result = replayed(TWO_ROBOT, edited)
    assert code == 1
    first = result["first_mismatch"]
    assert first["sample"] == 5000 and first["line"] == line and first["t"] == 0.5
    if column == "I_A":
        assert result["mismatches"] == 1 and first["motor"] == "A"
        assert first["logged"] - first["replayed"] == pytest.approx(change, rel=1e-3)
    else:
        assert result["mismatches"] > 1
    code, out, _ = run("replay", TWO_ROBOT, edited)
    assert f"the first at {edited}:{line} (t = 0.5 s)" in out
    # within a tolerance above the edit, the current's edit is no mismatch
    if column == "I_A":
        assert replayed(TWO_ROBOT, edited, "--tolerance", "1e-6")[1]["mismatches"] == 0


def test_replay_csv_holds_the_steps_outputs(logs, tmp_path):
    out = tmp_path / "replayed.csv"
    code, _, err = run("replay", TWO_ROBOT, logs["csv"], "--csv", out)
    assert code == 0, err
    header = out.read_text().split("\n", 1)[0].split(",")
    assert header == ["t", "role", "status", "I_A", "I_B", "tau_dis_A", "tau_dis_B", "f_grasp", "f_move",
                      "active_B_position", "displaced_by_grasp", "displaced_by_move"]
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    logged = np.loadtxt(logs["csv"], delimiter=",", skiprows=1)
    assert np.array_equal(table[:, 3:5], logged[:, 4:6])
    # the limit displaces move whenever it is active, grasp never
    active = table[:, 9] != 0
    assert active.any() and np.all(table[active, 11] == 0) and np.all(table[:, 10] == -1)


def test_a_bad_tolerance_or_a_log_for_another_spec_is_one_line(logs):
    code, _, err = run("replay", TWO_ROBOT, logs["csv"], "--tolerance", "-1")
    assert code == 2 and err.count("\n") == 1 and "--tolerance" in err
    code, _, err = run("replay", GRASP18, logs["csv"])
    assert code == 2 and err.count("\n") == 1 and err.startswith(f"{logs['csv']}:1:")


@pytest.mark.slow
def test_grasp18s_four_roles_replay_bit_for_bit(tmp_path):
    log = tmp_path / "grasp18.csv"
    code, _, err = run("simulate", GRASP18, "--log", log)
    assert code in (0, 1), err
    code, result = replayed(GRASP18, log)
    assert code == 0 and result["mismatches"] == 0
    assert [r["samples"] for r in result["roles"]] == [3000, 3000, 3000, 3000]
