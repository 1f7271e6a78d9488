"""How far the true plant may be from the controller's model before a role's
whole closed loop goes unstable (issue 29, "robustness intervals";
docs/stability.md, "Robustness intervals").

At each role's rest point (closed_loop.py), with the controller as the spec
has it, three searches on the linearised loop:

* **Rotor inertia.** Every motor's true rotor inertia is s·J_n (J_n its
  nominal inertia, the DOB's and the reference's), the links as the
  simulated plant has them: the interval of s about 1 over which the loop
  stays stable. The simulated plant's own ratio (``inertia_factor``) is
  reported beside it, so a reader sees which side of the interval the
  scenario samples.
* **Torque constant.** Every motor's true torque constant is s·K_t,n: the
  plant's input matrix scaled by s, the same search.
* **Delay.** The current applied τ seconds after the sample it is computed
  at (computation and transport delay, the zero-order hold split within the
  sample, closed_loop.sampled_loop): the largest τ that keeps the loop
  stable, in seconds and in samples.
* **Margins at the motor currents** (margins.py): the loop broken at each
  motor's current, and the singular values of the input sensitivity.

Each search is a grid (geometric for the ratios, doubling from a quarter sample
for the delay) from the nominal point outwards to the first unstable value, then
bisection between it and the last stable one: the interval is the connected
one about the nominal point, not a claim about values beyond its first
unstable edge. An edge that the grid does not reach is reported as None
(stable out to the grid's end). The rest point is the simulated plant's: an
inertia does not move a static equilibrium, and a torque constant moves only
the holding current, whose change the linearisation leaves out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fmcc.schemes.function_modes.analysis.closed_loop import (NEUTRAL_RATE, Linearisation, LoopParts,
                                                              RestPoint, loop_parts, sampled_loop)
from fmcc.schemes.function_modes.analysis.margins import InputMargins, input_margins
from fmcc.schemes.function_modes.constants import theta_size
from fmcc.schemes.function_modes.derive.plant import plant_dynamics
from fmcc.spec.numeric import NumericalFailure

#: the ratio grid: from 1 outwards by this factor, up to RATIO_RANGE (and
#: down to 1 / RATIO_RANGE), then BISECTIONS halvings of the bracket
RATIO_STEP = 1.25
RATIO_RANGE = 10.0
BISECTIONS = 6
#: the delay grid: from a quarter sample, doubling up to DELAY_SAMPLES
#: samples (the loop's state grows by M per sample of delay)
DELAY_FIRST = 0.25
DELAY_SAMPLES = 8.0


@dataclass(frozen=True)
class Robustness:
    """A role's robustness intervals at its rest point (see the module docstring)."""
    role: int
    #: (lowest, highest) true/nominal rotor inertia ratio keeping the loop
    #: stable; an edge None: stable out to the grid's end; the whole None:
    #: unstable at the nominal inertia already
    inertia: tuple[float | None, float | None] | None
    #: the simulated plant's rotor inertia over nominal (min, max over motors)
    plant_inertia: tuple[float, float]
    torque_constant: tuple[float | None, float | None] | None
    #: the largest delay (s) keeping it stable; None: stable up to the grid's
    #: end (DELAY_SAMPLES); 0: unstable without delay
    delay_margin: float | None
    sample_time: float
    #: the margins at the motor currents (margins.py)
    inputs: InputMargins | None = None
    #: the simulated plant's torque constant over nominal (min, max over motors)
    plant_torque_constant: tuple[float, float] = (1.0, 1.0)

    def as_json(self, ir) -> dict:
        def short(v):
            return None if v is None else float(f"{v:.4g}")

        def interval(pair):
            return None if pair is None else [short(pair[0]), short(pair[1])]
        return {"role": ir.roles[self.role].name,
                "inertia_ratio": interval(self.inertia),
                "plant_inertia_ratio": interval(self.plant_inertia),
                "torque_constant_ratio": interval(self.torque_constant),
                "plant_torque_constant_ratio": interval(self.plant_torque_constant),
                "delay_margin_s": short(self.delay_margin),
                "delay_margin_samples": short(None if self.delay_margin is None
                                              else self.delay_margin / self.sample_time),
                "delay_searched_samples": DELAY_SAMPLES,
                "motor_inputs": None if self.inputs is None else self.inputs.as_json(ir)}


def _stable(A: np.ndarray, T: float) -> bool:
    radius = float(np.max(np.abs(np.linalg.eigvals(A))))
    return math.log(max(radius, 1e-300)) / T < NEUTRAL_RATE


def _edge(stable, start: float, outward: float, end: float, bisections: int = BISECTIONS) -> float | None:
    """The first value from ``start`` (stable) towards ``end`` at which
    ``stable`` fails, stepping geometrically by ``outward`` and bisecting
    the last bracket; None when it holds up to ``end``."""
    inside, value = start, start
    while True:
        value = value * outward
        if (outward > 1 and value > end) or (outward < 1 and value < end):
            value = end
        if not stable(value):
            break
        if value == end:
            return None
        inside = value
    outside = value
    for _ in range(bisections):
        middle = math.sqrt(inside * outside)
        inside, outside = (middle, outside) if stable(middle) else (inside, middle)
    return inside


def _interval(stable) -> tuple[float | None, float | None] | None:
    if not stable(1.0):
        return None
    return (_edge(stable, 1.0, 1 / RATIO_STEP, 1 / RATIO_RANGE), _edge(stable, 1.0, RATIO_STEP, RATIO_RANGE))


class InertiaJacobians:
    """The plant's Jacobians with the rotors' inertia a factor of their
    simulated value (derive/plant.py's ``theta``), built once per IR."""

    def __init__(self, ir):
        sim, M = ir.simulation, ir.M
        n = sim.plant_size
        P, dP = ca.SX.sym("P", n), ca.SX.sym("dP", n)
        current, t, theta = ca.SX.sym("current", M), ca.SX.sym("t"), ca.SX.sym("theta", theta_size(M))
        ddP = plant_dynamics(ir, coulomb=False, theta=theta)(P, dP, current, t, theta)[0]
        self.function = ca.Function("plant_jacobians_theta", [P, dP, current, t, theta],
                                    [ca.jacobian(ddP, P), ca.jacobian(ddP, dP), ca.jacobian(ddP, current)])
        self.nominal = np.array([m.inertia for m in ir.motors])
        self.plant = np.array(sim.plant_inertia, dtype=float)
        self.M = M

    def at(self, point: RestPoint, ratio, keep) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(AP, AV, B) over the kept coordinates, every rotor at ``ratio`` × J_n
        (one ratio for all, or one per motor)."""
        theta = np.ones(theta_size(self.M))
        theta[:self.M] = ratio * self.nominal / self.plant
        AP, AV, B = (np.array(j) for j in self.function(point.P, np.zeros(len(point.P)), point.current,
                                                           point.time, theta))
        return AP[np.ix_(keep, keep)], AV[np.ix_(keep, keep)], B[keep]


#: at most this many motor groups get every mixed vertex of the box (2^g − 2
#: of them); more get the vertices with one group apart from the rest
ALL_VERTICES_GROUPS = 6


def motor_groups(ir, aTr: np.ndarray) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """The real motors by the arm they move (the first arm coordinate aTr
    ties each to), in the arms' order: (arm, motor indices)."""
    found: dict[str, list[int]] = {}
    for j in range(ir.M):
        rows = np.flatnonzero(np.abs(aTr[:, j]) > 1e-12)
        found.setdefault(ir.a_arms[rows[0]] if rows.size else "", []).append(j)
    return tuple((arm, tuple(motors)) for arm, motors in found.items())


def unstable_mixed_vertex(linear: Linearisation, point: RestPoint, jacobians: InertiaJacobians,
                          groups, low: float, high: float) -> tuple[str, ...] | None:
    """The first vertex of the rotor-inertia box [low, high]·J_n, the motors
    of each group together at one end, at which the role's whole loop is
    unstable: the groups at ``low`` (the others at ``high``); None where
    every one is stable. The two uniform vertices are the interval's
    (:func:`robustness`), not searched here."""
    import itertools
    parts: LoopParts = loop_parts(linear, point)
    g = len(groups)
    if g < 2:
        return None
    if g <= ALL_VERTICES_GROUPS:
        choices = [c for c in itertools.product((False, True), repeat=g) if 0 < sum(c) < g]
    else:
        choices = [tuple(k == i for k in range(g)) for i in range(g)]
        choices += [tuple(not v for v in c) for c in choices]
    for lows in choices:
        ratio = np.full(linear.ir.M, float(high))
        for (_, motors), at_low in zip(groups, lows):
            if at_low:
                ratio[list(motors)] = low
        AP, AV, B = jacobians.at(point, ratio, parts.keep)
        try:
            stable = _stable(sampled_loop(parts, *parts.continuous(AP, AV, B)), parts.T)
        except NumericalFailure:   # the hold overflows: a plant pole of rate ≥ 700/T
            stable = False
        if not stable:
            return tuple(arm for (arm, _), at_low in zip(groups, lows) if at_low)
    return None


def robustness(linear: Linearisation, point: RestPoint, jacobians: InertiaJacobians) -> Robustness:
    """The robustness intervals of one role at its (usable) rest point."""
    parts: LoopParts = loop_parts(linear, point)
    T = parts.T

    def with_inertia(ratio):
        AP, AV, B = jacobians.at(point, ratio, parts.keep)
        return _stable(sampled_loop(parts, *parts.continuous(AP, AV, B)), T)

    # the plant's input matrix is of its own torque constants K_t: every
    # motor's at ``ratio`` × K_tn is B scaled by ratio K_tn / K_t per motor
    to_nominal = np.array([m.torque_constant for m in linear.ir.motors]) / np.array(
        linear.ir.simulation.plant_torque_constant)

    def with_torque_constant(ratio):
        return _stable(sampled_loop(parts, *parts.continuous(B=parts.B * (ratio * to_nominal)[None, :])), T)

    def with_delay(samples):
        return _stable(sampled_loop(parts, delay=samples * T), T)

    delay = None
    if not with_delay(0.0):
        delay = 0.0
    else:
        inside, samples = 0.0, DELAY_FIRST
        while samples <= DELAY_SAMPLES:
            if not with_delay(samples):
                outside = samples
                for _ in range(BISECTIONS):
                    middle = (inside + outside) / 2
                    inside, outside = (middle, outside) if with_delay(middle) else (inside, middle)
                delay = inside * T
                break
            inside, samples = samples, 2 * samples
    ratios = jacobians.plant / jacobians.nominal
    return Robustness(point.role, _interval(with_inertia), (float(ratios.min()), float(ratios.max())),
                      _interval(with_torque_constant), delay, T,
                      input_margins(parts, point.role, tuple(m.name for m in linear.ir.motors)),
                      (float((1 / to_nominal).min()), float((1 / to_nominal).max())))
