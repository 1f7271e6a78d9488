"""The shape of a function kind's control law."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from fmcc.codegen.cfloat import c_number


@dataclass(frozen=True)
class FunctionLaw:
    """``command(g, x, dx, force, ref, latched)`` for the reference;
    ``c_template`` for the generator, a format string over the same names
    (gains as ``{K_p}`` …, signals as ``{x}`` …)."""
    kind: str
    equation: str
    command: Callable[..., float]
    c_template: str
    #: for latched kinds: x_latched = x − compliance(gains)·f at the switch, so
    #: that the command does not jump (0 for all but spring coupling)
    compliance: Callable[[dict[str, float]], float] = lambda gains: 0.0

    def c_expression(self, gains: dict[str, float], signals: dict[str, str]) -> str:
        values = {k: c_number(v) for k, v in gains.items()}
        values.update(signals)
        return self.c_template.format(**values)
