"""Robustness intervals of the whole loop (issue 29; analysis/robustness.py,
docs/stability.md "Robustness intervals")."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import ROOT, run_in_process
from fmcc.schemes.function_modes.analysis.closed_loop import LoopParts, sampled_loop

SPEC = ROOT / "specs" / "two_robot_1d.yaml"
NOMINAL_INERTIA = 0.5          # two_robot_1d's motors A and B (kg)


def _check(*settings: str):
    args = ["check", SPEC, "--json"]
    for setting in settings:
        args += ["--set", setting]
    return run_in_process(*args)


@pytest.fixture(scope="module")
def interval():
    result = _check()
    assert result.returncode == 0, result.stderr
    (carry,) = json.loads(result.stdout)["stability"]["robustness"]
    assert carry["role"] == "carry" and carry["plant_inertia_ratio"] == [0.8, 1.2]
    return carry


def test_the_inertia_interval_predicts_the_whole_loops_verdict(interval):
    """Both rotors at s·J_n: the whole-loop check passes just inside the
    interval's lower edge and refuses the spec just outside it."""
    low, high = interval["inertia_ratio"]
    assert 0.05 < low < 0.8 and high is None, interval
    for ratio, code in ((1.03 * low, 0), (0.97 * low, 1)):
        result = _check(f"simulation.plant.motors.A.inertia={ratio * NOMINAL_INERTIA}",
                        f"simulation.plant.motors.B.inertia={ratio * NOMINAL_INERTIA}")
        assert result.returncode == code, (ratio, result.stderr[-500:])
        if code:
            assert "whole closed loop" in result.stderr


def test_a_stronger_torque_constant_acts_as_a_lighter_rotor(interval):
    """The plant's K_t at s·K_tn: the torque constant's upper edge exists
    (a DOB loop overdriven), and the text says it on one line per role."""
    low, high = interval["torque_constant_ratio"]
    assert high is not None and 1.2 < high < 10
    text = run_in_process("check", SPEC).stdout
    assert "rotor inertia x[" in text and "torque constant x[" in text and "delay margin" in text


def test_the_torque_constant_interval_is_on_the_nominal_and_predicts_the_verdict(interval, tmp_path):
    """The interval is of the plant's K_t over the controller's K_tn, whatever
    torque constant the simulated plant has: with both plant motors at
    1.2 K_tn the same interval comes out, the plant's ratio beside it; and
    the whole-loop check passes just inside its upper edge and refuses the
    spec just outside it (the spec without its uncertainty box, whose
    inertia interval a K_t that strong narrows)."""
    high = interval["torque_constant_ratio"][1]
    result = _check("simulation.plant.motors.A.torque_constant=2.4", "simulation.plant.motors.B.torque_constant=2.4")
    assert result.returncode == 0, result.stderr[-500:]
    (carry,) = json.loads(result.stdout)["stability"]["robustness"]
    assert carry["plant_torque_constant_ratio"] == [1.2, 1.2]
    assert carry["torque_constant_ratio"][1] == pytest.approx(high, rel=0.01)
    assert interval["plant_torque_constant_ratio"] == [1.0, 1.0]
    text = SPEC.read_text()
    bare = tmp_path / SPEC.name
    bare.write_text(text[:text.index("\nuncertainty:")] + "\n")
    for ratio, code in ((0.97 * high, 0), (1.03 * high, 1)):
        result = run_in_process("check", bare, "--set", f"simulation.plant.motors.A.torque_constant={2.0 * ratio}",
                                "--set", f"simulation.plant.motors.B.torque_constant={2.0 * ratio}")
        assert result.returncode == code, (ratio, result.stderr[-500:])
        if code:
            assert "whole closed loop" in result.stderr
    text = run_in_process("check", SPEC, "--set", "simulation.plant.motors.A.torque_constant=2.4").stdout
    assert "(the simulated plant: x1 to 1.2), delay margin" in text
    # at the nominal torque constant only the inertia's ratio is annotated
    assert run_in_process("check", SPEC).stdout.count("(the simulated plant:") == 1


def test_the_drawn_torque_constant_is_on_the_nominal_one():
    """A draw's torque_constant factor f gives the plant f·K_tn: theta's
    factor is f·K_tn / K_t (the plant's K_t here 2.5 and 1.6 of 2.0)."""
    from fmcc.schemes import load
    from fmcc.schemes.function_modes.pipeline import resolve_loaded
    from fmcc.schemes.function_modes.verify.uncertainty import draw, torque_constant_scale
    from fmcc.schemes.function_modes.spec import Uncertainty
    ir = resolve_loaded(load(SPEC, ["simulation.plant.motors.A.torque_constant=2.5",
                                    "simulation.plant.motors.B.torque_constant=1.6"]))
    section = Uncertainty.model_validate({"torque_constant": {"uniform": [0.8, 1.2]}})
    scale = torque_constant_scale(ir, section)
    assert scale == pytest.approx([2.0 / 2.5, 2.0 / 1.6])
    drawn = draw(section, 2, seed=7, index=3)
    theta = [float(v) for v in drawn.harness_arguments(2, None, scale)[6:8]]
    assert theta == pytest.approx([f * k for f, k in zip(drawn.values["torque_constant"], scale)])
    assert all(0.8 <= f <= 1.2 for f in drawn.values["torque_constant"])
    # without the entry theta's factors are 1: the plant stays the simulation's
    assert torque_constant_scale(ir, None) == [1.0, 1.0]
    assert draw(None, 2, seed=7, index=3).harness_arguments(2)[6:8] == ["1.0", "1.0"]


def _one_motor_loop(k: float, c: float, T: float) -> LoopParts:
    """ẍ = I − c ẋ with I = −k x and no filters: s² + c s + k e^{−sτ}."""
    zero = np.zeros((3, 3))
    return LoopParts(np.zeros((1, 1)), np.array([[-c]]), np.array([[1.0]]), np.zeros((1, 3)),
                     np.array([[-k]]), zero, np.zeros((3, 1)), T, [0], "a test loop")


def _simulated_growth(k: float, c: float, T: float, delay: float, seconds: float = 2.0) -> float:
    """The growth rate (1/s) of the loop simulated with 200 substeps a
    sample and the current applied ``delay`` after its sample."""
    sub, steps = 200, int(seconds / T)
    x, commands, norms = np.array([1.0, 0.0]), [], []
    for n in range(steps):
        commands.append(-k * x[0])
        for j in range(sub):
            m = int(np.floor((n * T + j * T / sub - delay) / T + 1e-9))
            current = commands[m] if m >= 0 else 0.0
            x = x + T / sub * np.array([x[1], -c * x[1] + current])
        norms.append(np.hypot(x[0], x[1] / np.sqrt(k)))
    half = steps // 2
    return float(np.log(max(norms[half:]) / max(norms[:half])) / (seconds / 2))


@pytest.mark.parametrize("samples", [0.5, 1.0, 2.0, 2.6])
def test_the_delayed_loops_growth_is_the_simulated_one(samples):
    """sampled_loop's fractional delay (the hold split within the sample)
    against a fine simulation of the same loop: the same growth rate."""
    k, c, T = 4000.0, 2.0, 1e-3
    A = sampled_loop(_one_motor_loop(k, c, T), delay=samples * T)
    predicted = float(np.log(np.max(np.abs(np.linalg.eigvals(A)))) / T)
    assert predicted > 0.5
    assert _simulated_growth(k, c, T, samples * T) == pytest.approx(predicted, rel=0.1, abs=0.2)


def test_the_whole_loop_is_checked_where_the_path_goes_farthest():
    """ur5_press_slide: the slide carries the arm 5 cm from where the press
    comes to rest; check linearises there too (stable), within the limits."""
    result = run_in_process("check", ROOT / "specs" / "ur5_press_slide.yaml", "--json")
    assert result.returncode == 0, result.stderr
    stability = json.loads(result.stdout)["stability"]
    (rest,), (far,) = stability["closed_loop"], stability["path_loops"]
    assert far["role"] == "press" and far["stable"] and not far["rest_point"]["beyond_limits"]
    moved = np.abs(np.array(far["rest_point"]["q_r"]) - np.array(rest["rest_point"]["q_r"]))
    assert moved.max() > 0.01 and far["rest_point"]["time"] < rest["rest_point"]["time"]


def test_an_unstable_path_loop_is_one_located_line_at_its_role():
    """The error of a role unstable on its path names the time and the
    motors' angles there (a loop made unstable by hand: its growth rate)."""
    import dataclasses
    from conftest import fresh_analysis
    from fmcc.schemes.function_modes.analysis.closed_loop import path_loop_errors
    analysed = fresh_analysis(ROOT / "specs" / "ur5_press_slide.yaml")
    (loop,) = analysed.path_loops
    unstable = dataclasses.replace(loop, rate=12.5, frequency_hz=3.0)
    (error,) = path_loop_errors(analysed.ir, (unstable,))
    located = str(analysed.loaded.locate(error))
    assert "roles[0]" in located and "grows 12.5/s at 3 Hz" in located
    assert f"t = {loop.point.time:.4g} s" in located and "shoulder_lift_joint_A = " in located


def _with_uncertainty(tmp_path, spec, section: str):
    text = spec.read_text()
    if "\nuncertainty:" in text:
        text = text[:text.index("\nuncertainty:")] + "\n"
    path = tmp_path / spec.name
    path.write_text(text + section)
    return path, (text + section).splitlines().index(section.splitlines()[1]) + 1


@pytest.mark.parametrize("key, ratio, edge, words", [
    ("motor_inertia", "inertia_ratio", 0, "rotor inertia below {:.3g} J_n"),
    ("torque_constant", "torque_constant_ratio", 1, "torque constant above {:.3g} K_tn"),
])
def test_an_uncertainty_box_past_its_interval_is_refused_at_its_entry(tmp_path, interval, key, ratio, edge, words):
    """motor_inertia and torque_constant are factors on J_n and K_tn: a box
    reaching past the interval's edge (the inertia's lower, the torque
    constant's upper) is one located line at the entry, and check exits 1;
    one just inside it passes."""
    bound = interval[ratio][edge]

    def box(factor: float) -> str:
        ends = [f"{factor * bound:.3f}", "1.0"] if edge == 0 else ["1.0", f"{factor * bound:.3f}"]
        return f"uncertainty:\n  {key}: {{uniform: [{ends[0]}, {ends[1]}]}}\n"
    path, line = _with_uncertainty(tmp_path, SPEC, box(0.9 if edge == 0 else 1.1))
    result = run_in_process("check", path)
    assert result.returncode == 1
    (error,) = [e for e in result.stderr.splitlines() if f"uncertainty.{key}" in e]
    assert error.startswith(f"{path}:{line}:") and words.format(bound) in error
    inside = _with_uncertainty(tmp_path, SPEC, box(1.1 if edge == 0 else 0.9))
    assert run_in_process("check", inside[0]).returncode == 0


def test_a_delay_past_the_delay_margin_is_refused_at_its_entry(tmp_path):
    spec = ROOT / "specs" / "ur5_press_slide.yaml"     # delay margin 4.1 samples
    path, line = _with_uncertainty(tmp_path, spec, "uncertainty:\n  delay: {choice: [0, 6]}\n")
    result = run_in_process("check", path)
    assert result.returncode == 1
    (error,) = [e for e in result.stderr.splitlines() if "uncertainty.delay" in e]
    assert error.startswith(f"{path}:{line}:") and "reaches 6" in error


def test_the_drawn_inertia_is_on_the_nominal_inertia():
    """A draw's motor_inertia factor f gives the plant f·J_n: theta is
    f·J_n / J_plant (two_robot_1d's plant has A at 0.6 and B at 0.4 of 0.5)."""
    from conftest import fresh_analysis
    from fmcc.schemes.function_modes.verify.uncertainty import draw, inertia_scale
    analysed = fresh_analysis(SPEC)
    section = analysed.loaded.spec.uncertainty
    scale = inertia_scale(analysed.ir, section)
    assert scale == pytest.approx([0.5 / 0.6, 0.5 / 0.4])
    drawn = draw(section, 2, seed=7, index=3)
    theta = [float(v) for v in drawn.harness_arguments(2, scale)[:2]]
    assert theta == pytest.approx([f * k for f, k in zip(drawn.values["motor_inertia"], scale)])
    # without the entry the plant stays the simulation's: the nominal sample is the scenario
    assert inertia_scale(analysed.ir, None) == [1.0, 1.0]


def test_the_boxs_mixed_vertices_are_searched_arm_by_arm():
    """``check`` also judges the box's mixed vertices, each arm's rotors
    together at one end (analysis/robustness.py, unstable_mixed_vertex).
    two_robot_1d: every vertex of [0.8, 1.2] J_n is stable; with robot_B's
    rotor at 0.01 J_n and robot_A's at J_n the loop is not (nor the other
    way round), and the search names the first it tries, robot_B light.
    (No example's mixed vertex is worse than its uniform ones:
    docs/stability.md.)"""
    from fmcc.schemes.function_modes.analysis.closed_loop import loop_parts
    from fmcc.schemes.function_modes.analysis.robustness import _stable, motor_groups, unstable_mixed_vertex
    from conftest import fresh_analysis
    analysed = fresh_analysis(SPEC)
    ir, (loop,) = analysed.ir, analysed.closed_loops
    groups = motor_groups(ir, np.asarray(analysed.nominal["aTr"]).reshape(ir.M, ir.M))
    assert groups == (("robot_A", (0,)), ("robot_B", (1,)))
    search = lambda low, high: unstable_mixed_vertex(  # noqa: E731
        analysed._linearisation, loop.point, analysed._inertia_jacobians, groups, low, high)
    assert search(0.8, 1.2) is None
    assert search(0.01, 1.0) == ("robot_B",)
    parts = loop_parts(analysed._linearisation, loop.point)
    for ratio, stable in (([0.01, 1.0], False), ([1.0, 0.01], False), ([0.8, 1.2], True)):
        AP, AV, B = analysed._inertia_jacobians.at(loop.point, np.array(ratio), parts.keep)
        assert _stable(sampled_loop(parts, *parts.continuous(AP, AV, B)), parts.T) is stable
