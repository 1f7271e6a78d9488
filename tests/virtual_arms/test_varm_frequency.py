"""The virtual-arm closed loop's frequency responses (issue 31;
fmcc/schemes/virtual_arms/analysis/frequency.py): the linearisation is the
NumPy reference's own closed loop differentiated, and its responses are what
the generated C does with a sinusoidal goal, within 1 dB and 5°."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import ROOT, fresh_analysis, run_in_process

from fmcc.schemes.virtual_arms.analysis.frequency import continuous_response, linearised, rest_response
from fmcc.schemes.virtual_arms.engines.c import c_trajectory
from fmcc.schemes.virtual_arms.reference import step as ref
from fmcc.schemes.virtual_arms.reference.simulate import end_points

FIG3B = ROOT / "specs" / "planar3_fig3b.yaml"
FIG5A = ROOT / "specs" / "planar5_fig5a.yaml"


def _reference_acceleration(system, theta, dtheta, lam, goals):
    """θ̈ of the NumPy reference's closed loop with λ held (its s set so)."""
    s = -math.log(system.g_max / lam - 1.0)
    out = ref.control(system, theta, dtheta, s, goals.reshape(-1, 2))
    M, h, g = ref.dynamics_terms(system, theta, dtheta)
    return np.linalg.solve(M, out.tau - h - g)


@pytest.mark.parametrize("spec", [FIG3B, FIG5A], ids=["fig3b", "fig5a"])
def test_the_linearisation_is_the_references_closed_loop_differentiated(spec):
    """A and B against central differences of the independent NumPy
    reference (its Christoffel Coriolis term, closed-form Jacobians), at a
    posture off the rest point and moving goals, λ held."""
    analysed = fresh_analysis(spec)
    system = analysed.system
    rng = np.random.default_rng(4)
    theta = np.array(system.q0) + rng.uniform(-0.3, 0.3, system.m)
    goals = rng.uniform(-0.5, 0.5, 2 * system.n)
    lam = 0.3 * system.g_max
    A, B, C = linearised(analysed.derived, theta, lam, goals)
    m, h = system.m, 1e-6
    for k in range(2 * m):
        e = np.zeros(2 * m)
        e[k] = h
        up = _reference_acceleration(system, theta + e[:m], e[m:], lam, goals)
        down = _reference_acceleration(system, theta - e[:m], -e[m:], lam, goals)
        assert np.allclose(A[m:, k], (up - down) / (2 * h), rtol=1e-5, atol=1e-5 * np.abs(A).max())
    for k in range(2 * system.n):
        e = np.zeros(2 * system.n)
        e[k] = h
        up = _reference_acceleration(system, theta, np.zeros(m), lam, goals + e)
        down = _reference_acceleration(system, theta, np.zeros(m), lam, goals - e)
        assert np.allclose(B[m:, k], (up - down) / (2 * h), rtol=1e-5, atol=1e-5 * np.abs(B).max())
    # the end points' rows are the stacked Jacobians
    J = np.vstack([ref.jacobian(ref.pose(system, theta), a.link, a.distance)[1] for a in system.arms])
    assert np.allclose(C[:, :m], J) and not C[:, m:].any()


#: the goal's tones (Hz): whole periods over the fitted window; up to 25 Hz,
#: where |T| is −40 dB, a tenth of the integration step's Nyquist frequency
TONES = (0.5, 1.5, 3.0, 6.0, 12.0, 25.0)
AMPLITUDE = 1e-3     # m per tone
START, WINDOW = 20.0, 10.0


def _swept(tmp_path, spec, arm: int, axis: int, rest: float) -> np.ndarray:
    """The generated C's end point k of arm ``arm`` with its goal's axis
    moved by the tones from START, fitted over the last WINDOW seconds: each
    tone's complex gain."""
    tones = "+".join(f"sin(2*pi*{f}*(t-{START}))" for f in TONES)
    expression = f"{rest!r}+{AMPLITUDE}*step(t-{START})*({tones})"
    out = tmp_path / "sweep.csv"
    done = run_in_process("simulate", spec, "--set", f"virtual_arms[{arm}].desired[{axis}]={expression}",
                          "--set", "simulation.record_every=1", "--set", f"simulation.duration={START + WINDOW + 10}",
                          "--csv", out)
    assert done.returncode in (0, 1), done.stderr
    table = np.genfromtxt(out, delimiter=",", names=True)
    return table


@pytest.mark.slow
def test_the_linearised_responses_are_the_generated_cs(tmp_path):
    """fig3b's hand, each axis: its goal moved by six tones of 1 mm about its
    rest, the C's end point fitted tone by tone against T(j2πf) of the
    linearisation at the unperturbed run's last sample."""
    analysed = fresh_analysis(FIG3B)
    system = analysed.system
    run = c_trajectory(analysed)
    rest = rest_response(analysed.derived, run)
    goals = run.group("desired")[-1]
    omega = 2 * math.pi * np.array(TONES)
    for axis in range(2):
        table = _swept(tmp_path, FIG3B, 0, axis, float(goals[axis]))
        theta = np.column_stack([table[f"theta{j + 1}"] for j in range(system.m)])
        t = table["t"]
        window = t >= t[-1] - WINDOW - 1e-9
        points = np.array([end_points(system, q)[0, axis] for q in theta[window]])
        tau = t[window] - START
        basis = np.column_stack([np.ones_like(tau)] + [f(w * tau) for w in omega for f in (np.sin, np.cos)])
        coefficients, *_ = np.linalg.lstsq(basis, points, rcond=None)
        measured = (coefficients[1::2] + 1j * coefficients[2::2]) / AMPLITUDE
        linear = continuous_response(rest.A, rest.B, rest.C, omega)[:, axis, axis]
        decibels = 20 * np.log10(np.abs(measured) / np.abs(linear))
        degrees = np.degrees(np.angle(measured / linear))
        assert np.all(np.abs(decibels) < 1.0), decibels
        assert np.all(np.abs(degrees) < 5.0), degrees


@pytest.mark.slow
def test_the_report_has_the_frequency_responses(tmp_path):
    """fig5a's two virtual arms (the hand and joint 3) at its rest point:
    the section, its Bode and interference figures, a row per end-point
    coordinate and the largest interference named."""
    page = tmp_path / "report.html"
    done = run_in_process("report", FIG5A, "-o", page)
    assert done.returncode == 0, done.stderr
    html = page.read_text()
    section = html[html.index("<h2>Frequency responses</h2>"):]
    assert section.count("data:image/png;base64,") == 2
    assert "at rest" in section and "not at rest" not in section
    for channel in ("joint3.x", "joint3.y", "hand.x", "hand.y"):
        assert f"<td>{channel}</td>" in section
    assert "Largest interference: end point" in section


def test_a_run_that_blew_up_has_no_responses_and_says_so():
    from fmcc.schemes.virtual_arms.report.frequency import frequency_sections
    from fmcc.trajectory import Trajectory
    analysed = fresh_analysis(FIG3B)
    m = analysed.system.m
    blown = Trajectory("virtual_arms", {"t": np.zeros((2, 1)), "theta": np.full((2, m), np.nan),
                                        "dtheta": np.zeros((2, m)), "s": np.zeros((2, 1)), "H": np.zeros((2, 1)),
                                        "desired": np.zeros((2, 2))})
    parts = frequency_sections(analysed, blown)
    assert parts[0] == "<h2>Frequency responses</h2>" and "not finite" in parts[1] and len(parts) == 2
