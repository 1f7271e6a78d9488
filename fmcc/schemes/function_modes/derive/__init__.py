"""Derive: IR → CasADi functions and exact constant matrices."""

from fmcc.schemes.function_modes.derive.derive import DerivedSystem, derive

__all__ = ["DerivedSystem", "derive"]
