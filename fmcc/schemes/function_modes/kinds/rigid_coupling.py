"""Rigid coupling: the mode is held where it was when its role started."""

from fmcc.schemes.function_modes.kinds.base import FunctionKind
from fmcc.schemes.function_modes.kinds.law import K_p, K_v, dx, latched, x

RIGID_COUPLING = FunctionKind(
    "rigid_coupling",
    "u = K_p (x_latched − x) − K_v ẋ: the mode is held where it was when the role started",
    K_p * (latched - x) - K_v * dx,
    output="position", latched=True,
    # measured as the rigid partner of a spring coupling of its unit (plan/steps.py)
    figure="rigid")
