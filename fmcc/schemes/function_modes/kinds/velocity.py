"""Velocity control (e.g. of virtual sum motors, against static friction)."""

from fmcc.schemes.function_modes.kinds.base import FunctionKind
from fmcc.schemes.function_modes.kinds.law import K_v, dx, ref

VELOCITY = FunctionKind(
    "velocity",
    "u = K_v (ẋ_ref − ẋ)",
    K_v * (ref - dx),
    output="velocity")
