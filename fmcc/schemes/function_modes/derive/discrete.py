"""Discretisation of the observers and the pseudo-derivative (a choice the
paper leaves open; see docs/design-choices.md).

Every first-order stage ``ẏ = g (u − y)`` is discretised exactly under a
zero-order hold of its input: ``y[k+1] = y[k] + a (u[k] − y[k])`` with
``a = 1 − exp(−g T)``. Its derivative is taken as ``(y[k+1] − y[k]) / T``,
so the discrete gain that multiplies ``(u − y)`` is ``a / T``: it tends to g as
gT → 0 and makes the pseudo-derivative exact on ramps (no velocity bias).

The DOB of eq. 10 is written without differentiating the velocity:
``τ̂_dis = LPF_dis(τ_ref + g′ J_n ω̂) − g′ J_n ω̂`` with g′ = a_dis / T; the
reaction-force observer is the same filter at its own cutoff G_f, less the
identified friction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fmcc.schemes.function_modes.ir import SystemIR


@dataclass(frozen=True)
class Stage:
    """One discretised first-order stage."""
    a: float      # 1 − exp(−g T)
    gain: float   # a / T

    @classmethod
    def of(cls, cutoff: float, sample_time: float) -> "Stage":
        a = -math.expm1(-cutoff * sample_time)
        return cls(a, a / sample_time)


@dataclass(frozen=True)
class Filters:
    velocity: Stage
    disturbance: Stage
    reaction: Stage


def filters(ir: SystemIR) -> Filters:
    T = ir.sample_time
    return Filters(Stage.of(ir.observers.G_v, T), Stage.of(ir.observers.G_dis, T),
                   Stage.of(ir.observers.G_f, T))
