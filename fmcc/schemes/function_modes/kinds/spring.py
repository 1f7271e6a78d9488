"""Spring coupling: a virtual spring-damper that yields to external force."""

from fmcc.schemes.function_modes.kinds.base import FunctionLaw

SPRING_COUPLING = FunctionLaw(
    "spring_coupling",
    "u = K_p (x_latched − x) − K_v ẋ + K_f f: at rest x = x_latched + (K_f/K_p) f",
    lambda g, x, dx, force, ref, latched: g["K_p"] * (latched - x) - g["K_v"] * dx + g["K_f"] * force,
    "{K_p} * ({latched} - {x}) - {K_v} * {dx} + {K_f} * {force}",
    # latching x − (K_f/K_p) f takes the force at the switch as the spring's
    # preload: the command is continuous and the mode yields to changes of force
    compliance=lambda g: g["K_f"] / g["K_p"])
