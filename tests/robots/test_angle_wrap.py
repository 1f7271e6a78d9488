"""Angles and their branch cut (issue 28, item 4; docs/robots.md, "Angles
and their branch cut"): an arm coordinate computed by atan2 has its branch
centred on its value in the middle of the limits' box, rounded to an eighth
of a turn, so that the cut is half a turn from there. ur5_wrist_pi's tool
yaw is pi/2 at the working pose and turns a whole turn over wrist_3's box of
+-pi: atan2's plain branch had its cut inside the box (wrist_3 = pi/2), and
wrist_3's drive passed its bound by 1.19 rad."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmcc.build import build, run_harness
from fmcc.codegen.write import write_directory
from fmcc.scheme import compile_files
from fmcc.schemes.function_modes.analysis.rank import evaluate_kinematics
from fmcc.schemes.function_modes.scheme import analyse
from fmcc.spec import expr

from conftest import ROOT

HERE = ROOT / "tests" / "robots" / "specs"
WRIST_PI = HERE / "ur5_wrist_pi.yaml"


def _centre(ir, name):
    """The branch centre c of coordinate ``name`` (None: a plain atan2 or
    no angle), from its AST c + atan2(...)."""
    node = ir.fk[ir.a_names.index(name)]
    if isinstance(node, expr.Binary) and node.op == "+" and isinstance(node.left, expr.Number):
        assert isinstance(node.right, expr.Call) and node.right.function == "atan2"
        return float(node.left.value)
    return None


@pytest.fixture(scope="module")
def wrist_pi():
    return analyse(WRIST_PI, depth=1)


def _yaw_over_wrist_3(analysed, angles):
    ir = analysed.ir
    f = [ir.functions[i].name for i in range(len(ir.functions))].index("tool_yaw")
    q = np.array(ir.nominal_q_r)
    values = []
    for angle in angles:
        q[5] = angle
        values.append(float(evaluate_kinematics(analysed.derived, q, ("x_F",))["x_F"].ravel()[f]))
    return np.array(values)


def test_the_yaw_branch_is_centred_on_the_middle_of_the_box(wrist_pi):
    ir = wrist_pi.ir
    assert _centre(ir, "yaw_A") == math.pi / 2      # its value at wrist_3 = 0, the box's middle
    assert _centre(ir, "roll_A") is None            # 0 there: the plain atan2
    assert _centre(ir, "pitch_A") is None           # atan2(., sqrt(.)): no reachable cut
    # over the whole box the yaw is continuous (the cut sits on the bounds) ...
    inside = np.linspace(-math.pi + 1e-6, math.pi - 1e-6, 721)
    yaw = _yaw_over_wrist_3(wrist_pi, inside)
    assert np.max(np.abs(np.diff(yaw))) < 0.01
    assert yaw.min() > math.pi / 2 - math.pi and yaw.max() <= math.pi / 2 + math.pi
    # ... and it is atan2's value wherever that lies on the branch
    assert yaw[360] == pytest.approx(math.pi / 2, abs=1e-9)
    # the cut: half a turn from the middle, just past each bound
    past = _yaw_over_wrist_3(wrist_pi, [math.pi - 1e-6, math.pi + 1e-6])
    assert past[0] - past[1] == pytest.approx(2 * math.pi, abs=1e-4)


def test_a_spec_whose_box_is_about_zero_keeps_the_plain_atan2():
    ir = analyse(ROOT / "specs" / "ur5_reach.yaml", depth=1).ir
    assert all(_centre(ir, n) is None for n in ("roll_A", "pitch_A", "yaw_A"))


def test_the_pandas_yaw_cut_leaves_joint_7s_box():
    """panda_reach: yaw = q7 − π/4 about the ready pose, so the plain cut was
    at q7 = −2.356, inside joint 7's URDF range ±2.8973; centred on −π/4
    (the value at q7 = 0) it is at q7 = ±π, outside."""
    ir = analyse(HERE / "panda_reach.yaml", depth=1).ir
    assert _centre(ir, "yaw_A") == -math.pi / 4


def test_the_wrist_drive_that_passed_its_bound_passes(tmp_path):
    directory = tmp_path / "generated"
    write_directory(compile_files(analyse(WRIST_PI)), directory)
    build(directory)
    run = run_harness(directory)
    assert run.returncode == 0 and run.failed == 0, run.stdout[-3000:]
    line = next(l for l in run.stdout.splitlines() if "limit wrist_3 driven into its bound" in l)
    assert line.startswith("PASS") and "highest priority displaced in 0" in line, line
    excursion = float(line.split("worst excursion ")[1].split()[0])
    assert 0 < excursion < 0.03, line      # it was 1.19 rad with the plain branch
