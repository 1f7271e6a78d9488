"""Tune: every function's final gains, a value of its own (DESIGN.md,
"Pipeline": IR → derived → tuned gains → analysis).

A function's gains are given in the spec (K_p, K_v, K_f) or asked for by a
bandwidth (docs/stability.md, "Gains from bandwidth"). The position and
velocity kinds' gains from a bandwidth follow from it alone (the DOB makes
each mode a double integrator); a force kind's depend on its mode's inertia
and contact stiffness, known only once the rank analysis has given each
role's mode rows. This stage chooses them all, once: the stability
analysis, the reference and the emitter read the :class:`Tuning`, and the IR
keeps what the spec asked for (``FunctionIR.given_gains``, ``.bandwidth``),
so that it has one state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmcc.codegen.cfloat import STATED_DIGITS
from fmcc.errors import SpecError
from fmcc.schemes.function_modes.kinds import KINDS
from fmcc.schemes.function_modes.analysis.stability import mode_diagonal, mode_inertias, mode_stiffness


@dataclass(frozen=True)
class Tuning:
    """Every function's final gains, in the IR's order of functions."""
    #: per function, its gains by name (sorted by name)
    gains: tuple[tuple[tuple[str, float], ...], ...]

    def of(self, function: int) -> dict[str, float]:
        """The gains of the function of index ``function``."""
        return dict(self.gains[function])


def natural_frequency(bandwidth_hz: float, damping: float) -> float:
    """ω_n (rad/s) of ω_n²/(s² + 2ζω_n s + ω_n²) whose −3 dB bandwidth is
    ``bandwidth_hz``: ω_bw = ω_n √(1 − 2ζ² + √(4ζ⁴ − 4ζ² + 2))."""
    z2 = damping * damping
    return 2 * math.pi * bandwidth_hz / math.sqrt(1 - 2 * z2 + math.sqrt(4 * z2 * z2 - 4 * z2 + 2))


def gains_from_bandwidth(kind: str, given: dict) -> dict | None:
    """A function's gains from ``{bandwidth_hz, damping}`` (docs/stability.md),
    by the loop its kind's output closes: a position loop's PD on the
    DOB-decoupled double integrator, K_p = ω_n², K_v = 2ζω_n, its law's other
    gains as given beside the bandwidth (a spring coupling's K_f); a velocity
    loop's K_v = 2π·bandwidth_hz. None for a force loop, which depends on the
    mode's inertia and contact stiffness (:func:`force_gains_from_bandwidth`)."""
    output = KINDS[kind].output
    if output == "velocity":
        return {"K_v": 2 * math.pi * given["bandwidth_hz"]}
    if output == "force":
        return None
    omega = natural_frequency(given["bandwidth_hz"], given["damping"])
    gains = {"K_p": omega * omega, "K_v": 2 * given["damping"] * omega}
    gains.update({name: given[name] for name in sorted(KINDS[kind].gains() - set(gains))})
    return gains


def force_gains_from_bandwidth(given: dict, inertia: float, stiffness: float) -> dict | None:
    """A force kind's K_f, K_v from its force loop's bandwidth in contact:
    with the mode's inertia m and contact stiffness k, the loop
    ẍ = K_f (f_ref − k x) − K_v ẋ − (k/m) x has ω_n² = k (K_f + 1/m) and
    2ζω_n = K_v. None when the bandwidth asks for ω_n below the contact's
    own √(k/m) (K_f ≤ 0)."""
    omega = natural_frequency(given["bandwidth_hz"], given["damping"])
    K_f = omega * omega / stiffness - 1 / inertia
    if not K_f > 0:
        return None
    return {"K_f": K_f, "K_v": 2 * given["damping"] * omega}


def _force_gains(ir, function, ranks, environment: np.ndarray | None) -> dict[str, float]:
    """A force kind's gains by bandwidth, from its mode's inertia and contact
    stiffness in the first role that runs it; a located error where the
    stiffness is unknown or the bandwidth too low."""
    path = function.path + ("gains", "bandwidth_hz")
    J = np.array([m.inertia for m in ir.motors])
    role, rank = next((role, rank) for role, rank in zip(ir.roles, ranks) if function.index in role.functions)
    rows = np.asarray(rank.rows, dtype=float)
    slot = role.functions.index(function.index)
    m = float(mode_inertias(rows, J)[slot])
    k = mode_stiffness(ir, None if environment is None else mode_diagonal(rows, environment), slot)
    if k is None:
        raise SpecError(path, f"a force loop's bandwidth needs the contact stiffness on the mode of "
                              f"'{function.name}': none of the plant's springs, contacts or surfaces acts on it; "
                              "set numerics.contact_stiffness, or give K_f and K_v")
    given = dict(function.bandwidth)
    gains = force_gains_from_bandwidth(given, m, k)
    if gains is None:
        lowest = math.sqrt(k / m) / natural_frequency(1.0, given["damping"])
        raise SpecError(path, f"{given['bandwidth_hz']:g} Hz is below what the contact alone gives the "
                              f"mode of '{function.name}' in role '{role.name}' (stiffness {k:.4g}, "
                              f"inertia {m:.4g}): a force loop by bandwidth needs more than "
                              f"{lowest:.3g} Hz at damping {given['damping']:g}")
    # m and k come from NumPy's inverse, whose last bits vary with the BLAS:
    # the gains, which the generated C embeds, keep STATED_DIGITS
    # (docs/reproducibility.md)
    return {name: float(f"{value:.{STATED_DIGITS}g}") for name, value in gains.items()}


def tune(ir, ranks, environment: np.ndarray | None) -> Tuning:
    """Every function's gains: as given, else from its bandwidth (a force
    kind's from its mode in the first role that runs it, ``ranks`` giving
    the roles' mode rows, ``environment`` the plant's stiffness in motor
    space or None)."""
    chosen = []
    for function in ir.functions:
        if function.bandwidth is None:
            gains = dict(function.given_gains)
        else:
            gains = gains_from_bandwidth(function.kind, dict(function.bandwidth))
            if gains is None:
                gains = _force_gains(ir, function, ranks, environment)
        chosen.append(tuple(sorted(gains.items())))
    return Tuning(tuple(chosen))
