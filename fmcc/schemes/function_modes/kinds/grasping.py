"""Grasping: squeeze an object with a force, damped.

The mode applies ``ref`` to the object; the object pushes back with f
(= −ref at equilibrium), so the force error is ``ref + f``. The damping makes
the arms close on the object at the bounded speed K_f·ref/K_v instead of
accelerating in free space.
"""

from fmcc.schemes.function_modes.kinds.base import FunctionKind
from fmcc.schemes.function_modes.kinds.law import K_f, K_v, dx, force, ref

GRASPING = FunctionKind(
    "grasping",
    "u = K_f (f_ref + f) − K_v ẋ",
    K_f * (ref + force) - K_v * dx,
    output="force",
    figure="grasping")
