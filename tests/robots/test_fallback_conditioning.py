"""The fallback's conditioning test at its default, 0.1 (issue 28;
docs/design-choices.md, "Linear algebra"): a limit takes only a slot its row
is well away from the other rows' span, so that the substitution never
commands a hundred times its error.

tests/robots/specs/ur5_speed_wrist_drive.yaml is a UR5 at rest with a
base-joint speed limit and a wrist_2 box. At 1e-2 its wrist_2 drive, which
tilts the tool 0.38 rad, displaced the tool's yaw (sine 0.014) instead of
its pitch (0.97): the arm whipped with its currents saturated and the base
ran 0.39 rad/s past its speed limit (`make test` 10 passed, 2 failed).
ur5_track_speed_wrists.yaml also needs a limit's release judged on the
solution without it, the others substituted (docs/design-choices.md,
"Performance limits"): before, its speed limit chattered 0.04 rad/s past."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import fresh_analysis

SPECS = Path(__file__).resolve().parent / "specs"
#: the joint angles where the wrist_2 drive engaged its bound (t = 1.29 s)
ENGAGED = np.array([0.0645635, -1.53563, 1.52477, -1.54393, -1.90532, 0.0714867])


@pytest.fixture(scope="module")
def analysed():
    return fresh_analysis(SPECS / "ur5_speed_wrist_drive.yaml")


def test_the_wrist_bound_displaces_the_pitch_not_the_yaw(analysed):
    from fmcc.schemes.function_modes.fallback.linalg import first_substitution
    from fmcc.schemes.function_modes.reference.step import ReferenceController
    ir = analysed.ir
    assert ir.fallback_tolerance == 0.1
    _, T_F, _, T_L, _ = ReferenceController(ir, analysed.tuning).kinematics(ENGAGED)
    role = ir.roles[0]
    rows = T_F[list(role.functions)]
    wrist_2 = next(l.index for l in ir.limits if l.name == "wrist_2")
    lowest_first = list(range(len(rows) - 1, -1, -1))
    name = lambda slot: ir.functions[role.functions[slot]].name
    assert name(first_substitution(rows, T_L[wrist_2], lowest_first, ir.fallback_tolerance)) == "tool_pitch"
    # the old default takes the ill-conditioned yaw there
    assert name(first_substitution(rows, T_L[wrist_2], lowest_first, 1e-2)) == "tool_yaw"


@pytest.mark.slow   # two UR5 builds and their drives
@pytest.mark.parametrize("name, counts", [("ur5_speed_wrist_drive", (12, 0)),
                                          ("ur5_pair_carry_vertical", (37, 0)),
                                          # and the release judged without the limit
                                          ("ur5_track_speed_wrists", (16, 0))])
def test_the_reproducers_pass_their_harness(name, counts, tmp_path):
    from fmcc.build import make, run_harness, strict_flags
    from fmcc.codegen.write import write_directory
    from fmcc.scheme import compile_files
    write_directory(compile_files(fresh_analysis(SPECS / f"{name}.yaml")), tmp_path)
    make(tmp_path, "harness", {"CC": "gcc", "CFLAGS": strict_flags(("-O2",))})
    run = run_harness(tmp_path)
    assert (run.passed, run.failed) == counts, run.stdout[-3000:]
