"""A spec's ``uncertainty:`` section: what each sample of ``fmcc verify``
draws (docs/verify.md), and the harness's ``--sample`` arguments of a draw.

Each sample's numbers come from counter-based streams keyed by the
campaign's seed: Philox with key = seed, the counter's second word the
sample's index and its third the parameter's place in :data:`PARAMETERS`. A
sample's draw therefore depends on (seed, index) alone, not on which worker
runs it nor in what order, and naming one more parameter in the section does
not change the others' draws. The per-motor parameters draw M numbers from
their stream, in the motors' order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmcc.errors import SpecError, SpecErrors
from fmcc.schemes.function_modes.constants import DELAY_MAX
from fmcc.schemes.function_modes.spec import Distribution, Uncertainty

#: (name, per motor, what it is, its support): factors must stay positive,
#: noise non-negative, the delay an integer 0..DELAY_MAX, jitter in [0, 0.5]
PARAMETERS = (
    ("motor_inertia", True, "factor", (0.0, math.inf)),
    ("viscous", True, "factor", (0.0, math.inf)),
    ("coulomb", True, "factor", (0.0, math.inf)),
    ("link_mass", False, "factor", (0.0, math.inf)),
    ("object_mass", False, "factor", (0.0, math.inf)),
    ("contact_stiffness", False, "factor", (0.0, math.inf)),
    ("operator_force", False, "factor", (-math.inf, math.inf)),
    ("position_noise", False, "noise", (0.0, math.inf)),
    ("current_noise", False, "noise", (0.0, math.inf)),
    ("delay", False, "delay", (0.0, DELAY_MAX)),
    ("jitter", False, "jitter", (0.0, 0.5)),
    # named since the noise's seed took slot 11 (NOISE_SEED_SLOT): after it
    ("contact_damping", False, "factor", (0.0, math.inf)),
    ("torque_constant", True, "factor", (0.0, math.inf)),
)
#: the stream of a sample's noise seed: the slot after the first eleven
#: parameters, kept where it was when more were named, so that a campaign's
#: samples keep their noise (a parameter's slot is its place, after this one)
NOISE_SEED_SLOT = 11
#: the nominal value of a parameter the section does not name
NOMINAL = {"factor": 1.0, "noise": 0.0, "delay": 0.0, "jitter": 0.0}
#: a truncated normal's rejection sampling gives up after this many draws
MAX_REJECTIONS = 10_000


def validate(uncertainty: Uncertainty | None, has_simulation: bool) -> None:
    """Located errors for a section the campaign cannot draw from."""
    if uncertainty is None:
        return
    errors = []
    if not has_simulation:
        errors.append(SpecError(("uncertainty",), "an uncertainty section needs a simulation section "
                                "(the scenario each sample runs)"))
    for name, _, kind, (low, high) in PARAMETERS:
        distribution = getattr(uncertainty, name)
        if distribution is None:
            continue
        lower, upper = distribution.support()
        strict = kind == "factor" and low == 0.0
        if (lower <= low if strict else lower < low) or upper > high:
            what = {"factor": "a factor must stay above 0", "noise": "a noise's std must be 0 or more",
                    "delay": f"a delay is 0 to {DELAY_MAX} samples",
                    "jitter": "jitter is a fraction of the sample time, 0 to 0.5"}[kind]
            errors.append(SpecError(("uncertainty", name), f"{what}: this distribution reaches "
                                    f"[{lower:g}, {upper:g}]"))
        if kind == "delay" and distribution.choice is not None and any(v != int(v) for v in distribution.choice):
            errors.append(SpecError(("uncertainty", name, "choice"), "a delay is a whole number of samples"))
    if errors:
        raise errors[0] if len(errors) == 1 else SpecErrors(errors)


def _draw(distribution: Distribution, rng: np.random.Generator) -> float:
    if distribution.uniform is not None:
        return float(rng.uniform(*distribution.uniform))
    if distribution.log_uniform is not None:
        low, high = distribution.log_uniform
        return float(math.exp(rng.uniform(math.log(low), math.log(high))))
    if distribution.normal is not None:
        p = distribution.normal
        for _ in range(MAX_REJECTIONS):
            value = float(rng.normal(p.mean, p.std))
            if p.lower <= value <= p.upper:
                return value
        return p.mean   # [lower, upper] holds almost none of the normal: its centre
    return float(distribution.choice[int(rng.integers(len(distribution.choice)))])


def stream(seed: int, index: int, slot: int) -> np.random.Generator:
    """The counter-based stream of parameter ``slot`` of sample ``index``
    of the campaign ``seed``."""
    return np.random.Generator(np.random.Philox(key=seed, counter=[0, index, slot, 0]))


@dataclass(frozen=True)
class Draw:
    """One sample's parameters: by name (a per-motor one as a list)."""
    values: dict
    noise_seed: int

    def harness_arguments(self, M: int, inertia_scale=None, torque_scale=None) -> list[str]:
        """``--sample``'s numbers after FILE (fmcc_modes_harness.c, run_sample): theta, then
        position noise, current noise, delay, jitter and the noise's seed.
        ``inertia_scale`` (:func:`inertia_scale`) and ``torque_scale``
        (:func:`torque_constant_scale`) turn the drawn inertia and torque
        constant factors, on the nominal values, into theta's, on the plant's."""
        scale = [1.0] * M if inertia_scale is None else list(inertia_scale)
        inertia = [f * k for f, k in zip(self.values["motor_inertia"], scale)]
        scale = [1.0] * M if torque_scale is None else list(torque_scale)
        torque = [f * k for f, k in zip(self.values["torque_constant"], scale)]
        theta = (inertia + self.values["viscous"] + self.values["coulomb"] + torque
                 + [self.values["link_mass"], self.values["object_mass"], self.values["contact_stiffness"],
                    self.values["contact_damping"], self.values["operator_force"]])
        rest = [self.values["position_noise"], self.values["current_noise"]]
        return ([repr(float(v)) for v in theta] + [repr(float(v)) for v in rest]
                + [str(int(self.values["delay"])), repr(float(self.values["jitter"])), str(self.noise_seed)])


def draw(uncertainty: Uncertainty | None, M: int, seed: int, index: int) -> Draw:
    """Sample ``index``'s parameters (the module docstring)."""
    values = {}
    for place, (name, per_motor, kind, _) in enumerate(PARAMETERS):
        distribution = getattr(uncertainty, name) if uncertainty is not None else None
        rng = stream(seed, index, place if place < NOISE_SEED_SLOT else place + 1)
        count = M if per_motor else 1
        drawn = [NOMINAL[kind] if distribution is None else _draw(distribution, rng) for _ in range(count)]
        if kind == "delay":
            drawn = [float(round(v)) for v in drawn]
        values[name] = drawn if per_motor else drawn[0]
    noise_seed = int(stream(seed, index, NOISE_SEED_SLOT).integers(0, 2 ** 63))
    return Draw(values, noise_seed)


def inertia_scale(ir, uncertainty: Uncertainty | None) -> list[float]:
    """Per motor, what turns a drawn ``motor_inertia`` factor into the
    plant's (theta's): the section's factors are on the nominal inertia J_n
    (issue 29: so that a campaign samples both sides of it, as the
    robustness intervals of ``fmcc check`` read), theta's on the simulated
    plant's, so the scale is J_n / J_plant. Without the entry the plant
    stays the simulation's (the nominal sample is the scenario)."""
    if uncertainty is None or uncertainty.motor_inertia is None:
        return [1.0] * ir.M
    return [m.inertia / plant for m, plant in zip(ir.motors, ir.simulation.plant_inertia)]


def torque_constant_scale(ir, uncertainty: Uncertainty | None) -> list[float]:
    """As :func:`inertia_scale`, for the torque constant: the section's
    factors are on the nominal K_tn (the robustness interval's ratio),
    theta's on the simulated plant's K_t, so the scale is K_tn / K_t."""
    if uncertainty is None or uncertainty.torque_constant is None:
        return [1.0] * ir.M
    return [m.torque_constant / plant for m, plant in zip(ir.motors, ir.simulation.plant_torque_constant)]

