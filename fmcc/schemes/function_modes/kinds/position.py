"""Position tracking: a PD law on the caller's reference."""

from fmcc.schemes.function_modes.kinds.base import FunctionKind
from fmcc.schemes.function_modes.kinds.law import K_p, K_v, dx, ref, x

POSITION = FunctionKind(
    "position",
    "u = K_p (x_ref − x) − K_v ẋ: the mode tracks the caller's reference",
    K_p * (ref - x) - K_v * dx,
    output="position",
    # the only kind whose reference moves under a position loop: once a limit
    # lets go, it must catch up within its lag K_v/K_p per unit of speed
    release_checked=True)
