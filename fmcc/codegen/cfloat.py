"""Printing numbers for C so that they read back exactly."""

from __future__ import annotations

import math


def c_number(value: float) -> str:
    """A C double literal that round-trips (``repr`` is shortest-exact)."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"cannot print non-finite {value} into C")
    text = repr(value)
    if "e" not in text and "." not in text:
        text += ".0"
    return text


#: significant digits of a value computed in floating point (NumPy, BLAS,
#: libm) that a generated file embeds: such a value's last bits differ from
#: one CPU's kernels to another's, and a generated file must not
#: (docs/reproducibility.md). Ten digits keep the rounding (5e-11 relative)
#: far inside every tolerance the harness checks such a value against.
STATED_DIGITS = 10


def c_stated(value: float, digits: int = STATED_DIGITS) -> str:
    """A C double literal of ``value`` rounded to ``digits`` significant
    digits: the same text on any machine unless the machines' results
    straddle a rounding boundary (a difference of k ulps does so with a
    chance of about k·1e-16/1e-10 per value)."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"cannot print non-finite {value} into C")
    return c_number(float(f"{value:.{digits - 1}e}"))
