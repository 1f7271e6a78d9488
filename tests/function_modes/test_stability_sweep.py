"""The stability analysis predicts the simulation (issue 15; docs/stability.md).

Each sweep crosses the boundaries the analysis computes: where check
starts refusing (the first mode short of the required margins, or the
first role's whole loop unstable: ``fmcc check`` exits 1 from there), and
where the first mode or role loses stability. It runs the generated C
closed loop at points on each side. The verdicts must agree with the
simulation: where check passes, the closed loop stays bounded; where check
finds a loop unstable, it diverges. Between the two, in the margin band,
either may happen. grasp18's boundary is its grasp's whole loop (2.27 ms;
the per-mode check alone passed up to 4.85 ms), where the two boundaries
coincide: its tests take points on either side.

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
    from fmcc.schemes.function_modes.scheme import analyse
    return analyse(ROOT / "specs" / spec, overrides)


def verdict(result) -> str:
    """``fmcc check``'s verdict from its JSON: "ok" (every mode stable with
    the margins: exit 0), "short" (stable, some mode short of the margins:
    exit 1) or "unstable" (some mode unstable: exit 1)."""
    from fmcc.schemes.function_modes.report.check import check_report
    report = check_report(result)
    modes = [f["stability"] for role in report["roles"] for f in role["functions"]]
    modes += [l["stability"] for l in report["limits"]]
    if not all(s["stable"] for mode in modes for s in mode["situations"].values()):
        return "unstable"
    if not all(loop["ok"] for loop in report["stability"]["closed_loop"]):
        return "unstable"
    return "ok" if all(mode["ok"] for mode in modes) else "short"


def diverges(result) -> tuple[bool, float]:
    """(whether the generated C closed loop diverges, the saturated share of
    its last half): non-finite positions, or currents saturated in at least
    SATURATED_SHARE of the last half's samples (an unstable loop grows until
    the currents saturate, and then oscillates at saturation)."""
    from fmcc.schemes.function_modes.engines.c import c_trajectory
    from fmcc.schemes.function_modes.constants import STATUS_BITS
    trajectory = c_trajectory(result.loaded, lambda: result)
    half = trajectory.column("status")[len(trajectory.t) // 2:]
    share = float(np.mean((half & STATUS_BITS["SATURATED"]) != 0))
    return (not np.all(np.isfinite(trajectory.group("x")))) or share >= SATURATED_SHARE, share


def sample_time_point(spec: str, T: float, extra=()) -> tuple:
    overrides = [f"sample_time={T!r}", f"simulation.substeps={max(1, round(T / PLANT_STEP))}", *extra]
    result = analysed(spec, overrides)
    return (verdict(result), *diverges(result))


def boundaries(spec: str, extra=()) -> tuple[float, float]:
    """(the sample time from which check refuses, the one from which a mode
    or a role's whole loop is unstable)."""
    from fmcc.schemes.function_modes.analysis.closed_loop import closed_loop_boundary
    from fmcc.schemes.function_modes.analysis.stability import stability_boundary
    result = analysed(spec, list(extra))
    whole = closed_loop_boundary(result.ir, result.tuning, result.derived.scenario)
    margins = stability_boundary(result.ir, result.stability, margins=True)
    unstable = stability_boundary(result.ir, result.stability)
    assert None not in (margins, unstable, whole), f"{spec}: no boundary below 1 s"
    margins, unstable = min(margins, whole), min(unstable, whole)
    assert margins <= unstable
    return margins, unstable


def gain_boundary(spec: str, function: int, gain: str, T: float) -> float:
    """The value of one function's gain at which its mode loses stability
    at sample time T (doubling, then bisection, on the analysis' loops)."""
    result = analysed(spec, [f"sample_time={T!r}"])
    name = result.ir.functions[function].name
    reports = [r for r in result.stability if r.role is not None and r.name == name]

    def stable(value: float) -> bool:
        return all(s.stable for r in reports
                   for s in r.situations_with(result.ir, {**r.gains, gain: value}).values())
    low = high = reports[0].gains[gain]
    assert stable(low)
    while stable(high):
        low, high = high, 2 * high
    for _ in range(30):
        middle = (low * high) ** 0.5
        low, high = (middle, high) if stable(middle) else (low, middle)
    return high


def sweep(spec: str, points, extra=()) -> list[tuple]:
    """Rows (sample time, verdict, diverged, saturated share) at ``points``:
    pairs (boundary, factor), boundary 0 the margins', 1 stability's."""
    found = boundaries(spec, extra)
    return [(f * found[b], *sample_time_point(spec, f * found[b], extra)) for b, f in points]


def _assert_agrees(rows, what: str, crossing: bool = True) -> None:
    for value, said, diverged, share in rows:
        if said == "short":
            continue   # the margin band: either outcome is consistent
        assert (said == "unstable") == diverged, (
            f"{what} {value:.4g}: check says {said}, the simulation "
            f"{'diverges' if diverged else 'does not'} (saturated {share:.0%} of the last half)")
    if crossing:
        assert {"ok", "unstable"} <= {said for _, said, _, _ in rows}, "the sweep must cross the boundaries"
    else:
        assert all(said != "short" for _, said, _, _ in rows), "a point in the margin band tests nothing"


#: below the margins' boundary, in the margin band, beyond stability's
POINTS = ((0, 0.8), (1, 0.9), (1, 1.4))


#: two_robot_1d as these sweeps were measured, before issue 29's retune: the
#: grasp at K_v 70 (its 25.5° of phase margin accepted), and no bound on the
#: plant-input sensitivity. At K_v 120 the whole loop's boundary moves to
#: 12.2 ms, past the move mode's 9.04 ms, which the per-mode model (without
#: the plant's viscous friction) puts first: 1.4× that is bounded in the
#: simulation, the per-mode verdict being the cautious one there
#: (docs/stability.md)
BEFORE_RETUNE = ("functions[0].gains.K_v=70", "numerics.min_phase_margin_deg=25",
                 "numerics.max_sensitivity=1000")


@pytest.mark.slow
def test_two_robot_sample_time_sweep_agrees_with_the_simulation():
    _assert_agrees(sweep("two_robot_1d.yaml", POINTS, BEFORE_RETUNE), "sample_time")


@pytest.mark.slow
def test_two_robot_without_coulomb_friction_diverges_just_past_the_boundary():
    """Just past the boundary the unstable loop grows slowly (2.9/s at 1.1×),
    and the plant's Coulomb friction holds it: bounded at 9.6 ms with it,
    diverging without it. The analysis leaves the friction out."""
    smooth = ("simulation.plant.motors.A.coulomb=0", "simulation.plant.motors.B.coulomb=0")
    _assert_agrees(sweep("two_robot_1d.yaml", ((1, 1.1),), smooth), "sample_time", crossing=False)


@pytest.mark.slow
def test_two_robot_gain_sweep_agrees_with_the_simulation():
    T = 0.005
    K_star = gain_boundary("two_robot_1d.yaml", 1, "K_p", T)
    given = analysed("two_robot_1d.yaml", []).tuning.of(1)["K_p"]
    assert given < K_star
    rows = []
    for K in (given, 1.5 * K_star):
        # the limit's hold controller keeps its own gains (it holds the same
        # mode): only the task function's K_p crosses
        # at 5 ms the grasp's phase margin is 16.4° since issue 29 feeds its
        # force back twice: 15° keeps the given K_p's verdict "ok"
        rows.append((K, *sample_time_point("two_robot_1d.yaml", T, [f"functions[1].gains.K_p={K!r}",
                                                                    *BEFORE_RETUNE,
                                                                    "numerics.min_phase_margin_deg=15"])))
    _assert_agrees(rows, "K_p")


# grasp18's boundary is its grasp's whole loop (2.27 ms), where the margins'
# boundary and stability's coincide: the tests take points on either side.
# The plant-input sensitivity bound (issue 29) is a robustness requirement:
# with it the margins' boundary falls below 0.9× stability's, a point in the
# margin band; these sweeps judge stability against the simulation, without it
ANY_SENSITIVITY = ("numerics.max_sensitivity=1000",)


@pytest.mark.slow
def test_grasp18_diverges_where_check_finds_a_mode_unstable():
    _assert_agrees(sweep("grasp18.yaml", ((1, 1.1), (1, 1.4)), ANY_SENSITIVITY), "sample_time", crossing=False)


@pytest.mark.slow
def test_grasp18_stays_bounded_where_check_passes():
    # below the margins' boundary: with the force fed back three times
    # (issue 29) the grasp's per-mode gain margin falls short at 2.04 ms,
    # before the whole loop's 2.27 ms, so 0.9× stability's is in the band
    _assert_agrees(sweep("grasp18.yaml", ((0, 0.8), (0, 0.95)), ANY_SENSITIVITY), "sample_time", crossing=False)


if __name__ == "__main__":
    table = ((0, 0.5), (0, 0.8), (0, 1.2), (1, 0.9), (1, 1.1), (1, 1.4))
    for spec in sys.argv[1:] or ("two_robot_1d.yaml", "grasp18.yaml"):
        margins, unstable = boundaries(spec)
        print(f"{spec}: check refuses from {margins * 1e3:.3f} ms, a loop is unstable from "
              f"{unstable * 1e3:.3f} ms\n  sample time → check's verdict → simulation")
        for T, said, diverged, share in sweep(spec, table):
            print(f"  {T * 1e3:8.3f} ms  {said:<9} {'DIVERGES' if diverged else 'bounded':<9} "
                  f"(saturated {share:.0%} of the last half)")
        sys.stdout.flush()
