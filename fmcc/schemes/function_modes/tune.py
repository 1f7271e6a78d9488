"""Tune: every function's final gains, a value of its own (DESIGN.md,
"Pipeline": IR → derived → tuned gains → analysis).

A function's gains are given in the spec (K_p, K_v, K_f) or asked for by a
bandwidth (docs/stability.md, "Gains from bandwidth"). The position and
velocity kinds' gains from a bandwidth follow from it alone (the DOB makes
each mode a double integrator); a force kind's depend on its mode's contact
stiffness and on the force its law is fed back, known only once the rank
analysis has given each role's mode rows; and each is corrected until the
per-mode analysis confirms the bandwidth. This stage chooses them all, once:
the stability analysis, the reference and the emitter read the
:class:`Tuning`, and the IR keeps what the spec asked for
(``FunctionIR.given_gains``, ``.bandwidth``), so that it has one state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmcc.codegen.cfloat import STATED_DIGITS
from fmcc.errors import SpecError
from fmcc.schemes.function_modes.kinds import KINDS
from fmcc.schemes.function_modes.analysis.stability import (achieved_bandwidth, force_gains, mode_contacts,
                                                             mode_inertias)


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


def ideal_gains(kind: str, given: dict, omega: float, stiffness: float | None, force_gain: float) -> dict:
    """A function's gains for the loop its kind's output closes on the
    DOB-decoupled double integrator ẍ = u (docs/stability.md, "Gains from
    bandwidth"), at natural frequency ``omega`` (rad/s): a velocity loop's
    K_v = ω, whose first-order loop has its −3 dB at ω; a position loop's PD,
    K_p = ω², K_v = 2ζω, its law's other gains as given beside the bandwidth
    (a spring coupling's K_f); a force loop's K_f, K_v in contact. There the
    DOB cancels the contact's own reaction on the mode with the rest of its
    disturbance, and the law u = K_f (f_ref − c k x) − K_v ẋ (k: the mode's
    contact stiffness, c: the force fed back per unit of the mode's own,
    analysis/stability.py) closes ẍ + K_v ẋ + K_f c k x = K_f f_ref:
    ω² = K_f c k, 2ζω = K_v."""
    output = KINDS[kind].output
    if output == "velocity":
        return {"K_v": omega}
    if output == "force":
        return {"K_f": omega * omega / (force_gain * stiffness), "K_v": 2 * given["damping"] * omega}
    gains = {"K_p": omega * omega, "K_v": 2 * given["damping"] * omega}
    gains.update({name: given[name] for name in sorted(KINDS[kind].gains() - set(gains))})
    return gains


#: how close the analysed bandwidth is brought to the asked one, and in how
#: many corrections at most (each one analysis of the mode's loop)
BANDWIDTH_TOLERANCE = 0.01
CORRECTIONS = 12


def gains_from_bandwidth(ir, function, ranks, environment) -> dict[str, float]:
    """A function's gains from ``{bandwidth_hz, damping}``: :func:`ideal_gains`
    at the ideal loop's natural frequency, then that frequency corrected until
    the per-mode analysis of the function's loop, in the first role that runs
    it and with the observers' real cutoffs, gives the asked bandwidth within
    :data:`BANDWIDTH_TOLERANCE` (a force loop's lags in its reaction-force
    observer: two_robot_bandwidth's 25 Hz grasp analyses at 29 Hz from the
    ideal gains). Where the analysis cannot be brought there (the loop goes
    unstable, or the observers cap it), the ideal gains stay and ``check``
    reports the loop as it is."""
    given = dict(function.bandwidth)
    target = given["bandwidth_hz"]
    role, rank = next((role, rank) for role, rank in zip(ir.roles, ranks) if function.index in role.functions)
    rows = np.asarray(rank.rows, dtype=float)
    slot = role.functions.index(function.index)
    c = float(force_gains(ir, role)[slot])
    k, b = mode_contacts(ir, rows, environment)[slot]
    if KINDS[function.kind].output == "force" and k is None:
        raise SpecError(function.path + ("gains", "bandwidth_hz"),
                        f"a force loop's bandwidth needs the contact stiffness on the mode of "
                        f"'{function.name}': none of the plant's springs, contacts or surfaces acts on it; "
                        "set numerics.contact_stiffness, or give K_f and K_v")
    J = np.array([m.inertia for m in ir.motors])
    m = float(mode_inertias(rows, J)[slot])
    omega = (2 * math.pi * target if KINDS[function.kind].output == "velocity"
             else natural_frequency(target, given["damping"]))
    ideal = ideal_gains(function.kind, given, omega, k, c)
    gains = ideal
    for _ in range(CORRECTIONS):
        found = achieved_bandwidth(ir, function.kind, gains, m, k, c, b)
        if found is None:
            gains = ideal
            break
        # the ratio kept to 6 digits: the analysis's last bits vary with the
        # BLAS, the gains the C embeds must not (docs/reproducibility.md)
        ratio = float(f"{target / found:.6g}")
        if abs(ratio - 1) <= BANDWIDTH_TOLERANCE:
            break
        omega *= ratio
        gains = ideal_gains(function.kind, given, omega, k, c)
    else:
        gains = ideal
    return {name: float(f"{value:.{STATED_DIGITS}g}") for name, value in gains.items()}


def tune(ir, ranks, environment) -> Tuning:
    """Every function's gains: as given, else from its bandwidth, by its
    mode in the first role that runs it (``ranks`` giving the roles' mode
    rows, ``environment`` the plant's, derive/plant.py, or None)."""
    chosen = []
    for function in ir.functions:
        if function.bandwidth is None:
            gains = dict(function.given_gains)
        else:
            gains = gains_from_bandwidth(ir, function, ranks, environment)
        chosen.append(tuple(sorted(gains.items())))
    return Tuning(tuple(chosen))
