"""What is measured per step of a scenario (one step = one role switch to
the next), shared by ``fmcc simulate`` and the generated harness.

* interference ratio: the largest peak-to-peak motion of the role's
  rigid-coupling modes, divided by the largest peak-to-peak motion of its
  spring-coupling modes, both over the step less its first ``SETTLE`` seconds
  and only over modes of the spring-coupled modes' unit (metres are not
  compared with radians). None for a step with no spring-coupled mode.
* grasp force error: the mean |applied force − reference| of the role's
  grasping functions over the same window.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from fmcc.schemes.function_modes.kinds import KINDS

if TYPE_CHECKING:
    from fmcc.schemes.function_modes.ir import SystemIR

#: seconds after a role switch that the figures leave out (the switch transient)
SETTLE = 0.1


@dataclass(frozen=True)
class StepPlan:
    name: str
    role: int
    start: float
    stop: float
    spring: tuple[int, ...]      # function indices
    rigid: tuple[int, ...]
    grasping: tuple[int, ...]
    max_ratio: float | None

    @property
    def window_start(self) -> float:
        return min(self.start + SETTLE, self.stop)


def latched_only_switch(ir: SystemIR, before: int, after: int) -> bool:
    """Whether switching roles changes only functions whose references are
    latched at the switch: such a switch must be bumpless."""
    def others(role):
        return {f for f in ir.roles[role].functions if not ir.functions[f].latched}
    return others(before) == others(after)


def plan_steps(ir: SystemIR) -> list[StepPlan]:
    sim = ir.simulation
    bounds = dict(sim.interference)
    times = [t for t, _ in sim.role_schedule] + [sim.duration]
    plans = []
    for (start, r), stop in zip(sim.role_schedule, times[1:]):
        role = ir.roles[r]
        functions = {f: ir.functions[f] for f in role.functions}

        def measured_as(figure: str) -> tuple[int, ...]:
            return tuple(f for f, fn in functions.items() if KINDS[fn.kind].figure == figure)
        spring = measured_as("spring")
        units = {functions[f].unit for f in spring}
        # a rigid coupling is measured beside a spring coupling of its unit
        rigid = tuple(f for f in measured_as("rigid") if functions[f].unit in units)
        grasping = measured_as("grasping")
        plans.append(StepPlan(role.name, r, start, stop, spring, rigid, grasping, bounds.get(r)))
    return plans
