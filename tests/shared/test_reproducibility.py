"""The committed generated/ equals a fresh compile on any x86-64 machine
(docs/reproducibility.md): no byte of a generated file depends on the last
bits of a NumPy, BLAS or libm result.

Values computed in floating point by the analysis (the limit drives' moves,
the virtual-arm checkpoints' reference outputs and the H tolerance) are
embedded at a stated precision (fmcc.codegen.cfloat.c_stated). Another CPU's
kernels change such a value by a few ulps; this test plays that machine: it
perturbs each of those values by up to 64 ulps, in a seeded random direction,
and requires the very same bytes — without relying on the machine that wrote
the goldens.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import ROOT, SPEC_NAMES
from fmcc.codegen.cfloat import STATED_DIGITS, c_stated
from fmcc.schemes import load

#: how far another machine's kernels are allowed to move a value (ulps)
ULPS = 64


def _nudge(rng, value: float) -> float:
    """value moved by up to ULPS ulps; an exact zero stays zero: the analysis
    writes it (a drive's function that does not move), no kernel computes it."""
    if value == 0.0:
        return value
    return float(value + rng.integers(-ULPS, ULPS + 1) * np.spacing(value))


def _perturbed_function_plan(plan, rng):
    def drive(d):
        if d is None:
            return None
        return dataclasses.replace(d, moves=tuple((f, latched, _nudge(rng, delta))
                                                  for f, latched, delta in d.moves))
    return dataclasses.replace(plan, drives=tuple(drive(d) for d in plan.drives),
                               singular=drive(plan.singular))


def _perturbed_varm_plan(plan, rng):
    return dataclasses.replace(
        plan, h_tolerance=_nudge(rng, plan.h_tolerance),
        checkpoints=tuple(dataclasses.replace(c, output=tuple(_nudge(rng, v) for v in c.output))
                          for c in plan.checkpoints))


def _generate_both_ways(name: str):
    loaded = load(ROOT / "specs" / f"{name}.yaml")
    analysed = loaded.scheme.analyse(loaded)
    rng = np.random.default_rng(sum(map(ord, name)))
    if loaded.scheme.name == "virtual_arms":
        from fmcc.schemes.virtual_arms.emit.generate import generate
        from fmcc.schemes.virtual_arms.pipeline import plan_harness
        plan = plan_harness(analysed)
        return (generate(analysed.derived, plan),
                generate(analysed.derived, _perturbed_varm_plan(plan, rng)))
    from fmcc.schemes.function_modes.emit.generate import generate
    from fmcc.schemes.function_modes.pipeline import plan_harness
    plan = plan_harness(analysed)
    if plan is None:
        pytest.skip("no simulation section: no harness plan")
    return generate(analysed, plan), generate(analysed, _perturbed_function_plan(plan, rng))


@pytest.mark.parametrize("name", SPEC_NAMES)
def test_generated_files_do_not_depend_on_the_last_bits_of_computed_values(name):
    here, elsewhere = _generate_both_ways(name)
    assert here.keys() == elsewhere.keys()
    differ = [f for f in here if here[f] != elsewhere[f]]
    assert not differ, f"{differ} change when computed values move by {ULPS} ulps"


def test_stated_precision_rounds_to_its_digits_and_reads_back():
    assert c_stated(1.0051022978539803) == c_stated(1.00510229785398) == "1.005102298"
    assert float(c_stated(-2.5e-7)) == -2.5e-7
    assert float(c_stated(123456789012.0)) == 123456789000.0
    value = 0.1234567890123
    assert abs(float(c_stated(value)) - value) <= 0.5 * 10 ** (1 - STATED_DIGITS) * abs(value)
