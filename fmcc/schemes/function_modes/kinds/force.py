"""Force control: the mode applies a force to the environment.

The environment pushes back with f (= −ref at equilibrium), so the force
error is ``ref + f``; the damping K_v may be 0 (spec.py's ForceGains).
"""

from fmcc.schemes.function_modes.kinds.base import FunctionKind
from fmcc.schemes.function_modes.kinds.law import K_f, K_v, dx, force, ref

FORCE = FunctionKind(
    "force",
    "u = K_f (f_ref + f) − K_v ẋ (K_v may be 0)",
    K_f * (ref + force) - K_v * dx,
    output="force")
