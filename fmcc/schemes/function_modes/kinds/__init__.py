"""The control laws of task functions: one handler a kind, in one table.

The paper's Fig. 10 gives block diagrams (rigid coupling, velocity control,
spring coupling, grasping) that the copy lacks; each handler here states its
law explicitly, once for the NumPy reference and once as the C expression the
generator emits. Conventions: ``x``, ``dx`` are the mode's position and
velocity (x_f = fTa x_a, ẋ_f = fTr ẋ_r); ``force`` is f_f = fTa f_a, the force
the environment exerts on the mode; ``ref`` the caller's reference; ``latched``
the mode's position when the role started. The result u is an acceleration.
"""

from __future__ import annotations

from fmcc.schemes.function_modes.kinds.base import FunctionLaw
from fmcc.schemes.function_modes.kinds.force import FORCE, GRASPING
from fmcc.schemes.function_modes.kinds.position import POSITION, RIGID_COUPLING
from fmcc.schemes.function_modes.kinds.spring import SPRING_COUPLING
from fmcc.schemes.function_modes.kinds.velocity import VELOCITY

LAWS: dict[str, FunctionLaw] = {law.kind: law for law in (
    RIGID_COUPLING, SPRING_COUPLING, POSITION, VELOCITY, GRASPING, FORCE)}

__all__ = ["FunctionLaw", "LAWS"]
