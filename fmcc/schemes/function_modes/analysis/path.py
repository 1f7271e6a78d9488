"""Where the robot will be: each role's scenario path, sampled (issue 28,
items 5–6; docs/design-choices.md, "Verdicts along the path").

The verdicts that depend on the configuration (σ_min of fTr, eq. 9; the
fallback table's answers, Section III-C) were judged at the nominal
configuration and over the limited joints' box. The scenario carries the
robot elsewhere, so they are also judged at configurations of its path.

The path is the scenario's *quasi-static* closed loop: at each sample time
of a role's interval, the rest point of plant and controller with the
references as they stand then (analysis/closed_loop.py's rest equations:
every function's command at rest vanishes, the free bodies balance), found
by Newton from the sample before. Rigid and spring couplings latch on the
point where their role begins, as in the scenario. A velocity function's
steady motion is left out (as in the closed-loop check): it moves no arm
coordinate in the examples. Running the reference closed loop itself
(reference/simulate.py) would cost 40–60 s on grasp18 and the Panda pair;
the rest points cost well under a second per role. What the path misses is
the transient: the tracking lag of a ramp and an overshoot.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fmcc.schemes.function_modes.analysis.closed_loop import newton_step
from fmcc.schemes.function_modes.kinds import KINDS

#: sampled configurations per role interval of the scenario (at most one per
#: control sample)
PATH_SAMPLES = 40
#: run-time procedures the fallback checks may run along one role's path
#: (entries of the table × samples): the samples for them are thinned to
#: fit, but never below ``FALLBACK_PATH_LEAST`` (grasp18, 94 entries a role,
#: gets 11 of its 40 a role; the Panda's 21 entries get all 40)
FALLBACK_PATH_BUDGET = 1000
FALLBACK_PATH_LEAST = 8
#: the rest equations' residual (rad/s², m/s², N) at which a sample counts as solved
PATH_TOLERANCE = 1e-6


@dataclass(frozen=True)
class PathSample:
    """One configuration of the scenario's path."""
    #: index of the role (in ``ir.roles``) the schedule runs there
    role: int
    time: float
    q_r: tuple[float, ...]
    q_v: tuple[float, ...]
    #: False: the rest equations were not solved there (the sample is the
    #: last iterate, and the verdicts skip it)
    solved: bool
    #: the whole plant's coordinates there (motors, then free bodies), the
    #: couplings' latched references, the references, and whether the free
    #: bodies were held in place (nothing balanced them): the rest point the
    #: whole-loop check linearises at (closed_loop.path_loops)
    P: tuple[float, ...] = field(default=(), compare=False)
    latched: tuple[float, ...] = field(default=(), compare=False)
    ref: tuple[float, ...] = field(default=(), compare=False)
    bodies_held: bool = field(default=False, compare=False)


def _settle(equations, P0, latched, ref, t, unknowns, iterations: int = 30):
    """Newton (closed_loop.py's damped step) on the rest equations from P0."""
    P = P0.copy()
    for _ in range(iterations):
        r, J = (np.array(v) for v in equations(P, latched, ref, t))
        r, J = r.ravel()[unknowns], J[np.ix_(unknowns, unknowns)]
        if not np.all(np.isfinite(r)):
            return P0, False
        if np.max(np.abs(r)) < PATH_TOLERANCE:
            return P, True
        P, fell = newton_step(equations, P, r, J, (latched, ref, t), unknowns, unknowns)
        if not fell:
            return P, False
    r = np.array(equations(P, latched, ref, t)[0]).ravel()[unknowns]
    return P, bool(np.all(np.isfinite(r)) and np.max(np.abs(r)) < PATH_TOLERANCE)


def scenario_path(ir, scenario, linear, samples: int = PATH_SAMPLES) -> tuple[PathSample, ...]:
    """The scenario's quasi-static path, ``samples`` per role interval
    (evenly in time, the interval's end included), with the rest equations
    of ``linear`` (a :class:`~fmcc.schemes.function_modes.analysis.closed_loop.Linearisation`).
    Empty without a simulation section."""
    sim = ir.simulation
    if sim is None:
        return ()
    M = ir.M
    vTr = np.array(ir.vTr.tolist(), dtype=float)
    compliance = np.array([KINDS[f.kind].compliance(linear.tuning.of(f.index)) for f in ir.functions])
    velocity = [f.index for f in ir.functions if KINDS[f.kind].output == "velocity"]
    bodies = [k for b in range(len(sim.bodies)) for k in range(sim.body_offset(b),
                                                                 sim.body_offset(b) + sim.bodies[b].size)]
    schedule = list(sim.role_schedule)
    P = np.array(sim.initial_plant, dtype=float)
    found = []
    for i, (start, role) in enumerate(schedule):
        end = schedule[i + 1][0] if i + 1 < len(schedule) else sim.duration
        count = max(1, min(samples, int(round((end - start) / ir.sample_time))))
        x_F, f_F, _, _ = linear.static(P, start)
        latched = x_F - compliance * f_F
        for k in range(count):
            t = start + (end - start) * (k + 1) / count
            t = min(t, end - ir.sample_time) if end - start > ir.sample_time else start
            ref = np.array(scenario(t), dtype=float).ravel()
            ref[velocity] = 0.0
            solved = False
            # the free bodies balance; where they cannot (nothing holds them
            # yet), they are held where they are
            for touching, unknowns in ((False, list(range(M)) + bodies), (True, list(range(M)) + bodies),
                                       (False, list(range(M)))):
                trial, solved = _settle(linear.rest_equations(role, touching), P, latched, ref, t, unknowns)
                if solved:
                    break
            if solved:
                P = trial
            found.append(PathSample(role, float(t), tuple(float(v) for v in P[:M]),
                                    tuple(float(v) for v in vTr @ P[:M]), solved,
                                    tuple(float(v) for v in P), tuple(float(v) for v in latched),
                                    tuple(float(v) for v in ref), solved and len(unknowns) == M < len(P)))
    return tuple(found)


def thinned(path: tuple[PathSample, ...], entries: dict[int, int],
            budget: int = FALLBACK_PATH_BUDGET, least: int = FALLBACK_PATH_LEAST) -> tuple[PathSample, ...]:
    """The solved samples of each role's path for the fallback checks: the
    distinct configurations, at most ``max(least, budget // entries[role])``
    of them a role, evenly spread in time (the last one kept)."""
    kept = []
    for role in sorted({s.role for s in path}):
        distinct, seen = [], set()
        for sample in path:
            if sample.role == role and sample.solved and sample.q_v not in seen:
                seen.add(sample.q_v)
                distinct.append(sample)
        room = max(least, budget // max(1, entries.get(role, 1)))
        if len(distinct) > room:
            picks = sorted({int(round(k * (len(distinct) - 1) / (room - 1))) for k in range(room)})
            distinct = [distinct[k] for k in picks]
        kept += distinct
    return tuple(kept)


@dataclass(frozen=True)
class PathSigma:
    """σ_min of one role's fTr along its path."""
    role: str
    samples: int
    solved: int
    sigma_min: float | None
    worst: PathSample | None


def path_sigma(derived, path: tuple[PathSample, ...], rows_at) -> list[PathSigma]:
    """The least σ_min of every role's rows over its solved path samples;
    ``rows_at(q_v)`` gives T_F (all functions × M) at a virtual configuration."""
    from fmcc.schemes.function_modes.analysis.rank import sigma_min
    ir = derived.ir
    reports = []
    for role in ir.roles:
        own = [s for s in path if s.role == role.index]
        solved = [s for s in own if s.solved]
        if not solved:
            reports.append(PathSigma(role.name, len(own), 0, None, None))
            continue
        sigmas = [sigma_min(rows_at(s.q_v)[list(role.functions), :]) for s in solved]
        worst = int(np.argmin(sigmas))
        reports.append(PathSigma(role.name, len(own), len(solved), float(sigmas[worst]), solved[worst]))
    return reports
