"""Spring coupling: a virtual spring-damper that yields to external force."""

from fmcc.schemes.function_modes.kinds.base import FunctionKind
from fmcc.schemes.function_modes.kinds.law import K_f, K_p, K_v, dx, force, latched, x

SPRING_COUPLING = FunctionKind(
    "spring_coupling",
    "u = K_p (x_latched − x) − K_v ẋ + K_f f: at rest x = x_latched + (K_f/K_p) f",
    K_p * (latched - x) - K_v * dx + K_f * force,
    output="position", latched=True,
    # latching x − (K_f/K_p) f takes the force at the switch as the spring's
    # preload: the command is continuous and the mode yields to changes of force
    compliance=lambda gains: gains["K_f"] / gains["K_p"],
    figure="spring")
