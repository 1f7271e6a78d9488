"""Derive: IR → CasADi functions and exact constant matrices."""

from fmcc.derive.derive import DerivedSystem, derive

__all__ = ["DerivedSystem", "derive"]
