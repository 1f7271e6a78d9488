"""Margins at the plant input (issue 29; analysis/margins.py, the per-mode
loop broken at the plant's input in analysis/stability.py, docs/stability.md
"Margins at the plant input")."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import ROOT, run_in_process
from fmcc.schemes.function_modes.analysis.closed_loop import LoopParts, sampled_loop
from fmcc.schemes.function_modes.analysis.margins import input_margins, input_sensitivity

UR5_PAIR = ROOT / "specs" / "ur5_pair_carry.yaml"
TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"


def _one_motor_loop(k: float, c: float, T: float) -> LoopParts:
    """ẍ = I − c ẋ with I = −k x and no filters."""
    zero = np.zeros((3, 3))
    return LoopParts(np.zeros((1, 1)), np.array([[-c]]), np.array([[1.0]]), np.zeros((1, 3)),
                     np.array([[-k]]), zero, np.zeros((3, 1)), T, [0], "a test loop")


def _delay_margin_by_eigenvalues(parts: LoopParts) -> float:
    """The smallest delay (s) at which the loop's eigenvalues leave the unit circle."""
    low, high = 0.0, 20 * parts.T
    for _ in range(40):
        middle = (low + high) / 2
        stable = np.max(np.abs(np.linalg.eigvals(sampled_loop(parts, delay=middle)))) < 1
        low, high = (middle, high) if stable else (low, middle)
    return low


def test_one_motors_sensitivity_is_the_loops_and_its_delay_margin_the_eigenvalues():
    """On ẍ = −k x − c ẋ sampled at 1 ms: S = 1/(1 + L) of the discrete loop
    computed by hand, Ms its peak, and the delay margin read from the phase
    margin at crossover is where the delayed loop's eigenvalues leave the
    unit circle (the frequency reading and the time-domain search agree)."""
    k, c, T = 4000.0, 20.0, 1e-3
    parts = _one_motor_loop(k, c, T)
    omega = np.logspace(0, math.log10(math.pi / T * 0.99), 50)
    S = input_sensitivity(parts, omega)[:, 0, 0]
    # by hand: the plant's ZOH transfer P(z) from the current to x, the law −k
    import scipy.signal
    num, den = scipy.signal.cont2discrete(([1.0], [1.0, c, 0.0]), T, method="zoh")[:2]
    z = np.exp(1j * omega * T)
    P = np.polyval(np.ravel(num), z) / np.polyval(den, z)
    assert np.allclose(S, 1 / (1 + k * P), rtol=1e-6)
    margins = input_margins(parts, 0, ("x",))
    (motor,) = margins.motors
    assert motor.sensitivity_peak > 1.5
    assert motor.delay_margin_s == pytest.approx(_delay_margin_by_eigenvalues(parts), rel=0.03)
    # one motor: σ̄(S) is |S|
    assert margins.singular_peak == pytest.approx(motor.sensitivity_peak, rel=1e-9)


#: two_robot_1d's plant at nominal, without friction or the load's damping:
#: what the per-mode model assumes
NOMINAL_PLANT = ["simulation.plant.motors.A.inertia=0.5", "simulation.plant.motors.B.inertia=0.5",
                 "simulation.plant.motors.A.viscous=0", "simulation.plant.motors.B.viscous=0",
                 "simulation.plant.motors.A.coulomb=0", "simulation.plant.motors.B.coulomb=0",
                 "simulation.plant.springs[0].damping=0"]


@pytest.mark.parametrize("K_f", [2.0, 6.0])
def test_the_modes_sensitivity_peak_bounds_the_inertia_the_whole_loop_tolerates(K_f):
    """Ms at a mode's plant input guarantees any true/nominal inertia within
    1 ± 1/Ms (|1 + L| ≥ 1/Ms). On two_robot_1d at nominal, the whole loop's
    uniform inertia interval contains the interval the worst mode's Ms
    guarantees, and the force gain that raises Ms narrows both."""
    args = ["check", TWO_ROBOT, "--json", "--set", f"functions[0].gains.K_f={K_f}",
            "--set", "numerics.max_sensitivity=1000", "--set", "numerics.min_phase_margin_deg=0"]
    for setting in NOMINAL_PLANT:
        args += ["--set", setting]
    result = run_in_process(*args)
    report = json.loads(result.stdout)
    peaks = [s["sensitivity_peak"] for f in report["roles"][0]["functions"]
             for s in f["stability"]["situations"].values() if s["sensitivity_peak"]]
    Ms = max(peaks)
    (robust,) = report["stability"]["robustness"]
    low, high = robust["inertia_ratio"]
    low = 0.0 if low is None else low        # None: stable down to the search's end
    assert low <= 1 - 1 / Ms
    assert high is None or high >= 1 + 1 / Ms
    if K_f == 6.0:
        # the whole loop's edge is near the guarantee: Ms is not vacuous here
        assert Ms > 3 and low > 0.5 * (1 - 1 / Ms)


def test_a_force_loop_whose_sensitivity_peak_is_too_high_is_refused_at_its_gain():
    """The UR5 pair's squeeze at K_f 1.5, K_v 60: the RFOB takes an inertia error for
    a contact force, and Ms at the plant's input is 8; check refuses it at
    the gain with the largest K_f that keeps Ms under 2, and accepts it when
    the spec raises numerics.max_sensitivity."""
    squeeze = ["--set", "functions[0].gains.K_f=1.5", "--set", "functions[0].gains.K_v=60"]
    result = run_in_process("check", UR5_PAIR, *squeeze)
    assert result.returncode == 1
    (line,) = [l for l in result.stderr.splitlines() if "sensitivity peak" in l]
    assert "functions[0].gains.K_f: the mode of 'squeeze'" in line
    assert "above numerics.max_sensitivity = 2" in line and "the largest K_f that keeps the margins is" in line
    largest = float(line.split("the largest K_f that keeps the margins is ")[1].split()[0])
    assert 0.3 <= largest < 1.5
    allowed = run_in_process("check", UR5_PAIR, *squeeze, "--set", "numerics.max_sensitivity=10")
    assert allowed.returncode == 0, allowed.stderr


def test_check_reports_the_margins_at_the_motor_currents():
    result = run_in_process("check", TWO_ROBOT, "--json")
    assert result.returncode == 0, result.stderr
    (robust,) = json.loads(result.stdout)["stability"]["robustness"]
    inputs = robust["motor_inputs"]
    assert [m["motor"] for m in inputs["motors"]] == ["A", "B"]
    assert inputs["singular_sensitivity_peak"] >= max(m["sensitivity_peak"] for m in inputs["motors"]) - 1e-3
    low, high = inputs["disk_gain_range"]
    alpha = 1 / inputs["singular_sensitivity_peak"]
    assert low == pytest.approx(1 / (1 + alpha), rel=1e-3) and high == pytest.approx(1 / (1 - alpha), rel=1e-3)
    text = run_in_process("check", TWO_ROBOT).stdout
    assert "margins of each role's whole loop at the motors' currents" in text and "sigma(S)" in text
