"""Verdicts along the scenario's path (issue 28, items 5–6;
docs/design-choices.md, "Verdicts along the path"): σ_min and the fallback
table are judged where the robot will be, the run-time exception procedure
is compared with the table there, and σ_min failures are located lines on
stderr."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from conftest import ROOT, run_in_process
from fmcc.schemes.function_modes.scheme import analyse

ROBOTS = ROOT / "tests" / "robots" / "specs"
LOCATED = re.compile(r"^[^:\n]+:\d+:\d+: [^:\n]+: ")


@pytest.mark.parametrize("spec", [ROOT / "specs" / "two_robot_1d.yaml", ROBOTS / "panda_reach.yaml"],
                         ids=["two_robot_1d", "panda_reach"])
def test_the_fallback_table_agrees_with_the_run_time_along_the_path(spec):
    result = run_in_process("check", spec, "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    agreement = report["path_agreement"]
    assert agreement["samples"] > 0
    assert agreement["entries_checked"] >= agreement["samples"]
    assert agreement["mismatches"] == 0 and agreement["mismatched"] == []
    for role in report["roles"]:
        path = role["path"]
        assert path["samples"] == path["solved"] > 0
        assert path["ok"] and path["sigma_min"] >= path["threshold"]
        assert len(path["worst_configuration"]) == report["M"]
    text = run_in_process("check", spec).stdout
    assert (f"{agreement['entries_checked']} entries checked, 0 mismatches" in text), text


def test_a_decision_that_changes_along_the_path_is_reported_with_its_time():
    """Constructed: a path through the nominal configuration and then a
    configuration where the table found the shoulder limit halting another
    function; the change is reported at the second sample's time."""
    from fmcc.schemes.function_modes.analysis.path import PathSample
    from fmcc.schemes.function_modes.analysis.table import RuntimeAnswers, path_agreement
    analysed = analyse(ROBOTS / "panda_reach.yaml")
    entry = next(e for e in analysed.fallbacks if e.exceptions == ("shoulder",))
    names, q_v = entry.alternatives[0]
    assert names != entry.displaced
    nominal = tuple(analysed.ir.nominal_q_v)
    path = (PathSample(0, 0.25, nominal, nominal, True), PathSample(0, 0.75, q_v, q_v, True),
            PathSample(0, 1.25, q_v, q_v, True))
    runtime = RuntimeAnswers(analysed.derived)
    agreement = path_agreement(analysed.derived, (entry,), path, runtime)
    assert agreement.checked == 3 and agreement.samples == 3
    assert agreement.mismatches == ()            # the table lists both answers
    (before, change), = agreement.changes
    assert before == entry.displaced and change.displaced == names
    assert change.time == 0.75 and change.q_v == q_v and change.exceptions == ("shoulder",)


def test_a_sigma_min_failure_is_one_located_stderr_line_with_the_worst_configuration():
    spec = ROBOTS / "panda_reach.yaml"
    result = run_in_process("check", spec, "--set", "numerics.min_sigma=0.5")
    assert result.returncode == 1
    lines = [line for line in result.stderr.splitlines() if "sigma_min" in line]
    assert len(lines) == 1, result.stderr
    line, = lines
    assert LOCATED.match(line), line
    assert "role 'reach'" in line and "along the scenario's path, at t = " in line
    assert "over the limited joints' box" in line
    # the worst configuration's joint values
    assert all(f"panda_joint{k}_A = " in line for k in range(1, 8)), line


def test_a_sigma_min_failure_is_located_at_min_sigma_where_the_spec_sets_it(tmp_path):
    spec = tmp_path / "panda_reach.yaml"
    text = (ROBOTS / "panda_reach.yaml").read_text()   # package:// resolves from anywhere
    spec.write_text(text + "numerics: {min_sigma: 0.5}\n")
    result = run_in_process("check", spec)
    assert result.returncode == 1
    line, = [line for line in result.stderr.splitlines() if "sigma_min" in line]
    n = len(text.splitlines()) + 1
    assert line.startswith(f"{spec}:{n}:") and ": numerics.min_sigma: " in line, line


def test_a_swivel_angle_is_the_redundancy_of_a_seven_joint_arm():
    """tests/robots/specs/panda_swivel.yaml: the elbow's swivel angle, over
    the chain links' origins, passes with min_sigma as it is where joint 3
    as the redundancy fails over the same box."""
    spec = ROBOTS / "panda_swivel.yaml"
    result = run_in_process("check", spec, "--json")
    assert result.returncode == 0, result.stderr
    role, = json.loads(result.stdout)["roles"]
    assert role["workspace"]["threshold"] == 0.01
    assert role["workspace"]["worst_sigma_min"] > 0.03 and role["path"]["sigma_min"] > 0.1
    joint3 = run_in_process("check", ROBOTS / "panda_reach.yaml",
                            *(a for k, w in ((2, 1.5), (3, 1.5)) for a in
                              ("--set", f"limits[{k}].lower={-w}", "--set", f"limits[{k}].upper={w}")))
    assert joint3.returncode == 1
    assert "over the limited joints' box" in joint3.stderr, joint3.stderr


def test_the_table_made_in_parts_by_role_is_the_whole_table(analysed_spec):
    """The analysis makes the table in two halves of the roles, each beside
    the rest (fmcc.parallel): the entries and the agreement along the path
    are those of the table made whole, in the same order. ur5_pair_carry:
    two roles, a path, and changes of answer along it (10)."""
    from fmcc.schemes.function_modes.analysis.table import (RuntimeAnswers, fallback_table, merged_agreement,
                                                            path_agreement)
    from fmcc.schemes.function_modes.pipeline import table_path
    analysed = analysed_spec("ur5_pair_carry")
    assert len(analysed.table) == 2 == len(analysed.ir.roles)
    path = table_path(analysed.ir, analysed.path, 2)
    runtime = RuntimeAnswers(analysed.derived)
    whole = tuple(fallback_table(analysed.derived, 2, path=path, runtime=runtime))
    assert analysed.fallbacks == whole
    assert {e.role for e in whole} == {r.name for r in analysed.ir.roles}
    assert analysed.path_agreement == path_agreement(analysed.derived, whole, path, runtime)
    assert analysed.path_agreement.checked > 0 and analysed.path_agreement.changes
    # each role's changes come back in the parts' order
    parts = [path_agreement(analysed.derived, tuple(e for e in whole if e.role == role.name), path, runtime)
             for role in analysed.ir.roles]
    assert merged_agreement(parts) == path_agreement(analysed.derived, whole, path, runtime)
