"""Velocity control (e.g. of virtual sum motors, against static friction)."""

from fmcc.schemes.function_modes.kinds.base import FunctionLaw

VELOCITY = FunctionLaw(
    "velocity",
    "u = K_v (ẋ_ref − ẋ)",
    lambda g, x, dx, force, ref, latched: g["K_v"] * (ref - dx),
    "{K_v} * ({ref} - {dx})")
