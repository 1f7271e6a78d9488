"""The per-mode analysis predicts the simulation (issue 15; docs/stability.md).

Each sweep crosses the stability boundary the analysis computes (the sample
time, or one gain, at which the first mode loses stability), and runs the
generated C closed loop on either side. The analysis' verdict (every mode
stable) must agree with whether the simulation diverges.

The plant is integrated finely for these runs, at 0.1 ms whatever the
sample time (``simulation.substeps``): semi-implicit Euler with n substeps
moves the position by T²(n+1)/2n times a held acceleration instead of the
exact T²/2, a lead that, at 10 substeps of a 10 ms sample, makes two_robot_1d's
unstable move mode look stable (measured: ×10⁻¹¹ in 4 s with 10 substeps,
×470 with 50, against |z| = 1.033 per sample from the analysis).

Run as a script, it prints the tables of docs/stability.md.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
#: the plant's integration step for these runs (s)
PLANT_STEP = 1e-4
#: diverged: the currents saturated in this share of the last half's samples
SATURATED_SHARE = 0.2


def analysed(spec: str, overrides: list[str]):
    from fmcc.schemes.function_modes.pipeline import analyse
    return analyse(ROOT / "specs" / spec, overrides)


def predicted_stable(result) -> bool:
    """``fmcc check``'s verdict on stability alone (margins aside): every
    situation of every mode in the JSON is stable."""
    from fmcc.schemes.function_modes.analysis.report import check_report
    report = check_report(result)
    modes = [f["stability"] for role in report["roles"] for f in role["functions"]]
    modes += [l["stability"] for l in report["limits"]]
    return all(s["stable"] for mode in modes for s in mode["situations"].values())


def diverges(result) -> tuple[bool, float]:
    """(whether the generated C closed loop diverges, the saturated share of
    its last half): non-finite positions, or currents saturated in at least
    SATURATED_SHARE of the last half's samples (an unstable loop grows until
    the currents saturate, and then oscillates at saturation)."""
    from fmcc.schemes.function_modes.c_engine import c_trajectory
    from fmcc.schemes.function_modes.constants import STATUS_BITS
    trajectory = c_trajectory(result.loaded, lambda: result)
    half = trajectory.status[len(trajectory.t) // 2:]
    share = float(np.mean((half & STATUS_BITS["SATURATED"]) != 0))
    return (not np.all(np.isfinite(trajectory.x_F))) or share >= SATURATED_SHARE, share


def sample_time_point(spec: str, T: float, extra=()) -> tuple:
    overrides = [f"sample_time={T!r}", f"simulation.substeps={max(1, round(T / PLANT_STEP))}", *extra]
    result = analysed(spec, overrides)
    return (predicted_stable(result), *diverges(result))


def boundary(spec: str, extra=()) -> float:
    from fmcc.schemes.function_modes.analysis.stability import stability_boundary
    result = analysed(spec, list(extra))
    found = stability_boundary(result.ir, result.stability)
    assert found is not None, f"{spec}: no mode loses stability below 1 s"
    return found


def gain_boundary(spec: str, function: int, gain: str, T: float) -> float:
    """The value of one function's gain at which its mode loses stability
    at sample time T (doubling, then bisection, on the analysis' loops)."""
    from fmcc.schemes.function_modes.analysis.stability import situations_of
    result = analysed(spec, [f"sample_time={T!r}"])
    name = result.ir.functions[function].name
    reports = [r for r in result.stability if r.role is not None and r.name == name]

    def stable(value: float) -> bool:
        return all(s.stable for r in reports for s in situations_of(
            result.ir, r.kind, {**r.gains, gain: value}, r.inertia, r.stiffness).values())
    low = high = reports[0].gains[gain]
    assert stable(low)
    while stable(high):
        low, high = high, 2 * high
    for _ in range(30):
        middle = (low * high) ** 0.5
        low, high = (middle, high) if stable(middle) else (low, middle)
    return high


def sweep(spec: str, factors, extra=()) -> list[tuple]:
    """Rows (sample time, predicted stable, diverged, saturated share)."""
    T_star = boundary(spec, extra)
    return [(f * T_star, *sample_time_point(spec, f * T_star, extra)) for f in factors]


def _assert_agrees(rows, what: str) -> None:
    for value, stable, diverged, share in rows:
        assert stable != diverged, (f"{what} {value:.4g}: check says {'stable' if stable else 'unstable'}, "
                                    f"the simulation {'diverges' if diverged else 'does not'} "
                                    f"(saturated {share:.0%} of the last half)")
    assert {stable for _, stable, _, _ in rows} == {True, False}, "the sweep must cross the boundary"


@pytest.mark.slow
def test_two_robot_sample_time_sweep_agrees_with_the_simulation():
    _assert_agrees(sweep("two_robot_1d.yaml", (0.6, 1.4)), "sample_time")


@pytest.mark.slow
def test_two_robot_gain_sweep_agrees_with_the_simulation():
    T = 0.005
    K_star = gain_boundary("two_robot_1d.yaml", 1, "K_p", T)
    rows = []
    for f in (0.5, 2.0):
        K = f * K_star
        # the limit's hold controller keeps its own gains (it holds the same
        # mode): only the task function's K_p crosses
        rows.append((K, *sample_time_point("two_robot_1d.yaml", T, [f"functions[1].gains.K_p={K!r}"])))
    _assert_agrees(rows, "K_p")


@pytest.mark.slow
def test_grasp18_sample_time_sweep_agrees_with_the_simulation():
    _assert_agrees(sweep("grasp18.yaml", (0.7, 1.4)), "sample_time")


if __name__ == "__main__":
    for spec, factors in (("two_robot_1d.yaml", (0.6, 0.9, 1.1, 1.25, 1.6)), ("grasp18.yaml", (0.7, 1.4))):
        print(f"{spec}: sample time → check's verdict → simulation")
        for T, stable, diverged, share in sweep(spec, factors):
            print(f"  {T * 1e3:8.3f} ms  {'stable' if stable else 'UNSTABLE':<9} "
                  f"{'DIVERGES' if diverged else 'bounded':<9} (saturated {share:.0%} of the last half)")
        sys.stdout.flush()
