"""Limits that release (issue 15): a hold parks its variable a hair outside
the bound; the limit must release once the task pulls back, must not
re-engage while the variable comes back in, and the harness must see the
displaced function track again."""

from __future__ import annotations

import numpy as np
import pytest

from fmcc.build import build, run_harness
from fmcc.codegen.write import write_directory
from fmcc.scheme import compile_files
from fmcc.schemes.function_modes.scheme import analyse
from fmcc.schemes.function_modes.reference import step
from fmcc.schemes.function_modes.reference.simulate import simulate

from conftest import ROOT

SPEC = ROOT / "tests" / "function_modes" / "specs" / "pull_back.yaml"
CHECK = "move_x tracks again after its limit's cause is gone"


@pytest.fixture(scope="module")
def limit():
    """pull_back's A_position: lower bound -0.15 on motor A, row [1, 0]."""
    (lim,) = analyse(SPEC).ir.limits
    return lim


def old_rule(limits, limit_active, values, dx_L, T_L, nominal, tol, released=None):
    """The rule before issue 15: release when the task pulls inward and the
    value is within its bound; engage whenever the value is outside."""
    for i, lim in enumerate(limits):
        side = limit_active[i]
        if side and nominal is not None:
            noise = tol * float(np.abs(T_L[i]) @ np.abs(nominal))
            inside = values[i] <= lim.upper if side > 0 else values[i] >= lim.lower
            if -side * (T_L[i] @ nominal) > noise and inside:
                limit_active[i] = 0
    for i, lim in enumerate(limits):
        if not limit_active[i]:
            limit_active[i] = 1 if values[i] > lim.upper else -1 if values[i] < lim.lower else 0


def decide(rule, lim, active: int, value: float, rate: float, task_accel: float) -> int:
    """limit_active after one release-and-detection by rule, for pull_back's
    limit with the task's own acceleration of motor A task_accel."""
    sides = np.array([active])
    rule((lim,), sides, np.array([value]), np.array([rate]), np.array([[1.0, 0.0]]),
         np.array([task_accel, 0.0]), 1e-9)
    return int(sides[0])


def test_the_band_is_a_share_of_the_bounds_width(limit):
    assert limit.release_band == pytest.approx(1e-3 * (0.5 - -0.15))
    (wider,) = analyse(SPEC, ["numerics.release_band=0.01"]).ir.limits
    assert wider.release_band == pytest.approx(10 * limit.release_band)


def test_a_hold_parked_a_hair_outside_releases_when_the_task_pulls_back(limit):
    hair = limit.lower - 5e-7   # where pull_back's hold sits at 3.2 s
    # the task accelerates A inward (+): released; the old rule keeps it
    assert decide(step.release_and_detect, limit, -1, hair, 1e-7, 2.0) == 0
    assert decide(old_rule, limit, -1, hair, 1e-7, 2.0) == -1
    # the task still pushes outward: held, by both
    assert decide(step.release_and_detect, limit, -1, hair, 1e-7, -2.0) == -1
    # beyond the band the limit keeps the variable even when the task pulls
    assert decide(step.release_and_detect, limit, -1, limit.lower - 2 * limit.release_band, 0.0, 2.0) == -1


def test_a_release_does_not_re_engage_while_the_variable_comes_back(limit):
    outside = limit.lower - 0.5 * limit.release_band
    # released, within the band, moving inward: stays released even when
    # the task decelerates it (the old rule re-engages at once)
    assert decide(step.release_and_detect, limit, 0, outside, 0.01, -1.0) == 0
    assert decide(old_rule, limit, 0, outside, 0.01, -1.0) == -1
    # pulled in, not yet moving: stays released
    assert decide(step.release_and_detect, limit, 0, outside, 0.0, 2.0) == 0
    # stopped and pushed outward again: engages; and beyond the band always
    assert decide(step.release_and_detect, limit, 0, outside, 0.0, -1.0) == -1
    assert decide(step.release_and_detect, limit, 0, limit.lower - 2 * limit.release_band, 0.01, 2.0) == -1


def test_an_engagement_holds_while_the_hold_brakes_harder_than_the_task(limit):
    """Tracking a ramp the task's own acceleration is about zero, of either
    sign: at the crossing the hold brakes the outward motion far harder, so
    the limit engages and stays (else it would chatter at every crossing)."""
    crossing = limit.lower - 1e-5
    assert decide(step.release_and_detect, limit, 0, crossing, -0.2, 0.01) == -1
    assert decide(step.release_and_detect, limit, -1, crossing, -0.2, 0.01) == -1


def _harness(tmp_path, overrides=()):
    directory = tmp_path / "generated"
    write_directory(compile_files(analyse(SPEC, overrides)), directory)
    build(directory)
    return run_harness(directory, "--scenario")


def _line(run, text):
    (line,) = [l for l in run.stdout.splitlines() if text in l]
    return line


def test_harness_sees_the_displaced_function_track_again(tmp_path):
    run = _harness(tmp_path)
    assert run.returncode == 0 and run.failed == 0, run.stdout
    assert _line(run, CHECK).startswith("PASS"), run.stdout


def test_harness_check_fails_when_release_needs_the_value_inside(tmp_path):
    """With no band the release asks for the value within its bound (the old
    rule's test): the hold parked outside never gives it, move_x stays
    displaced until the push at 3.2 s knocks A inside, and the check fails."""
    run = _harness(tmp_path, ["numerics.release_band=0"])
    line = _line(run, CHECK)
    assert line.startswith("FAIL") and run.failed >= 1, run.stdout
    # without the push nothing releases it before the end
    run = _harness(tmp_path / "no_push", ["numerics.release_band=0",
                                          "simulation.plant.external_forces[0].force=0"])
    assert "still not tracking at the end" in _line(run, CHECK), run.stdout


@pytest.mark.slow   # the NumPy closed loop, twice: a minute or two
def test_reference_with_the_old_rule_stays_active_after_the_pull_back(monkeypatch):
    """The reference over the pull-back (to 2.8 s; the cause goes at 2.24 s,
    the reference is back at 0 at 2.5 s): with today's rule the limit has
    released and move_x tracks within its check's 5 mm; with the old rule
    monkeypatched in, the limit is still active and move_x still displaced,
    0.1 m from its reference."""
    analysed = analyse(SPEC, ["simulation.duration=2.8"])
    new = simulate(analysed.derived, analysed.tuning)
    monkeypatch.setattr(step, "release_and_detect", old_rule)
    old = simulate(analysed.derived, analysed.tuning)
    move = 1   # move_x's column and role slot
    assert new.group("slot")[-1, move] == -1 and old.group("slot")[-1, move] == 0
    assert abs(new.group("x")[-1, move] - new.group("ref")[-1, move]) < 0.005
    assert abs(old.group("x")[-1, move] - old.group("ref")[-1, move]) > 0.09
