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
