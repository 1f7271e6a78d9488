"""Position-controlled kinds: rigid coupling and position tracking (PD)."""

from fmcc.schemes.function_modes.kinds.base import FunctionLaw

RIGID_COUPLING = FunctionLaw(
    "rigid_coupling",
    "u = K_p (x_latched − x) − K_v ẋ: the mode is held where it was when the role started",
    lambda g, x, dx, force, ref, latched: g["K_p"] * (latched - x) - g["K_v"] * dx,
    "{K_p} * ({latched} - {x}) - {K_v} * {dx}")

POSITION = FunctionLaw(
    "position",
    "u = K_p (x_ref − x) − K_v ẋ: the mode tracks the caller's reference",
    lambda g, x, dx, force, ref, latched: g["K_p"] * (ref - x) - g["K_v"] * dx,
    "{K_p} * ({ref} - {x}) - {K_v} * {dx}")
