"""``fmcc excite``: an excitation plan for identification (docs/logs.md,
"Excitation").

The plan is a spec of its own, for the same robot: the spec's motors, arms,
limits, observers, configuration and true plant (without the objects,
contacts, springs and scenario forces: identification wants free motion), and
one role, ``excite``, of one position function per arm coordinate. Each
function's reference is a Schroeder-phased multisine about the coordinate's
value at the nominal configuration: its own tones (the band's harmonics of
1/duration, dealt out in turn, so no two coordinates share a tone and the
estimates are not confounded), each of equal velocity amplitude, scaled so
that the coordinate's excursion peaks at ``amplitude``, faded in over the
first second. A coordinate that one of the spec's ``arm_position`` limits
bounds keeps to 40 % of its room to the nearer bound, and each coordinate's
multisine is scaled down as far as its joints' and motors' limits need
(:func:`_scales`, per coordinate). The spec's limits stay in the plan:
should a motion go further, they take over as they would in any role.

Compiled (``fmcc compile PLAN``), its harness runs the excitation on fmcc's
plant; on the robot the generated controller runs the role ``excite`` with
these references, its log goes to ``fmcc identify``.

Schroeder, "Synthesis of low-peak-factor signals and binary sequences with
low autocorrelation", IEEE Trans. Information Theory 16(1), 1970: phases
φ_k = −π k (k − 1) / K for K tones of equal amplitude.
"""

from __future__ import annotations

import copy

import numpy as np

from fmcc.errors import Refused

#: the seconds over which the multisines fade in from the nominal pose
FADE_IN = 1.0
#: the share of a bounded coordinate's room to its nearer bound the plan uses
ROOM = 0.4
#: what the plan's scenario keeps of the spec's plant: the robot, not its world
PLANT_KEPT = ("motors", "motor_defaults", "gravity", "link_mass_factor", "coulomb_smoothing")

HEADER = "# fmcc excite: an excitation plan for fmcc identify (docs/logs.md)\n"


def _nominal_arm_coordinates(ir) -> tuple[np.ndarray, np.ndarray]:
    """The arm coordinates x_a at the nominal configuration, and ∂x_a/∂q_r there."""
    import casadi as ca
    from fmcc.schemes.function_modes.derive.plant import arm_coordinates
    q = ca.SX.sym("q", ir.M)
    _, x_a = arm_coordinates(ir, q)
    x0, jacobian = ca.Function("x_a", [q], [x_a, ca.jacobian(x_a, q)])(np.array(ir.nominal_q_r, dtype=float))
    return np.asarray(x0).ravel(), np.asarray(jacobian)


def _room(value: float, lower: float, upper: float, what: str) -> float:
    room = min(value - lower, upper - value)
    if room <= 0:
        raise Refused(f"{what} is at or past its limit at the nominal configuration: no room to excite it")
    return room


def _constraints(ir, jacobian: np.ndarray, peaks: np.ndarray, speeds: np.ndarray):
    """(a, b, name) per joint (virtual_position) and motor speed
    (motor_velocity) limit, to first order about the nominal configuration:
    with each coordinate i's multisine scaled by s_i, the limit's excursion
    reaches at most a·s and is to stay within b, ROOM of its room. Each
    coordinate's peak is taken as reached together, a bound the multisines
    never quite reach."""
    inverse = np.linalg.inv(jacobian)
    to_motors = np.abs(inverse)
    to_virtual = np.abs(np.array(ir.vTr.tolist(), dtype=float) @ inverse)
    found = []
    for limit in ir.limits:
        if limit.kind == "virtual_position":
            room = _room(ir.nominal_q_v[limit.target_index], limit.lower, limit.upper, f"'{limit.target}'")
            a = to_virtual[limit.target_index] * peaks
        elif limit.kind == "motor_velocity":
            room = _room(0.0, limit.lower, limit.upper, f"the speed of '{limit.target}'")
            a = to_motors[limit.target_index] * speeds
        else:
            continue
        a = np.where(a > 1e-12 * max(float(np.max(a)), 0.0), a, 0.0)   # rounding of the inverse is no reach
        found.append((a, ROOM * room, limit.name))
    return found


def _scales(ir, jacobian: np.ndarray, peaks: np.ndarray, speeds: np.ndarray) -> tuple[np.ndarray, list]:
    """Each coordinate's factor on its multisine, at most 1, and the limit
    that sets it (None: its own peak): progressive filling, the max-min fair
    choice (Bertsekas and Gallager, Data Networks, 1992, 6.5.2). Every
    coordinate's factor rises together until a limit is reached; the
    coordinates that limit bounds stop there, the others rise on. A
    coordinate no tight limit bounds keeps its whole peak, where one common
    factor would have cut it with the tightest limit's coordinates."""
    constraints = _constraints(ir, jacobian, peaks, speeds)
    scales, free, by = np.zeros(len(peaks)), np.ones(len(peaks), dtype=bool), [None] * len(peaks)
    while free.any():
        level, binding = 1.0, None
        for a, b, name in constraints:
            share = float(np.sum(a[free]))
            if share > 0:
                reached = (b - float(a[~free] @ scales[~free])) / share   # the level it lets the free ones reach
                if reached < level:
                    level, binding = reached, (a, name)
        scales[free] = max(level, 0.0)
        if binding is None:
            break
        a, name = binding
        for i in np.flatnonzero(free & (a > 0)):
            by[i] = name
        free &= ~(a > 0)
    return scales, by


def tones(count: int, duration: float, band: tuple[float, float]) -> list[list[float]]:
    """Each of ``count`` coordinates' frequencies (Hz): the harmonics of
    1/duration in the band, dealt out in turn."""
    f0 = 1.0 / duration
    first, last = int(np.ceil(band[0] / f0 - 1e-9)), int(np.floor(band[1] / f0 + 1e-9))
    harmonics = list(range(max(first, 1), last + 1))
    if len(harmonics) < count:
        raise Refused(f"the band {band[0]:g} to {band[1]:g} Hz holds {len(harmonics)} harmonics of "
                      f"1/{duration:g} s, fewer than the {count} arm coordinates: a wider --band or a "
                      "longer --duration")
    return [[k * f0 for k in harmonics[i::count]] for i in range(count)]


def multisine(frequencies: list[float], amplitude: float, period: float) -> tuple[list[float], list[float]]:
    """Amplitudes and phases of a multisine of equal velocity amplitude in
    each tone, Schroeder's phases, whose peak over its ``period`` (the tones'
    common period) is ``amplitude``."""
    K = len(frequencies)
    phases = [-np.pi * k * (k - 1) / K for k in range(1, K + 1)]
    weights = np.array([1.0 / f for f in frequencies])
    grid = np.linspace(0.0, period, max(20001, int(200 * period * max(frequencies))))
    signal = sum(w * np.sin(2 * np.pi * f * grid + p) for w, f, p in zip(weights, frequencies, phases))
    scale = amplitude / np.max(np.abs(signal))
    return [float(w * scale) for w in weights], [float(np.mod(p, 2 * np.pi)) for p in phases]


def _expression(centre: float, frequencies, amplitudes, phases) -> str:
    terms = " + ".join(f"{a:.6g}*sin(2*pi*{f:.6g}*t + {p:.6g})" for f, a, p in zip(frequencies, amplitudes, phases))
    return f"{centre:.9g} + min(t/{FADE_IN:g}, 1)*({terms})"


def plan(loaded, ir, duration: float, band: tuple[float, float], amplitude: float,
         bandwidth_hz: float | None) -> str:
    """The plan's YAML text."""
    import yaml
    data = copy.deepcopy(loaded.document.data)
    x0, jacobian = _nominal_arm_coordinates(ir)
    x0 = x0 + 0.0    # no -0 in the plan
    peaks = np.full(len(ir.a_names), amplitude)
    for limit in ir.limits:
        if limit.kind == "arm_position":
            room = _room(x0[limit.target_index], limit.lower, limit.upper, f"arm coordinate '{limit.target}'")
            peaks[limit.target_index] = min(peaks[limit.target_index], ROOM * room)
    frequencies = tones(len(ir.a_names), duration, band)
    sines = [multisine(f, p, duration) for f, p in zip(frequencies, peaks)]
    speeds = np.array([sum(2 * np.pi * f * a for f, a in zip(fs, amplitudes))
                       for fs, (amplitudes, _) in zip(frequencies, sines)])
    scales, by = _scales(ir, jacobian, peaks, speeds)
    loop_hz = bandwidth_hz or max(2.0 * band[1], 5.0)
    functions, references, notes = [], {}, []
    for i, name in enumerate(ir.a_names):
        amplitudes, phases = sines[i]
        function = f"excite_{name}"
        functions.append({"name": function, "kind": "position", "mode": name,
                          "gains": {"bandwidth_hz": loop_hz, "damping": 1.0}, "reference": float(x0[i])})
        references[function] = _expression(float(x0[i]), frequencies[i], [scales[i] * a for a in amplitudes],
                                           phases)
        bound = "" if by[i] is None else f" (x{scales[i]:.3g}, for limit {by[i]})"
        notes.append(f"#   {name}: about {x0[i]:.6g}, peak {scales[i] * peaks[i]:.4g}{bound}, tones "
                     + ", ".join(f"{f:g}" for f in frequencies[i]) + " Hz")
    if any(b is not None for b in by):
        notes.append(f"# (a peak scaled for a limit keeps it within {ROOM:.0%} of the room it leaves, "
                     "each coordinate's as far as the others allow)")
    data["name"] = f"{ir.name}_excite"
    data["description"] = f"An excitation plan for identifying {ir.name}'s motors (fmcc excite)."
    data["functions"] = functions
    data["roles"] = [{"name": "excite", "functions": {f["name"]: k + 1 for k, f in enumerate(functions)}}]
    for key in ("bilateral", "uncertainty"):
        data.pop(key, None)
    nominal = dict(data.get("configuration", {}).get("nominal", {}))
    old = data.get("simulation") or {}
    plant = {k: v for k, v in (old.get("plant") or {}).items() if k in PLANT_KEPT}
    data["simulation"] = {"duration": FADE_IN + duration, "substeps": old.get("substeps", 10),
                          "initial": nominal, "plant": plant, "references": references}
    text = yaml.safe_dump(data, sort_keys=False, width=100, allow_unicode=True)
    return (HEADER + f"# from {ir.name}: {duration:g} s of multisines in {band[0]:g} to {band[1]:g} Hz after a "
            f"{FADE_IN:g} s fade-in,\n# position loops of {loop_hz:g} Hz on every arm coordinate\n"
            + "\n".join(notes) + "\n" + text)
