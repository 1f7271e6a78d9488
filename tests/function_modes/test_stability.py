"""The per-mode discrete-time analysis (issue 15; docs/stability.md): the
model against the generated C's equations, what check reports and refuses,
the contact stiffness from the plant, and gains from bandwidth."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import run_in_process

ROOT = Path(__file__).resolve().parents[2]
TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
BANDWIDTH = ROOT / "tests" / "function_modes" / "specs" / "two_robot_bandwidth.yaml"


def _literal_growth(T, K_p, K_v, G_v, G_dis, dob, steps=2000) -> float:
    """|x| after ``steps`` samples over |x| at the start, iterating the
    generated C's equations literally (fmcc_observers.h, the position law,
    the exact hold of the acceleration on a unit double integrator)."""
    a_v = -math.expm1(-G_v * T)
    a_d = -math.expm1(-G_dis * T)
    g_v, g_d = a_v / T, a_d / T
    x, v, z, w = 1e-6, 0.0, 1e-6, 0.0
    peak_late = 0.0
    for k in range(steps):
        dq = g_v * (x - z)
        tau_dis = w - g_d * dq
        accel = -K_p * x - K_v * dq + (tau_dis if dob else 0.0)
        w += a_d * (accel + g_d * dq - w)
        z += a_v * (x - z)
        x, v = x + T * v + T * T / 2 * accel, v + T * accel
        if k >= steps - 100:
            peak_late = max(peak_late, abs(x))
    return peak_late / 1e-6


@pytest.mark.parametrize("T", [0.002, 0.008, 0.0095, 0.012])
@pytest.mark.parametrize("dob", [True, False])
def test_the_mode_loop_is_the_generated_c_loop(T, dob):
    """The analysis' closed-loop matrix has a spectral radius > 1 exactly
    where the C's equations, iterated, grow: the model is the code's."""
    from fmcc.schemes.function_modes.analysis.stability import ModeLoop
    from fmcc.schemes.function_modes.derive.discrete import Stage
    v, d, f = Stage.of(2000.0, T), Stage.of(500.0, T), Stage.of(200.0, T)
    loop = ModeLoop(T, 600.0, 70.0, 0.0, 1.0, 0.0, v.a, v.gain, d.a, d.gain, f.a, f.gain, dob)
    radius = max(abs(np.linalg.eigvals(loop.closed_loop())))
    growth = _literal_growth(T, 600.0, 70.0, 2000.0, 500.0, dob)
    assert abs(radius - 1) > 1e-3, "too close to the boundary to tell"
    assert (radius > 1) == (growth > 1), (radius, growth)


def test_check_reports_every_mode_with_the_documented_keys():
    result = run_in_process("check", TWO_ROBOT, "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    modes = [f["stability"] for role in report["roles"] for f in role["functions"]]
    modes += [l["stability"] for l in report["limits"]]
    assert len(modes) == 3
    for mode in modes:
        assert {"stable", "poles", "damping", "bandwidth_hz", "gain_margin_db",
                "phase_margin_deg"} <= set(mode)
        assert mode["stable"] and mode["ok"]
        assert all(math.hypot(*p) < 1 for p in mode["poles"])
    sampling = report["stability"]
    assert sampling["nyquist_hz"] == pytest.approx(5000.0)
    assert sampling["errors"] == []


def test_the_contact_stiffness_is_the_plants_spring_on_the_mode():
    """two_robot_1d's load spring (2000 N/m on x_B − x_A) is all the grasp
    mode x_A − x_B feels: the projection gives 2000; move, the common mode,
    is position controlled and analysed in free space only."""
    report = json.loads(run_in_process("check", TWO_ROBOT, "--json").stdout)
    grasp, move = report["roles"][0]["functions"]
    assert grasp["stability"]["contact_stiffness"] == pytest.approx(2000.0)
    assert set(grasp["stability"]["situations"]) == {"free", "contact"}
    assert set(move["stability"]["situations"]) == {"free"}


#: at 12 ms no gain of move's brings its plant-input sensitivity under 2 (the
#: DOB's own loop at that rate); these tests are about stability and margins at u
ANY_SENSITIVITY = ("--set", "numerics.max_sensitivity=1000")


def test_an_unstable_sample_time_is_exit_1_at_the_gain_with_the_largest_stable_value(tmp_path):
    result = run_in_process("check", TWO_ROBOT, "--set", "sample_time=0.012", *ANY_SENSITIVITY)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    move = next(line for line in lines if "'move'" in line)
    # located at one of move's gains (line 31 of the spec), with the value that passes
    assert move.startswith(f"{TWO_ROBOT}:33:")
    gain = move.split("functions[1].gains.")[1].split(":")[0]
    assert gain in ("K_p", "K_v")
    assert f"functions[1].gains.{gain}: the mode of 'move' (position) in role 'carry' is unstable" in move
    largest = float(move.split(f"the largest {gain} that keeps the margins is ")[1].split(" ")[0])
    given = {"K_p": 600.0, "K_v": 70.0}[gain]
    assert 0 < largest < given
    # and that value does pass, with the margins
    again = run_in_process("check", TWO_ROBOT, "--set", "sample_time=0.012", *ANY_SENSITIVITY,
                           "--set", f"functions[1].gains.{gain}={largest * 0.999}", "--json")
    move_now = json.loads(again.stdout)["roles"][0]["functions"][1]["stability"]
    assert move_now["ok"], move_now
    assert "UNSTABLE" in result.stdout


def test_compile_refuses_a_controller_that_would_not_work(tmp_path):
    out = tmp_path / "out"
    result = run_in_process("compile", TWO_ROBOT, "--set", "sample_time=0.012", *ANY_SENSITIVITY, "-o", out)
    assert result.returncode == 1
    assert "functions[1].gains.K_" in result.stderr and "that keeps the margins is" in result.stderr
    assert not out.exists()


def _continuous_bandwidth_hz(numerator, denominator) -> float:
    import control
    # the −3 dB of fmcc's bandwidth is 1/√2 exactly
    return control.bandwidth(control.tf(numerator, denominator), dbdrop=20 * math.log10(0.5 ** 0.5)) / (2 * math.pi)


def test_gains_from_bandwidth_give_the_asked_bandwidth_and_the_harness_passes(tmp_path):
    result = run_in_process("check", BANDWIDTH, "--json")
    assert result.returncode == 0, result.stderr
    grasp, move = json.loads(result.stdout)["roles"][0]["functions"]
    # move: K_p = ω_n², K_v = 2ζω_n, whose continuous loop has the asked bandwidth
    K_p, K_v = move["gains"]["K_p"], move["gains"]["K_v"]
    assert move["bandwidth"] == {"bandwidth_hz": 3.0, "damping": 1.0}
    assert K_v == pytest.approx(2 * math.sqrt(K_p))
    # the discrete loop at 10 kHz, with the observers, has the asked 3 Hz
    # (tune.BANDWIDTH_TOLERANCE), the ideal continuous PD with these gains
    # within 2 % of it: the correction is small where the observers are fast
    assert move["stability"]["bandwidth_hz"] == pytest.approx(3.0, rel=0.011)
    assert _continuous_bandwidth_hz([K_p], [1, K_v, K_p]) == pytest.approx(3.0, rel=0.02)
    # grasp: the force loop in contact, corrected until the analysis, with
    # the observers' real cutoffs and the load's damping, gives the asked
    # 25 Hz (the ideal double-integrator rule alone analyses at 29 Hz)
    assert grasp["stability"]["bandwidth_hz"] == pytest.approx(25.0, rel=0.02)
    assert grasp["stability"]["force_gain"] == pytest.approx(2.0)
    k, c = grasp["stability"]["contact_stiffness"], grasp["stability"]["force_gain"]
    K_f, K_v = grasp["gains"]["K_f"], grasp["gains"]["K_v"]
    # the gains keep the rule's shape: K_v = 2ζω_n with ω_n² = K_f c k
    assert K_v == pytest.approx(2 * 0.7 * math.sqrt(K_f * c * k), rel=1e-6)
    assert grasp["stability"]["ok"]
    out = tmp_path / "out"
    assert run_in_process("compile", BANDWIDTH, "-o", out).returncode == 0
    from fmcc.build import build, run_harness
    build(out)
    run = run_harness(out)
    assert run.failed == 0 and run.passed > 0, run


@pytest.mark.parametrize("asked", [5.0, 12.0, 40.0])
def test_a_force_bandwidth_is_met_in_the_analysis_within_ten_percent(tmp_path, asked):
    """Issue 29: the gain-from-bandwidth rule's loop, analysed with the
    observers, has the bandwidth asked for (5 Hz is below the contact's own
    √(k/m), which the old rule K_f = ω²/k − 1/m refused)."""
    spec = tmp_path / "asked.yaml"
    spec.write_text(BANDWIDTH.read_text().replace("{bandwidth_hz: 25.0,", f"{{bandwidth_hz: {asked},"))
    # 40 Hz asks for a K_f whose sensitivity at the plant input is 3.1: the
    # bandwidth is met all the same, and check says the loop is not robust
    result = run_in_process("check", spec, "--json", *ANY_SENSITIVITY)
    assert result.returncode == 0, result.stderr
    grasp = json.loads(result.stdout)["roles"][0]["functions"][0]
    assert grasp["stability"]["bandwidth_hz"] == pytest.approx(asked, rel=0.1)


#: two_robot_1d's plant at the nominal inertias, without friction or the
#: load's damping: what the per-mode model assumes, so that it and the whole
#: loop describe the same system
NOMINAL_PLANT = ["simulation.plant.motors.A.inertia=0.5", "simulation.plant.motors.B.inertia=0.5",
                 "simulation.plant.motors.A.viscous=0", "simulation.plant.motors.B.viscous=0",
                 "simulation.plant.motors.A.coulomb=0", "simulation.plant.motors.B.coulomb=0",
                 "simulation.plant.springs[0].damping=0"]


def _dominant(poles, T) -> tuple[float, float]:
    """(growth rate 1/s, Hz) of the least damped oscillating pole."""
    rates = np.log(np.abs(poles)) / T
    hz = np.abs(np.angle(poles)) / (2 * math.pi * T)
    k = int(np.argmax(np.where(hz > 0.5, rates, -np.inf)))
    return float(rates[k]), float(hz[k])


@pytest.mark.parametrize("K_f", [4.0, 12.0])
def test_the_force_mode_is_the_whole_loops_mode(K_f):
    """Issue 29: the per-mode force loop feeds back what the C does,
    c = (fTa·fTaᵀ)ᵢᵢ = 2 times the mode's conjugate force on two_robot_1d's
    grasp, and then its least damped pole is the whole loop's (within 5 %),
    decaying at K_f 4 and growing at K_f 12. With c = 1 (the old model) it
    is off by a factor of 2 in frequency and says K_f 12 decays."""
    import dataclasses
    from fmcc.schemes import load
    from fmcc.schemes.function_modes.analysis.closed_loop import closed_loop_matrix
    from fmcc.schemes.function_modes.analysis.stability import _law, _loop
    from fmcc.schemes.function_modes.pipeline import analyse_loaded
    analysed = analyse_loaded(load(TWO_ROBOT, NOMINAL_PLANT + [f"functions[0].gains.K_f={K_f}",
                                                               "functions[0].gains.K_v=70"]))
    T = analysed.ir.sample_time
    grasp = next(r for r in analysed.stability if r.name == "grasp")
    assert grasp.force_gain == pytest.approx(2.0) and grasp.contact_damping == 0.0
    loop = _loop(analysed.ir, T, grasp.kind, _law(grasp.kind, grasp.gains), grasp.inertia, grasp.stiffness,
                 grasp.force_gain)
    rate, hz = _dominant(np.linalg.eigvals(loop.closed_loop()), T)
    point = analysed.closed_loops[0].point
    whole_rate, whole_hz = _dominant(np.linalg.eigvals(closed_loop_matrix(analysed._linearisation, point)[0]), T)
    assert hz == pytest.approx(whole_hz, rel=0.05)
    assert rate == pytest.approx(whole_rate, rel=0.05)
    assert (rate > 0) == (K_f > 8)
    old_rate, old_hz = _dominant(np.linalg.eigvals(dataclasses.replace(loop, force_gain=1.0).closed_loop()), T)
    assert old_hz < 0.85 * whole_hz
