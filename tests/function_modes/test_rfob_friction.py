"""Issue 29, "the RFOB as the standard form": the reaction-force observer
removes the identified friction and gravity inside its low-pass filter
(fmcc_observers.h), and its Coulomb term fades out below
``friction.coulomb_speed`` (docs/runtime.md, "The observers").

tests/function_modes/specs/press_friction.yaml: a slider presses 10 N on a
table through a motor whose viscous and Coulomb friction are identified
(2 N Coulomb, smoothed over 1 mm/s as the plant's is). Measured on it, at
rest from 1.5 s under encoder noise of 2 µm (``harness --sample``), the
force estimate's peak to peak: 0.96 N (0.91 N of it the noise's own,
through the observer's J_n·g·dq); 1.52 N with sign(dq) (coulomb_speed 0);
6.2 N with the friction removed after the filter, as before, where the
check failed."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, run_in_process
from fmcc.trajectory import read_trajectory
from fmcc.schemes.function_modes.constants import theta_size

SPEC = ROOT / "tests" / "function_modes" / "specs" / "press_friction.yaml"
#: the identified (and true) Coulomb friction of the slider (N)
COULOMB = 2.0
#: the encoder's noise (m, std per sample)
NOISE = 2e-6
#: the plant's factors at nominal (theta_size(1)), then position noise,
#: current noise, delay, jitter, seed (harness --sample)
NOMINAL = ["1"] * theta_size(1)


def _harness(tmp_path: Path, *overrides: str) -> Path:
    directory = tmp_path / "press_friction"
    sets = [a for o in overrides for a in ("--set", o)]
    done = run_in_process("compile", SPEC, "-o", directory, *sets)
    assert done.returncode == 0, done.stderr
    subprocess.run(["make", "-s", "-C", str(directory), "harness"], check=True, capture_output=True)
    return directory


def _at_rest(directory: Path, noise: float, tmp_path: Path):
    trajectory = tmp_path / "run.trajectory"
    run = subprocess.run(["./harness", "--sample", str(trajectory), *NOMINAL, repr(noise), "0", "0", "0", "7"],
                         cwd=directory, capture_output=True, text=True)
    table = read_trajectory(trajectory)
    rest = table.t >= 1.5
    return run, table.group("f")[rest, 0], table.group("f_true")[rest, 0]


def test_the_identified_friction_leaves_the_estimate_on_the_truth_at_rest(tmp_path):
    """Without noise the arm creeps to rest (dq ~ 1e-5 m/s): the smoothed
    Coulomb, as identified, is the plant's own there, so the estimate and
    the true push agree to 0.05 N (with sign(dq) they part by 1.9 N: the
    observer removes 2 N of sliding friction from a motor that is not
    sliding)."""
    run, estimate, truth = _at_rest(_harness(tmp_path), 0.0, tmp_path)
    assert run.stdout.rstrip().endswith("2 passed, 0 failed"), run.stdout
    assert np.max(np.abs(estimate - truth)) < 0.05
    assert abs(np.mean(estimate) - 10.0) < 0.05


@pytest.mark.parametrize("speed", ["1.0e-3", "0.0"])
def test_encoder_noise_at_rest_reaches_the_force_loop_filtered(tmp_path, speed):
    """Under 2 µm of encoder noise sign(dq) toggles every few samples. Inside
    the filter the toggles of ±2 N are averaged: the estimate's ripple at
    rest stays below the Coulomb friction itself, and the force check
    passes on estimate and truth (after the filter they reached the loop
    whole: 6.2 N peak to peak, and the check failed)."""
    directory = _harness(tmp_path, f"arm_types[0].motors[0].friction.coulomb_speed={speed}")
    run, estimate, truth = _at_rest(directory, NOISE, tmp_path)
    assert run.stdout.rstrip().endswith("2 passed, 0 failed"), run.stdout
    assert np.ptp(estimate) < COULOMB, np.ptp(estimate)
    assert abs(np.mean(truth) - 10.0) < 0.2
