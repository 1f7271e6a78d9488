"""What a function kind is: its law, once, and the properties the stages ask of it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

from fmcc.schemes.function_modes.kinds.law import SIGNALS, Term


def _no_compliance(gains: Mapping[str, float]) -> float:
    return 0.0


@dataclass(frozen=True)
class FunctionKind:
    """A function kind (Fig. 10). Stages ask the kind, never test its name."""
    name: str
    #: the law as the paper writes it (docs/design-choices.md)
    equation: str
    #: u, an acceleration, over the signals and gains of kinds/law.py
    law: Term
    #: what the mode's reference sets, and so the loop a bandwidth tunes
    #: (tune.py) and the stability analysis closes (analysis/stability.py):
    #: "position" x, "velocity" ẋ, or "force" (the contact force; such a
    #: kind is force-controlled: no position reference, so a limit drive
    #: never moves it and the harness holds it in a joint-space move)
    output: str
    #: whether the reference is the mode's position when the role starts
    #: (x_latched) rather than the caller's
    latched: bool = False
    #: x_latched = x − compliance(gains)·f at the switch, so that the command
    #: does not jump (0 for all but spring coupling)
    compliance: Callable[[Mapping[str, float]], float] = _no_compliance
    #: whether the harness checks that the function tracks its moving
    #: reference again once a limit that displaced it lets go (emit/harness.py)
    release_checked: bool = False
    #: what the function is to a measured step's figures (plan/steps.py,
    #: SEGMENT_KINDS): "spring", "rigid", "grasping", or None (not measured)
    figure: str | None = None

    @property
    def force_controlled(self) -> bool:
        return self.output == "force"

    def command(self, gains: Mapping[str, float], x: Any, dx: Any, force: Any, ref: Any, latched: Any) -> Any:
        """u of the law for these signals (floats, or CasADi symbols), in the
        order of operations the generated C uses."""
        return self.law.value(gains, {"x": x, "dx": dx, "force": force, "ref": ref, "latched": latched})

    def c_expression(self, gains: Mapping[str, float], signals: Mapping[str, str]) -> str:
        """The law as C, gains as literals, signals as ``signals`` names them."""
        return self.law.c(gains, signals)

    def signals(self) -> tuple[str, ...]:
        """The signals the law reads, in :data:`SIGNALS`'s order."""
        used = self.law.signals()
        return tuple(name for name in SIGNALS if name in used)

    def linear(self, gains: Mapping[str, float]) -> tuple[float, float, float]:
        """(k_x, k_v, k_f) of u = −k_x x − k_v ẋ + k_f f + (terms in the
        reference and latched position), the law's coefficients for the
        stability analysis (``0.0 −`` and ``+ 0.0`` make a zero positive)."""
        return (0.0 - self.law.slope("x", gains), 0.0 - self.law.slope("dx", gains),
                self.law.slope("force", gains) + 0.0)

    def gains(self) -> frozenset[str]:
        """The names of the gains the law takes."""
        return self.law.gains()
