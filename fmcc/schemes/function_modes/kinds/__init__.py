"""The function kinds (Fig. 10): one module a kind, holding its law once.

The paper's Fig. 10 gives block diagrams (rigid coupling, velocity control,
spring coupling, grasping) that the copy lacks; each kind's module states its
law explicitly, as one expression (law.py) that the NumPy reference and the
analysis evaluate and the generator prints as C, together with what the
other stages ask of the kind (base.py: its output, whether it is latched, its
compliance, its release check, its figure). Conventions: ``x``, ``dx`` are the
mode's position and velocity (x_f = fTa x_a, ẋ_f = fTr ẋ_r); ``force`` is
f_f = fTa f_a, the force the environment exerts on the mode; ``ref`` the
caller's reference; ``latched`` the mode's position when the role started.
The result u is an acceleration.
"""

from __future__ import annotations

from fmcc.schemes.function_modes.kinds.base import FunctionKind
from fmcc.schemes.function_modes.kinds.force import FORCE
from fmcc.schemes.function_modes.kinds.grasping import GRASPING
from fmcc.schemes.function_modes.kinds.law import SIGNALS
from fmcc.schemes.function_modes.kinds.position import POSITION
from fmcc.schemes.function_modes.kinds.rigid_coupling import RIGID_COUPLING
from fmcc.schemes.function_modes.kinds.spring_coupling import SPRING_COUPLING
from fmcc.schemes.function_modes.kinds.velocity import VELOCITY

#: every kind by the name a spec gives it (spec.py's ``kind:`` literals)
KINDS: dict[str, FunctionKind] = {kind.name: kind for kind in (
    RIGID_COUPLING, SPRING_COUPLING, POSITION, VELOCITY, GRASPING, FORCE)}


def command_lines(functions, tuning) -> tuple[list[str], list[str]]:
    """One C statement per task function (FunctionIR), ``u[f] = <its law>;``
    with its gains from ``tuning`` (tune.py) as literals and each signal as
    the element ``f`` of the ``function_commands`` argument of its name; and
    the arguments no law reads (to be cast to void)."""
    lines, used = [], set()
    for f in functions:
        kind = KINDS[f.kind]
        signals = {name: f"{name}[{f.index}]" for name in SIGNALS}
        used.update(kind.signals())
        lines.append(f"u[{f.index}] = {kind.c_expression(tuning.of(f.index), signals)};  /* {f.name}: {f.kind} */")
    return lines, [name for name in SIGNALS if name not in used]


__all__ = ["KINDS", "FunctionKind", "SIGNALS", "command_lines"]
