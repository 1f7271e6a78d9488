"""The modal interference matrix of a role's whole loop (issue 31;
analysis/interference.py), and its agreement with the generated C run on
sines (engines/swept_sine.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import run_in_process

ROOT = Path(__file__).resolve().parents[2]

#: two linear motors, each holding its own coordinate; the plant couples
#: them with a two-sided spring of stiffness {k} (0: no spring)
TWO_MOTORS = """\
fmcc: 1
name: two_motors
sample_time: 1.0e-4
motors:
  - {{name: A, inertia: 0.5, torque_constant: 2.0, current_limit: 50.0}}
  - {{name: B, inertia: 0.5, torque_constant: 2.0, current_limit: 50.0}}
arms:
  - {{name: a, coordinates: {{x_a: A}}}}
  - {{name: b, coordinates: {{x_b: B}}}}
functions:
  - {{name: hold_a, kind: position, mode: x_a, gains: {{K_p: 2500.0, K_v: 100.0}}, reference: 0.01}}
  - {{name: hold_b, kind: position, mode: x_b, gains: {{K_p: 10000.0, K_v: 200.0}}, reference: 0.0}}
roles:
  - {{name: hold, functions: {{hold_a: 1, hold_b: 2}}}}
observers:
  disturbance: {{enabled: true, cutoff: 2000.0}}
  reaction_force: {{cutoff: 2000.0}}
  velocity: {{cutoff: 5000.0}}
configuration:
  nominal: {{A: 0.0, B: 0.0}}
simulation:
  duration: 1.0
  plant:
    motors: {{A: {{inertia: 0.6}}, B: {{inertia: 0.4}}}}
    springs: {springs}
"""


def _two_motors(tmp_path: Path, k: float) -> Path:
    springs = ("[]" if k == 0 else
               f"[{{name: link, mode: x_a - x_b, rest: 0.0, stiffness: {k}, one_sided: false}}]")
    path = tmp_path / "two_motors.yaml"
    path.write_text(TWO_MOTORS.format(springs=springs))
    return path


def _analysed(path: Path, overrides=()):
    from fmcc.schemes import load
    loaded = load(path, list(overrides))
    return loaded.scheme.analyse(loaded)


def _worst(found, hz_below: float) -> float:
    """The largest off-diagonal ratio below ``hz_below``."""
    return float(np.nanmax(found.off_diagonal()[found.omega / (2 * math.pi) < hz_below]))


def test_uncoupled_modes_do_not_interfere(tmp_path):
    """Two motors nothing couples: the off-diagonal responses are nothing,
    with the DOB on and off, and each diagonal is its PD loop's."""
    analysed = _analysed(_two_motors(tmp_path, 0.0))
    for dob in (True, False):
        (found,) = analysed.interference(dob)
        assert _worst(found, 1e9) < 1e-9
    # below the DOB's cutoff the mode responds as 1/(s² + K_v s + K_p) to its acceleration reference
    (found,) = analysed.interference(True)
    k = np.argmin(np.abs(found.omega - 2 * math.pi * 1.0))
    s = 1j * found.omega[k]
    assert abs(found.G[k, 0, 0]) == pytest.approx(abs(1 / (s * s + 100 * s + 2500)), rel=0.02)
    assert abs(found.G[k, 1, 1]) == pytest.approx(abs(1 / (s * s + 200 * s + 10000)), rel=0.02)


def test_the_dob_removes_a_springs_interference_below_its_cutoff(tmp_path):
    """A 5 kN/m spring between the motors. DOB off, at rest the modes
    solve J_n (d − K_p x) = k (coupling) exactly: J_n (d_a − 2500 x_a) =
    k (x_a − x_b) and J_n (d_b − 10000 x_b) = k (x_b − x_a) give G ∝
    [[10000, 5000], [5000, 6250]], ratios 0.5 and 0.8. DOB on, the spring's
    force is a disturbance the first-order observer leaves a part s/(s + g)
    of: the ratio to the DOB-off interference falls as ω below the cutoff."""
    analysed = _analysed(_two_motors(tmp_path, 5000.0))
    (on,) = analysed.interference(True)
    (off,) = analysed.interference(False)
    R_on, R_off = on.ratios(), off.ratios()
    at = {hz: int(np.argmin(np.abs(on.omega / (2 * math.pi) - hz))) for hz in (0.01, 0.1, 1.0)}
    assert R_off[0, 0, 1] == pytest.approx(0.5, rel=1e-4) and R_off[0, 1, 0] == pytest.approx(0.8, rel=1e-4)
    ratio = {hz: R_on[k] / R_off[k] for hz, k in at.items()}
    for i, j in ((0, 1), (1, 0)):
        decade = [ratio[hz][i, j] * on.omega[at[1.0]] / on.omega[k] for hz, k in at.items()]
        assert decade == pytest.approx([decade[0]] * 3, rel=0.03)     # ∝ ω (to 3 % at 1 Hz)
        assert ratio[1.0][i, j] < 0.05
    report = json.loads(run_in_process("check", _two_motors(tmp_path, 5000.0), "--json").stdout)
    (role,) = report["roles"]
    peak = on.peak()
    assert role["interference_peak"] == pytest.approx(peak[0], rel=1e-5)
    assert role["interference_peak_hz"] == pytest.approx(peak[1], rel=1e-5)
    assert role["interference_pair"]["output"] in ("hold_a", "hold_b")


def test_the_injected_step_is_the_reference_step_at_no_input(analysed_spec):
    """The interference's controller, with nothing injected, is the
    linearisation's (the same currents and filters to the last bit)."""
    from fmcc.schemes.function_modes.analysis.interference import injected_controller
    analysed = analysed_spec("two_robot_1d")
    linear = analysed._linearisation
    point = analysed.closed_loops[-1].point
    state = linear.at_rest(point.P, linear.K_t * point.current, point.role, point.latched)
    slots = len(analysed.ir.roles[point.role].functions)
    q = point.P[:analysed.ir.M] + 1e-4
    plain, injected = state.copy(), state.copy()
    a = linear.controller._step(plain, q, point.ref, -np.ones(slots, int))
    b = injected_controller(linear, True)._step(injected, q, point.ref, -np.ones(slots, int))
    assert np.array_equal(a.current, b.current) and np.array_equal(plain.w_dis, injected.w_dis)


def test_a_role_of_one_function_has_no_peak(analysed_spec):
    from fmcc.schemes.function_modes.analysis.interference import Interference
    one = Interference(0, (0,), True, np.array([1.0, 2.0]), np.ones((2, 1, 1), dtype=complex))
    assert one.peak() is None


@pytest.mark.parametrize("name", ["bilateral_1d", pytest.param("two_robot_1d", marks=pytest.mark.slow),
                                  pytest.param("grasp18", marks=pytest.mark.slow)])
def test_the_linearised_responses_are_the_generated_cs(name):
    """Issue 31: every column of G at its tones, measured on the generated C
    run with multisines in the references, within 1 dB and 5° of the
    linearisation up to half the Nyquist frequency (the diagonal, and the
    off-diagonal entries of at least 1 % of it). The plant is integrated
    with 100 substeps a sample: its semi-implicit Euler lags the exact plant
    by half a substep, 4.5° at bilateral_1d's 2.5 kHz with the spec's 10
    (docs/stability.md), and the linearisation is of the exact plant."""
    from fmcc.schemes.function_modes.engines.swept_sine import agreement
    from fmcc.schemes.function_modes.scheme import analyse
    analysed = analyse(ROOT / "specs" / f"{name}.yaml", ["simulation.substeps=100"])
    rows = agreement(analysed)
    assert len({r.input for r in rows}) >= 2
    assert max(r.hz for r in rows) > 0.2 / analysed.ir.sample_time
    worst_db = max(abs(r.db_error) for r in rows)
    worst_deg = max(abs(r.degree_error) for r in rows)
    assert worst_db < 1.0 and worst_deg < 5.0, (worst_db, worst_deg)
