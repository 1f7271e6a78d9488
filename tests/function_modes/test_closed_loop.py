"""The whole closed loop linearised at each role's rest point
(analysis/closed_loop.py; docs/stability.md, "The whole system").

The properties are the nonlinear simulation's: the reference controller
against the spec's plant, started at the rest point the analysis found,
stays there; started a hair away, it departs at the rate the linearisation
predicts, growing where the analysis says unstable and decaying where it
says stable. Coulomb friction is zeroed in the plant, as in the
linearisation (it is a step at rest). grasp18's case, against the generated
C, is the slow sweep (test_stability_sweep.py).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "specs" / "two_robot_1d.yaml"
# without Coulomb friction, and at the grasp's K_v before issue 29's retune,
# which puts the whole loop's stability boundary at 9.0 ms
SMOOTH = ["simulation.plant.motors.A.coulomb=0", "simulation.plant.motors.B.coulomb=0",
          "functions[0].gains.K_v=70"]


def analysed(T: float):
    from fmcc.schemes.function_modes.scheme import analyse
    # the plant integrated at 10 µs whatever the sample time: semi-implicit
    # Euler leads the exact hold (see the sweep test), which at 0.1 ms still
    # shifts a growth rate near the boundary by 17 % (2.09/s against 2.47/s)
    return analyse(SPEC, [f"sample_time={T!r}", f"simulation.substeps={max(1, round(T / 1e-5))}",
                          *SMOOTH])


def run_from_rest(result, loop, nudge: float, samples: int) -> np.ndarray:
    """The motors' distance from the rest point per sample, in closed loop
    from the rest point with motor A moved by ``nudge``."""
    from fmcc.schemes.function_modes.analysis.closed_loop import Linearisation
    from fmcc.schemes.function_modes.constants import theta_size
    linear = Linearisation(result.ir, result.tuning)
    point, M = loop.point, result.ir.M
    state = linear.at_rest(point.P, linear.K_t * point.current, point.role, point.latched)
    P, dP = point.P.copy(), np.zeros(len(point.P))
    P[0] += nudge
    nominal = np.ones(theta_size(M))
    distance = []
    for k in range(samples):
        out = linear.controller.step(state, P[:M], point.ref)
        # the simulation section's plant: every uncertain factor 1, the nominal period
        P_next, dP_next = result.derived.plant_step(P, dP, out.current, point.time, nominal, 1.0)
        P, dP = np.array(P_next).ravel(), np.array(dP_next).ravel()
        distance.append(np.max(np.abs(P[:M] - point.P[:M])))
    return np.array(distance)


def test_the_rest_point_is_where_the_closed_loop_rests_and_holds_the_grasp():
    result = analysed(0.0005)
    (loop,) = result.closed_loops
    point = loop.point
    assert point.solved and point.held == ()
    # the load squeezed: the grasp's 20 N along x_A − x_B are 10 N on each
    # side, against the 2000 N/m spring, 5 mm
    assert point.P[1] - point.P[0] == pytest.approx(0.1 - 10.0 / 2000.0, abs=1e-9)
    assert (point.P[0] + point.P[1]) / 2 == pytest.approx(0.06, abs=1e-9)
    assert np.max(run_from_rest(result, loop, 0.0, 200)) < 1e-9


@pytest.mark.parametrize("T", [0.005, 0.0095])
def test_a_nudge_moves_as_the_linearisation_predicts(T):
    """The nonlinear closed loop from a nudged rest point against the
    linearised loop from the same nudge, sample by sample: the motors'
    departures agree, growing at 9.5 ms (unstable) and decaying at 5 ms."""
    from fmcc.schemes.function_modes.analysis.closed_loop import Linearisation, closed_loop_matrix
    result = analysed(T)
    (loop,) = result.closed_loops
    A, kept = closed_loop_matrix(Linearisation(result.ir, result.tuning), loop.point)
    samples = int(round(1.5 / T))
    nudge = 1e-7
    measured = run_from_rest(result, loop, nudge, samples)
    x = np.zeros(len(A))
    x[0] = nudge
    predicted = []
    for _ in range(samples):
        x = A @ x
        predicted.append(np.max(np.abs(x[:result.ir.M])))
    predicted = np.array(predicted)
    assert loop.stable == (T < 0.009)
    grows = predicted[-1] > nudge
    assert grows == (not loop.stable)
    assert (measured[-1] > nudge) == grows
    # the departures agree all along, to 10 % of the largest: near the
    # boundary a growth rate is a small difference of large terms, and the
    # plant's Euler substeps shift it by 2.4 % (2.47/s against 2.53/s at 9.5 ms)
    assert np.max(np.abs(measured - predicted)) < 0.1 * np.max(predicted)


def test_an_unstable_whole_loop_is_refused_at_the_sample_time_with_the_largest_stable_one():
    from fmcc.schemes.function_modes.analysis.closed_loop import (Linearisation, closed_loop_errors,
                                                                  role_loop)
    from fmcc.schemes.function_modes.scheme import analyse
    result = analyse(SPEC, ["sample_time=0.0095", *SMOOTH])
    (loop,) = result.closed_loops
    assert not loop.ok and loop.largest_sample_time is not None
    linear = Linearisation(result.ir, result.tuning)
    assert role_loop(linear, loop.point, loop.largest_sample_time).stable
    assert not role_loop(linear, loop.point, 1.01 * loop.largest_sample_time).stable
    (error,) = closed_loop_errors(result.ir, result.closed_loops)
    assert error.path == ("sample_time",)
    assert "role 'carry'" in error.message
    assert f"stable up to sample_time {loop.largest_sample_time:.3g} s" in error.message


@pytest.mark.slow
def test_check_exits_1_on_an_unstable_whole_loop_with_its_json():
    run = subprocess.run([sys.executable, "-m", "fmcc", "check", str(SPEC), "--json",
                          "--set", "sample_time=0.0095", *sum((["--set", s] for s in SMOOTH), [])],
                         capture_output=True, text=True)
    assert run.returncode == 1
    lines = [l for l in run.stderr.splitlines() if "whole closed loop" in l]
    assert len(lines) == 1 and ": sample_time: " in lines[0]
    (entry,) = json.loads(run.stdout)["stability"]["closed_loop"]
    assert entry["role"] == "carry" and entry["stable"] is False and entry["rest_point"]["solved"]
    assert f"stable up to sample_time {entry['largest_sample_time']:.3g} s" in lines[0]
