"""The computed-torque baseline (reference/baselines.py; issue 29): its
model is the plant's where the plant is nominal, it is the DOB-off law
where there are no links, and on grasp18 it decouples what DOB off does
not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
GRASP18 = ROOT / "specs" / "grasp18.yaml"
TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"


def _analysed(spec, overrides=()):
    from fmcc.schemes import load
    loaded = load(spec, list(overrides))
    return loaded.scheme.analyse(loaded)


def test_the_model_is_the_plants_where_the_plant_is_nominal():
    from fmcc.schemes.function_modes.derive.plant import link_terms, model_terms
    a = _analysed(GRASP18, ["simulation.plant.motor_defaults.inertia_factor=1",
                            "simulation.plant.link_mass_factor=1"])
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = np.array(a.ir.nominal_q_r) + rng.normal(scale=0.05, size=a.ir.M)
        dq = rng.normal(size=a.ir.M)
        mass, bias, gravity = (np.asarray(v, dtype=float) for v in model_terms(a.ir)(q, dq))
        plant_mass, plant_bias = (np.asarray(v, dtype=float) for v in link_terms(a.ir)(q, dq))
        np.testing.assert_allclose(mass, plant_mass, rtol=1e-12)
        np.testing.assert_allclose(bias, plant_bias, rtol=1e-12, atol=1e-15)
        # the links couple the twin drives: M̂ is not J_n's diagonal
        off = mass - np.diag(np.diag(mass))
        assert np.abs(off).max() > 1e-3 * np.abs(np.diag(mass)).max()
        assert np.abs(gravity).max() > 0
    # and the spec's plant (rotors ×1.3, links ×1.1) is not the model
    spec = _analysed(GRASP18)
    q = np.array(spec.ir.nominal_q_r)
    assert not np.allclose(np.asarray(model_terms(spec.ir)(q, q * 0)[0]),
                           np.asarray(link_terms(spec.ir)(q, q * 0)[0]))


def test_without_links_it_is_the_dob_off_law_with_friction():
    from fmcc.schemes.function_modes.reference.baselines import ComputedTorque
    a = _analysed(TWO_ROBOT)
    controller = ComputedTorque(a.ir, a.tuning)
    accel, dq = np.array([2.0, -3.0]), np.array([0.1, -0.2])
    q = np.array(a.ir.nominal_q_r)
    np.testing.assert_allclose(controller.torque_reference(accel, np.array([5.0, 5.0]), q, dq),
                               controller.J_n * accel + controller.friction(dq), rtol=1e-12)


@pytest.mark.slow
def test_on_grasp18_computed_torque_decouples_what_dob_off_does_not():
    """The interference ratios of step 3 (pitching), on the NumPy reference
    over the step's first 0.5 s, less the first 0.1 s (``benchmarks/baselines.py``
    gives the whole table): computed torque's (measured 10.9 %) well below
    DOB off's (21.6 %), since it removes the links' coupled inertia."""
    import sys
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from baselines import run
    short = ["simulation.duration=3.5"]
    off, computed = (run(GRASP18, short, c) for c in ("dob_off", "computed_torque"))
    ratio = lambda r: next(s for s in r["steps"] if s["name"] == "step3")["interference_ratio"]  # noqa: E731
    assert ratio(computed) < 0.7 * ratio(off), (ratio(computed), ratio(off))
