"""The linearised interference responses against the generated C run on
sines (issue 31: "within 1 dB and 5° up to half the Nyquist frequency";
docs/stability.md, "Modal interference").

The scenario's last role is run as the spec has it, and then, from the end of
the scenario (``onset``), each function of that role that takes a reference
gets a multisine added to it: tones of odd integer frequencies in Hz, a
different set per function, so that one run measures every column of G at its
own tones. A reference enters the law's command u_j through a constant (its slope,
K_p or K_f), so the tone of amplitude ``a/slope`` in the reference is a tone of
``a`` in the mode's acceleration reference, the input of
:mod:`fmcc.schemes.function_modes.analysis.interference`. After the loop has
settled (8 time constants of its slowest decaying pole), one second, whole
periods of every tone, is fitted by least squares (a quadratic trend, and a
sine and a cosine per tone) in each function's mode position: the complex
amplitude over ``a`` is G_ij at that tone, measured.

The run is the generated C on fmcc's plant, as ``fmcc simulate`` runs it, with
two changes the linearisation makes too: the plant's Coulomb friction is
removed (its tanh is a step at rest: closed_loop.py), and the scenario's
checks are not read (the run is a measurement, not a test).
"""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmcc.schemes.function_modes.engines.measure import tone_amplitudes
from fmcc.schemes.function_modes.kinds import KINDS

#: the tones' frequencies (Hz) before they are spread over the inputs: of n
#: inputs, input k gets the odd frequency 2n·round(f/2n) + 2k + 1 for each f
#: up to half the Nyquist frequency, and one at that top. No two inputs share
#: a tone, and every tone is odd, so that no sum or difference of two tones
#: (the products of a quadratic nonlinearity: the kinematics, the contact's
#: geometry) is a tone
TONES_HZ = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000)
#: the acceleration of the lowest tone (the mode's unit per s²); tone f has
#: ACCELERATION·√f: high tones move the mode enough to be measured, the sum
#: stays far from the current limits
ACCELERATION = 1e-2
#: the fitted window, s: 1 s holds whole periods of every integer-Hz tone
WINDOW = 1.0
#: an off-diagonal entry is compared where it is at least this fraction of
#: its column's diagonal entry (below, the interference is below 1 %, and the
#: measurement is the plant's rounding)
COMPARED = 1e-2


@dataclass(frozen=True)
class Tone:
    slot: int             # the input: the role's function in this slot
    hz: int
    acceleration: float   # its amplitude in the mode's acceleration reference


@dataclass(frozen=True)
class Agreement:
    """One entry of G at one tone: linearised and measured."""
    hz: int
    output: str           # function i (its mode's position)
    input: str            # function j (its acceleration reference)
    linear: complex
    measured: complex

    @property
    def db_error(self) -> float:
        return 20 * math.log10(abs(self.measured) / abs(self.linear))

    @property
    def degree_error(self) -> float:
        return math.degrees(math.remainder(np.angle(self.measured) - np.angle(self.linear), 2 * math.pi))


def tones(ir, role: int, tuning) -> list[Tone]:
    """Every input's tones up to half the Nyquist frequency: one set per
    function of the role that takes a reference (a coupling's latched
    reference is the plant's, not the caller's)."""
    top = 0.25 / ir.sample_time
    functions = ir.roles[role].functions
    inputs = [slot for slot, f in enumerate(functions)
              if not KINDS[ir.functions[f].kind].latched
              and KINDS[ir.functions[f].kind].law.slope("ref", tuning.of(f)) != 0]
    spacing = 2 * max(1, len(inputs))
    found = []
    for k, slot in enumerate(inputs):
        # the targets below the top, and the top itself: a tone past it moves a spacing down
        placed = (spacing * round(hz / spacing) + 2 * k + 1 for hz in [*TONES_HZ, top] if hz <= top)
        frequencies = sorted({f if f <= top else f - spacing for f in placed})
        found += [Tone(slot, hz, ACCELERATION * math.sqrt(hz)) for hz in frequencies if hz > 0]
    return found


def overrides(loaded, ir, role: int, tuning, chosen: list[Tone], onset: float, settle: float) -> list[str]:
    """The ``--set`` arguments of the run: the references with their tones
    added from ``onset``, the duration, no Coulomb friction."""
    spec = loaded.spec
    plant = spec.simulation.plant
    sets = [f"simulation.duration={onset + settle + WINDOW + ir.sample_time!r}",
            "simulation.plant.motor_defaults.coulomb=0"]
    sets += [f"simulation.plant.motors.{name}.coulomb=0" for name in plant.motors]
    functions = ir.roles[role].functions
    for slot in sorted({t.slot for t in chosen}):
        function = ir.functions[functions[slot]]
        slope = KINDS[function.kind].law.slope("ref", tuning.of(function.index))
        base = spec.simulation.references.get(function.name)
        if base is None:
            base = repr(float(next(f for f in spec.functions if f.name == function.name).reference))
        sines = " + ".join(f"{t.acceleration / slope!r}*sin(2*pi*{t.hz}*max(t - {onset!r}, 0))"
                           for t in chosen if t.slot == slot)
        sets.append(f"simulation.references.{function.name}=({base}) + {sines}")
    return sets


def run(spec_path: Path, sets: list[str]) -> tuple[list[str], np.ndarray]:
    """The generated C's run (``fmcc simulate --csv``): the CSV's header and rows."""
    with tempfile.TemporaryDirectory() as scratch:
        csv = Path(scratch) / "run.csv"
        command = [sys.executable, "-m", "fmcc", "simulate", str(spec_path), "--csv", str(csv)]
        command += [a for s in sets for a in ("--set", s)]
        done = subprocess.run(command, capture_output=True, text=True)
        # exit 1 is a check of the scenario failed: the run is measured all the same
        if done.returncode not in (0, 1) or not csv.exists():
            raise RuntimeError(f"the swept-sine run failed ({done.returncode}): {done.stderr.strip()}")
        header = csv.read_text().split("\n", 1)[0].split(",")
        return header, np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)


def fitted(t: np.ndarray, y: np.ndarray, chosen: list[Tone], onset: float) -> np.ndarray:
    """The complex amplitude of every tone in y over the tone's acceleration
    (measure.py, ``tone_amplitudes``: least squares with a quadratic trend)."""
    found = tone_amplitudes(t, y, [tone.hz for tone in chosen], onset)
    return found / np.array([tone.acceleration for tone in chosen])[:, None]


def agreement(analysed) -> list[Agreement]:
    """Every compared entry of G at every tone: the scenario's last role of
    the analysed spec (pipeline.Analysed, of a file: its path and overrides
    are the run's), linearised at its rest point and measured on the
    generated C."""
    from fmcc.schemes.function_modes.analysis.interference import interference
    loaded = analysed.loaded
    spec_path, overrides_given = loaded.path, loaded.overrides
    ir = analysed.ir
    loop = analysed.closed_loops[-1]
    if not (loop.point.usable and loop.stable):
        raise RuntimeError("the scenario's last role has no stable rest point to measure at")
    role = loop.point.role
    chosen = tones(ir, role, analysed.tuning)
    onset = ir.simulation.duration
    # settled to e^-8 of the slowest decaying pole, within 10 s
    settle = min(10.0, 8.0 / abs(loop.decay)) if loop.decay else 1.0
    header, rows = run(spec_path, list(overrides_given)
                       + overrides(loaded, ir, role, analysed.tuning, chosen, onset, settle))
    t = rows[:, header.index("t")]
    window = (t >= onset + settle - 1e-12) & (t < onset + settle + WINDOW - 1e-12)
    functions = ir.roles[role].functions
    names = [ir.functions[f].name for f in functions]
    measured = fitted(t[window], rows[window][:, [header.index(f"x_{n}") for n in names]], chosen, onset)
    G = interference(analysed._linearisation, loop.point,
                     omega=2 * math.pi * np.array([tone.hz for tone in chosen], dtype=float)).G
    found = []
    for k, tone in enumerate(chosen):
        j = tone.slot
        for i in range(len(functions)):
            if i == j or abs(G[k, i, j]) >= COMPARED * abs(G[k, j, j]):
                found.append(Agreement(tone.hz, names[i], names[j], complex(G[k, i, j]),
                                       complex(measured[k, i])))
    return found


def table(rows: list[Agreement]) -> str:
    """The agreement as a Markdown table."""
    lines = ["| Hz | output | input | linearised dB | measured dB | error dB | error ° |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.hz} | {r.output} | {r.input} | {20 * math.log10(abs(r.linear)):.2f} | "
                     f"{20 * math.log10(abs(r.measured)):.2f} | {r.db_error:+.3f} | {r.degree_error:+.2f} |")
    return "\n".join(lines)
