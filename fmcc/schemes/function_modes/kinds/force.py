"""Force-controlled kinds: grasping and plain force control.

The mode applies ``ref`` to the environment; the environment pushes back with
f (= −ref at equilibrium), so the force error is ``ref + f``. Grasping adds
velocity damping so that the arms close on an object at the bounded speed
K_f·ref/K_v instead of accelerating in free space.
"""

from fmcc.schemes.function_modes.kinds.base import FunctionLaw

GRASPING = FunctionLaw(
    "grasping",
    "u = K_f (f_ref + f) − K_v ẋ",
    lambda g, x, dx, force, ref, latched: g["K_f"] * (ref + force) - g["K_v"] * dx,
    "{K_f} * ({ref} + {force}) - {K_v} * {dx}")

FORCE = FunctionLaw(
    "force",
    "u = K_f (f_ref + f) − K_v ẋ (K_v may be 0)",
    lambda g, x, dx, force, ref, latched: g["K_f"] * (ref + force) - g["K_v"] * dx,
    "{K_f} * ({ref} + {force}) - {K_v} * {dx}")
