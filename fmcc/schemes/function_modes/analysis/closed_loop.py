"""The whole system in closed loop, linearised at each role's rest point
(issue 15; docs/stability.md, "The whole system").

The per-mode analysis (stability.py) assumes what the method promises: the
DOB decouples the modes at the nominal inertia, and the environment is a
spring held fixed. It misses what couples the modes: the motors' observers
through aTr⁻ᵀ at the configuration where a role works, the true
configuration-dependent inertia, and free bodies moving between contacts.
grasp18's grasp runs away from 2.27 ms while every mode passes. This module
checks the coupled loop, per role interval of the scenario:

1. **The rest point.** The static equilibrium of plant and controller with
   the role's references as they stand at the end of its interval: motors
   and free bodies at rest, the observers settled on the applied torque,
   the controller commanding the current that holds the plant there. Rigid
   and spring couplings latch when a role begins, so the roles are solved in
   the scenario's order, each latching on the rest point of the one before
   (the first on the initial state). Contacts press or not as the plant's
   one-sided model says; a free body nothing holds is held where it is. A
   point not found, or beyond a position limit (a spurious root), is
   reported and not checked.
2. **The linearisation.** The plant's accelerations (derive/plant.py,
   without the Coulomb friction, whose tanh is a step at rest) are
   differentiated exactly by CasADi and discretised exactly under the
   zero-order hold of the current; the controller is the NumPy reference
   step (reference/step.py, the oracle of the generated C), differentiated
   by central differences in the motor angles and its filter states
   (z_v, w_dis, w_reac), with its limits left out (each limit's hold is a
   mode of the per-mode analysis).
3. **The verdict.** Stable when no pole of the closed-loop matrix grows
   faster than ``NEUTRAL_RATE``: poles at z = 1 are the free positions of
   modes no law holds (velocity functions), neutral.

The check is for stability only; the margins are the per-mode analysis's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fmcc.schemes.function_modes.analysis.expm import expm
from fmcc.schemes.function_modes.analysis.stability import bisect_largest, first_failing
from fmcc.schemes.function_modes.derive.plant import arm_coordinates, plant_dynamics
from fmcc.schemes.function_modes.kinds import KINDS
from fmcc.schemes.function_modes.reference.step import ReferenceController
from fmcc.spec import expr
from fmcc.spec.numeric import require_finite

#: growth rate (1/s) under which a pole counts as neutral (see the module
#: docstring): a mode that grows by less than e in 10 s
NEUTRAL_RATE = 0.1
#: the rest point's residual (accelerations, rad/s² or m/s²) that counts as solved
REST_TOLERANCE = 1e-7


@dataclass(frozen=True)
class RestPoint:
    """Where a role's scenario interval comes to rest."""
    role: int
    time: float               # the references' and forces' time
    P: np.ndarray             # plant coordinates: motors, then free bodies
    current: np.ndarray       # the current that holds it
    latched: np.ndarray       # the couplings' latched references in this role
    ref: np.ndarray           # the references at ``time``
    held: tuple[int, ...]     # free bodies that nothing holds, held in place
    solved: bool              # False: no rest point found (the last iterate)
    #: why a point found is not used: it lies beyond a position limit, where
    #: the limit would hold the role elsewhere (a spurious root far off)
    beyond: tuple[str, ...] = ()

    @property
    def usable(self) -> bool:
        return self.solved and not self.beyond


@dataclass(frozen=True)
class RoleLoop:
    """The linearised closed loop of one role at its rest point."""
    role: int
    point: RestPoint
    sample_time: float
    radius: float             # |z| of the fastest-growing (least decaying) pole
    rate: float               # ln|z| / T of that pole (1/s): > 0 grows
    frequency_hz: float       # its frequency
    size: int                 # the closed loop's state dimension
    neutral: int              # poles within NEUTRAL_RATE of z = 1's circle
    decay: float | None       # the slowest decay rate of the others (1/s, < 0)
    decay_hz: float | None    # that pole's frequency
    #: where it is unstable: the largest sample time that keeps it stable
    largest_sample_time: float | None = None
    #: where it is unstable with a delayed link and stable without: the
    #: longest delay each way (samples, 0: none) that keeps it stable
    largest_link_samples: int | None = None
    #: with a jittered link and a stable loop: the small-gain figure of
    #: analysis/link_jitter.py, below 1 where every sequence of delays in
    #: the range is proven stable (None: not computed, or the loop at the
    #: shortest delay does not decay, when nothing is proven)
    jitter_gain: float | None = None
    #: whether the test was made (a jittered link, a stable loop:
    #: link_jitter.py's ``jitter_tested``)
    jitter_tested: bool = False

    @property
    def stable(self) -> bool:
        return self.rate < NEUTRAL_RATE

    @property
    def ok(self) -> bool:
        """What the check requires: stable, where a rest point was found (a
        linearisation elsewhere says little, and is reported only)."""
        return self.stable or not self.point.usable

    def _jitter_figure(self) -> float | None:
        """The small-gain figure at 3 significant digits, rounded up: the
        verdict is the printed figure's (below 1 proves)."""
        if self.jitter_gain is None:
            return None
        shown = float(f"{self.jitter_gain:.3g}")
        return shown if shown >= self.jitter_gain else float(f"{shown + 10 ** (math.floor(math.log10(shown)) - 2):.3g}")

    def as_json(self, ir) -> dict:
        # 6 significant digits, and 0 below 1e-12: these come from a Newton
        # search and eigenvalues, whose last bits differ across BLAS kernels
        def short(v):
            if not math.isfinite(v):
                return None
            return 0.0 if abs(v) < 1e-12 else float(f"{float(v):.6g}")
        jitter = self._jitter_figure()
        return {"role": ir.roles[self.role].name, "ok": self.ok,
                "stable": self.stable if self.point.usable else None,
                "spectral_radius": short(self.radius), "growth_rate": short(self.rate),
                "frequency_hz": short(self.frequency_hz), "states": self.size,
                "neutral_poles": self.neutral,
                "slowest_decay": None if self.decay is None else short(self.decay),
                "slowest_decay_hz": None if self.decay_hz is None else short(self.decay_hz),
                "largest_sample_time": None if self.largest_sample_time is None
                else short(self.largest_sample_time),
                # a delayed link's longest stable round trip (s), where it fails by the delay
                "largest_link_round_trip": None if self.largest_link_samples is None
                else short(2 * self.largest_link_samples * self.sample_time),
                # a jittered link's sufficient test: < 1 proves every sequence of delays stable
                "link_jitter_gain": jitter,
                "link_jitter_proven": None if not self.jitter_tested else jitter is not None and jitter < 1,
                "rest_point": {"time": short(self.point.time), "solved": self.point.solved,
                               "beyond_limits": list(self.point.beyond),
                               "q_r": [short(v) for v in self.point.P[:ir.M]],
                               "bodies": [short(v) for v in self.point.P[ir.M:]],
                               "held_bodies": [ir.simulation.bodies[b].name
                                               for b in self.point.held]}}


class Linearisation:
    """The plant's exact Jacobians, the rest-point equations and the
    reference controller of one IR with its gains (tune.py)."""

    def __init__(self, ir, tuning):
        sim = ir.simulation
        self.ir = ir
        self.tuning = tuning
        M, n = ir.M, sim.plant_size
        P, dP = ca.SX.sym("P", n), ca.SX.sym("dP", n)
        current, t = ca.SX.sym("current", M), ca.SX.sym("t")
        ddP = plant_dynamics(ir, coulomb=False)(P, dP, current, t)[0]
        self.jacobians = ca.Function(
            "plant_jacobians", [P, dP, current, t],
            [ca.jacobian(ddP, P), ca.jacobian(ddP, dP), ca.jacobian(ddP, current)])
        # the controller without its limits (each limit's hold is a mode of
        # the per-mode analysis) and without its Coulomb friction
        self.controller = ReferenceController(dataclasses.replace(ir, limits=()), tuning)
        self.controller.coulomb = np.zeros(M)
        self.limited = ReferenceController(ir, tuning)    # the limits' values, for _beyond_limits
        self.K_t = self.controller.K_tn
        self.statics = {touching: _statics(ir, touching) for touching in (False, True)}
        self._rest = {}
        #: loop_parts' results, by (id of the rest point, sample time): each
        #: entry keeps its point, so that an id is not reused while it lives
        self._parts: dict = {}

    def rest_equations(self, role: int, touching: bool) -> ca.Function:
        """``rest(P, latched, ref, t) → (residual, ∂residual/∂P)`` of one role
        (see :func:`_rest_residual`)."""
        key = (role, touching)
        if key not in self._rest:
            self._rest[key] = _rest_residual(self.ir, self.tuning, role, self.statics[touching])
        return self._rest[key]

    def static(self, P: np.ndarray, t: float, touching: bool = False):
        """(x_F, f_F, K_t I_hold, body accelerations) at rest at P."""
        return tuple(np.array(v).ravel() for v in self.statics[touching](P, t))

    def at_rest(self, P: np.ndarray, torque: np.ndarray, role: int, latched: np.ndarray):
        """The controller's state settled at rest at P under the motor torque
        ``torque`` (K_t I)."""
        state = self.controller.initial_state(role)
        # the reaction observer settles at the torque less the identified
        # gravity (and friction, none at rest: fmcc_observers.h)
        tau_grav = self.controller.gravity_torque(P[:self.ir.M])
        state.z_v, state.w_dis, state.w_reac = P[:self.ir.M].copy(), torque.copy(), torque - tau_grav
        state.latched, state.latch_pending, state.initialized = latched.copy(), 0, 1
        return state

    def command(self, state, q: np.ndarray, ref: np.ndarray):
        """(outputs, next state) of one controller step from a copy of state."""
        state = state.copy()
        slots = len(self.ir.roles[state.role].functions)
        out = self.controller._step(state, q, ref, -np.ones(slots, int))
        return out, state


def _statics(ir, touching: bool) -> ca.Function:
    """``statics(P, t) → (x_F, f_F, K_t I_hold, body accelerations)`` with
    everything at rest: the function positions (eq. 7), the forces the
    reaction-force observer settles on (the identified gravity less the
    holding torque, through aTr⁻ᵀ), the torque that holds the motors, and
    what the free bodies do."""
    sim, M = ir.simulation, ir.M
    n = sim.plant_size
    P, t = ca.SX.sym("P", n), ca.SX.sym("t")
    ddP, torque = plant_dynamics(ir, coulomb=False, touching=touching)(
        P, ca.SX.zeros(n), ca.SX.zeros(M), t)
    holding = -torque                 # K_t I_hold: the torque balance at rest
    q = P[:M]
    env, x_a = arm_coordinates(ir, q)
    aTr = ca.jacobian(x_a, q)
    fTa = ca.DM(np.array(ir.fTa_all.tolist(), dtype=float).reshape(len(ir.functions), M))
    identified = ca.SX.zeros(M)
    if ir.observers.gravity > 0 and ir.links:
        potential = sum(link.mass * ir.observers.gravity * expr.to_casadi(link.position[2], env, {})
                        for link in ir.links)
        identified = ca.gradient(potential, q)
    f_F = ca.mtimes(fTa, ca.solve(aTr.T, identified - holding))
    return ca.Function("statics", [P, t], [ca.mtimes(fTa, x_a), f_F, holding, ddP[M:]])


def _rest_residual(ir, tuning, role: int, statics: ca.Function) -> ca.Function:
    """The rest point's equations of one role: each of its functions' command
    at rest (ẋ = 0; with the DOB on, the command must vanish; without it,
    it must equal the acceleration that the holding torque stands for), and
    the free bodies' accelerations; and their Jacobian in P."""
    M, n = ir.M, ir.simulation.plant_size
    P, t = ca.SX.sym("P", n), ca.SX.sym("t")
    latched, ref = ca.SX.sym("latched", len(ir.functions)), ca.SX.sym("ref", len(ir.functions))
    x_F, f_F, holding, body = statics(P, t)
    rows = [KINDS[ir.functions[f].kind].command(tuning.of(f), x_F[f], 0.0, f_F[f],
                                                ref[f], latched[f])
            for f in ir.roles[role].functions]
    if not ir.observers.dob_enabled:
        # without the DOB the current is J_n·accel/K_t: the command must be
        # the function acceleration T_F·(K_t I_hold / J_n) that holds the plant
        _, x_a = arm_coordinates(ir, P[:M])
        fTa = ca.DM(np.array(ir.fTa_all.tolist(), dtype=float).reshape(len(ir.functions), M))
        held = ca.mtimes(ca.mtimes(fTa, ca.jacobian(x_a, P[:M])),
                         holding / ca.DM([m.inertia for m in ir.motors]))
        rows = [u - held[f] for u, f in zip(rows, ir.roles[role].functions)]
    residual = ca.vertcat(*rows, body)
    return ca.Function("rest", [P, latched, ref, t], [residual, ca.jacobian(residual, P)])


def rest_points(ir, scenario, linear: Linearisation) -> list[RestPoint]:
    """The rest point of every interval of the scenario's role schedule."""
    sim, M = ir.simulation, ir.M
    schedule = list(sim.role_schedule)
    P = np.array(sim.initial_plant, dtype=float)
    compliance = np.array([KINDS[f.kind].compliance(linear.tuning.of(f.index)) for f in ir.functions])
    velocity = [f.index for f in ir.functions if KINDS[f.kind].output == "velocity"]
    points = []
    for i, (start, role) in enumerate(schedule):
        end = schedule[i + 1][0] if i + 1 < len(schedule) else sim.duration
        t = max(start, end - ir.sample_time)
        ref = np.array(scenario(t), dtype=float).ravel()
        # a velocity function's steady motion (grasp18's sum motors turn at
        # 1 rad/s) leaves the linearisation as it is at rest: it moves no arm
        # coordinate, and only the Coulomb friction, left out, depends on it
        ref[velocity] = 0.0
        # the couplings latch at the role's first step, on the rest before it
        x_F, f_F, _, _ = linear.static(P, start)
        latched = x_F - compliance * f_F
        try:
            point = _solve_rest(linear, role, t, P, latched, ref)
        except (np.linalg.LinAlgError, FloatingPointError, RuntimeError, ValueError):
            # a singular holding balance or a non-finite iterate: reported as
            # not found, and not checked
            point = RestPoint(role, t, P, np.zeros(M), latched, ref, (), False)
        points.append(point)
        P = point.P
    return points


def newton_step(equations, P, r, J, arguments, rows, unknowns):
    """(P after one damped Newton step on the rest equations, whether the
    residual fell): the least-norm step (the rest points form a continuum
    along every mode no law holds in place, velocity functions), halved
    until the residual ``r`` falls, down to 1e-4 of it (then the last
    trial). ``equations(P, *arguments)[0]``'s ``rows`` are the residual, P's
    ``unknowns`` move; ``J`` is the residual's Jacobian in them."""
    step = np.linalg.lstsq(J, -r, rcond=None)[0]
    scale = 1.0
    while scale > 1e-4:
        trial = P.copy()
        trial[unknowns] += scale * step
        r_trial = np.array(equations(trial, *arguments)[0]).ravel()[rows]
        if np.all(np.isfinite(r_trial)) and np.linalg.norm(r_trial) < np.linalg.norm(r):
            return trial, True
        scale /= 2
    return trial, False


def _solve_rest(linear: Linearisation, role: int, t: float, P0: np.ndarray,
                latched: np.ndarray, ref: np.ndarray) -> RestPoint:
    """The role's rest point from P0: the true plant from P0; else as if
    every contact touched (smooth: the search does not stall where nothing
    touches yet) and then the true plant from there; else with the free
    bodies held where P0 has them."""
    ir, M = linear.ir, linear.ir.M
    bodies = tuple(range(len(ir.simulation.bodies)))

    def solve(start, held, touching):
        free = [k for b in bodies if b not in held for k in _body_slice(ir, b)]
        unknowns = list(range(M)) + free
        rows = list(range(M)) + free      # a body coordinate's row is its index
        equations = linear.rest_equations(role, touching)
        P = start.copy()
        for _ in range(60):
            r, J = (np.array(v) for v in equations(P, latched, ref, t))
            r, J = r.ravel()[rows], J[np.ix_(rows, unknowns)]
            if not np.all(np.isfinite(r)):
                return start, False
            if np.max(np.abs(r)) < REST_TOLERANCE * 1e-3:
                break
            P, _ = newton_step(equations, P, r, J, (latched, ref, t), rows, unknowns)
        return P, _rests(linear, role, P, latched, ref, t, held)

    P, ok = solve(P0, (), False)
    if not ok:
        P, ok = solve(P0, (), True)
        if not ok:
            P, ok = solve(P, (), False)
    held: tuple[int, ...] = ()
    if not ok and bodies:
        held = bodies
        P, ok = solve(P0, held, False)
    if not ok:
        P = P0
    _, _, torque, _ = linear.static(P, t)
    return RestPoint(role, t, P, torque / linear.K_t, latched, ref, held, ok,
                     _beyond_limits(linear, P) if ok else ())


def _beyond_limits(linear: Linearisation, P: np.ndarray) -> tuple[str, ...]:
    """The position limits P lies beyond (by more than their tolerance)."""
    ir = linear.ir
    if not ir.limits:
        return ()
    _, _, x_L, _, _ = linear.limited.kinematics(P[:ir.M])
    return tuple(limit.name for limit, value in zip(ir.limits, x_L)
                 if limit.kind != "motor_velocity"
                 and not limit.lower - limit.tolerance <= value <= limit.upper + limit.tolerance)


def _rests(linear: Linearisation, role: int, P, latched, ref, t, held) -> bool:
    """Whether P is at rest by the reference controller itself (the oracle
    of the generated C) on the true plant: it commands the holding current,
    and every free body not held stays put."""
    ir, M = linear.ir, linear.ir.M
    _, _, torque, body = linear.static(P, t)
    out, _ = linear.command(linear.at_rest(P, torque, role, latched), P[:M], ref)
    motors = linear.K_t * out.current - torque
    free = [k - M for b in range(len(ir.simulation.bodies)) if b not in held
            for k in _body_slice(ir, b)]
    residual = np.concatenate([motors / linear.controller.J_n, body[free]])
    return bool(np.all(np.isfinite(residual)) and np.max(np.abs(residual)) < REST_TOLERANCE)


def _body_slice(ir, b: int) -> range:
    k = ir.simulation.body_offset(b)
    return range(k, k + ir.simulation.bodies[b].size)


@dataclass(frozen=True)
class LoopParts:
    """The pieces of a role's closed loop at its rest point (closed_loop_matrix):
    the linearised plant in continuous time over the coordinates that take
    part, ``ẍ = AP δP + AV δṖ + B δI``, and the controller's current and
    next filter state against (filters s, motor angles q), sampled at ``T``:
    ``I = G_s s + G_q q``, ``s⁺ = H_s s + H_q q``."""
    AP: np.ndarray
    AV: np.ndarray
    B: np.ndarray
    G_s: np.ndarray
    G_q: np.ndarray
    H_s: np.ndarray
    H_q: np.ndarray
    T: float
    keep: list
    what: str
    #: with a delayed link (``linked``), the parts of one controller seeing
    #: both sides at once
    unlinked: "LoopParts | None" = None
    #: with a delayed link, the columns of (filters, angles) the sides send
    #: each other, in the order of each copy of them in the filters
    sent: tuple[int, ...] = ()

    def continuous(self, AP=None, AV=None, B=None) -> tuple[np.ndarray, np.ndarray]:
        """(A_c, B_c) of the plant's state (P, Ṗ), with its matrices replaced
        where given (robustness.py varies the inertia and torque constant)."""
        AP, AV, B = (self.AP if AP is None else AP, self.AV if AV is None else AV,
                     self.B if B is None else B)
        m = len(self.keep)
        A_c = np.zeros((2 * m, 2 * m))
        A_c[:m, m:], A_c[m:, :m], A_c[m:, m:] = np.eye(m), AP, AV
        return A_c, np.vstack([np.zeros_like(B), B])


def hold(A_c: np.ndarray, B_c: np.ndarray, h: float, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(e^{A h}, ∫₀ʰ e^{A s} ds B): the exact zero-order hold over h."""
    n, k = B_c.shape
    block = np.zeros((n + k, n + k))
    block[:n, :n], block[:n, n:] = A_c, B_c
    with np.errstate(over="ignore", invalid="ignore"):    # checked at once
        E = expm(block * h)
    require_finite(what, "the plant's zero-order hold", E)
    return E[:n, :n], E[:n, n:]


def loop_parts(linear: Linearisation, point: RestPoint, sample_time: float | None = None) -> LoopParts:
    """The plant's Jacobians and the controller's at a rest point (see
    :class:`LoopParts`), computed once per point and sample time: the
    verdict, the robustness searches and the uncertainty box's vertices
    all start from them (0.35 s a role on grasp18: the controller's central
    differences)."""
    T = linear.ir.sample_time if sample_time is None else sample_time
    key = (id(point), T)
    found = linear._parts.get(key)
    if found is None or found[0] is not point:
        found = linear._parts[key] = (point, _loop_parts(linear, point, T))
    return found[1]


def central_differences(function, x0: np.ndarray, linear: int = 0) -> np.ndarray:
    """∂function/∂x at x0, a column a coordinate, by central differences of
    step 1e-6 (relative above 1): the controller's step is linear in what it
    is differentiated in but for its kinematics, and this step keeps the
    truncation far below the rounding. The first ``linear`` coordinates,
    in which ``function`` is linear (the controller's filter states), take
    the forward difference from function(x0): exact as the central one,
    and one evaluation a column instead of two (0.6 s of grasp18's compile)."""
    columns = []
    at = function(x0) if linear else None
    for j in range(len(x0)):
        h = 1e-6 * max(1.0, abs(x0[j]))
        e = np.zeros(len(x0))
        e[j] = h
        if j < linear:
            columns.append((function(x0 + e) - at) / h)
        else:
            columns.append((function(x0 + e) - function(x0 - e)) / (2 * h))
    return np.array(columns).T


def _loop_parts(linear: Linearisation, point: RestPoint, T: float) -> LoopParts:
    ir = linear.ir
    controller = linear.controller
    if T != ir.sample_time:
        controller = ReferenceController(dataclasses.replace(ir, limits=(), sample_time=T), linear.tuning)
        controller.coulomb = np.zeros(ir.M)
    M, n = ir.M, len(point.P)
    zero = np.zeros(n)
    AP, AV, B = (np.array(j) for j in linear.jacobians(point.P, zero, point.current, point.time))
    # expm and eigvals raise on a non-finite matrix: a spec whose numbers
    # overflow here is refused at them (fmcc/spec/numeric.py), not a traceback
    what = f"the whole closed loop of role '{ir.roles[point.role].name}', linearised at its rest point,"
    require_finite(what, "the plant's linearisation", AP, AV, B)
    # bodies held at the rest point, and bodies no contact touches there, leave the loop
    keep = [k for k in range(n) if k < M or not _untouched(ir, point, AP, AV, k)]
    AP, AV, B = AP[np.ix_(keep, keep)], AV[np.ix_(keep, keep)], B[keep]
    # the controller: current and next filter state against (filters, q)
    state = linear.at_rest(point.P, linear.K_t * point.current, point.role, point.latched)
    ref = point.ref
    s0 = np.concatenate([state.z_v, state.w_dis, state.w_reac])
    q0 = point.P[:M]

    def step(s, q):
        trial = state.copy()
        trial.z_v, trial.w_dis, trial.w_reac = s[:M].copy(), s[M:2 * M].copy(), s[2 * M:].copy()
        slots = len(ir.roles[point.role].functions)
        out = controller._step(trial, q, ref, -np.ones(slots, int))
        return np.concatenate([out.current, trial.z_v, trial.w_dis, trial.w_reac])

    # rows: current, filters; columns: filters, q
    D = central_differences(lambda x: step(x[:3 * M], x[3 * M:]), np.concatenate([s0, q0]), linear=3 * M)
    require_finite(what, "the controller's linearisation", D)
    parts = LoopParts(AP, AV, B, D[:M, :3 * M], D[:M, 3 * M:], D[M:, :3 * M], D[M:, 3 * M:], T, keep, what)
    return link_parts(ir, parts)


def link_parts(ir, parts: LoopParts) -> LoopParts:
    """``parts`` split across the spec's delayed link, a jittered one at its
    longest delay (docs/bilateral.md, "Delay"), keeping the parts without the
    link as ``unlinked``; ``parts`` themselves where the spec has no link."""
    if ir.communication is None:
        return parts
    return dataclasses.replace(linked(parts, ir.communication.longest, ir.communication.sites), unlinked=parts)


def linked(parts: LoopParts, samples: int, sites: tuple[int, ...],
           read: tuple[int, int] | None = None) -> LoopParts:
    """The controller of ``parts`` split across a delayed bilateral link
    (docs/bilateral.md, "Delay"; reference/link.py): each motor's current
    and filters are computed on its side (``sites``) from that side's
    motors' filters and angles now, and from the other side's as they were
    d = ``samples`` samples before. What a side sends, its motors' angles,
    velocities and environment torques, is a linear function of its motors'
    angles and filters, so the delay is d copies of them in the
    controller's state: s' = (s, h₁ … h_d), h_j those of sample k − j, only
    the columns the other side reads (z_v, w_reac and the angles: the DOB's
    w_dis drives its own motor's current only), and the other side's
    columns read h_d. Linearised at a rest point, where what was sent is
    what is measured, each side's step is the whole step's: its rows are
    the whole step's. ``read`` (each 1 … d, default d) is, per sending
    side (0 the master's), the copy its messages are read from: a message
    that many samples old, with d copies kept (analysis/link_jitter.py
    switches between them)."""
    M, d = parts.G_q.shape[0], samples
    read = (d, d) if read is None else read
    if not all(1 <= r <= d for r in read):
        raise ValueError(f"a message read {read} samples old, with {d} kept")
    f = parts.H_s.shape[0]                                 # 3M: z_v, w_dis, w_reac
    side = np.array(sites)
    filter_side = side[np.arange(f) % M]
    row_side = np.concatenate([side, filter_side])         # rows: currents, filters
    remote = row_side[:, None] != np.concatenate([filter_side, side])[None, :]
    whole = np.vstack([np.hstack([parts.G_s, parts.G_q]), np.hstack([parts.H_s, parts.H_q])])
    now, then = np.where(remote, 0.0, whole), np.where(remote, whole, 0.0)
    # the columns the other side reads: a structurally absent one is exactly 0
    sent = np.flatnonzero(np.any(then != 0, axis=0))
    width = len(sent)
    size = f + d * width
    G_s, H_s = np.zeros((M, size)), np.zeros((size, size))
    H_q = np.zeros((size, M))
    G_s[:, :f], H_s[:f, :f], H_q[:f] = now[:M, :f], now[M:, :f], now[M:, f:]
    for sender, age in enumerate(read):           # each sender's columns of the copy read: h_age
        own = np.flatnonzero(side[sent % M] == sender)
        columns = f + (age - 1) * width + own
        G_s[:, columns], H_s[:f, columns] = then[:M, sent[own]], then[M:, sent[own]]
    # h₁ = this sample's (filters, angles) at the sent columns; h_{j+1} = h_j
    from_filters, from_angles = sent < f, sent >= f
    H_s[f + np.flatnonzero(from_filters), sent[from_filters]] = 1.0
    H_q[f + np.flatnonzero(from_angles), sent[from_angles] - f] = 1.0
    for j in range(1, d):
        H_s[f + j * width:f + (j + 1) * width, f + (j - 1) * width:f + j * width] = np.eye(width)
    return dataclasses.replace(parts, G_s=G_s, G_q=now[:M, f:], H_s=H_s, H_q=H_q,
                               sent=tuple(int(c) for c in sent))


def sampled_loop(parts: LoopParts, A_c: np.ndarray | None = None, B_c: np.ndarray | None = None,
                 delay: float = 0.0) -> np.ndarray:
    """The closed loop's matrix over one sample, δz[k+1] = A δz[k], with the
    plant (A_c, B_c) (default: ``parts``'), and the current applied
    ``delay`` seconds after the sample it is computed at (a computation or
    transport delay, d whole samples and a fraction α: during a sample the
    current of d + 1 samples before holds for α T, then that of d samples
    before). The state is (P, Ṗ, the controller's filters, and the d + 1
    currents before, where there is a delay)."""
    if A_c is None:
        A_c, B_c = parts.continuous()
    T, what = parts.T, parts.what
    M = parts.G_q.shape[0]
    n, f = A_c.shape[0], parts.H_s.shape[0]
    C = np.zeros((M, n))
    C[:, :M] = np.eye(M)
    G_x, G_s = parts.G_q @ C, parts.G_s
    if delay <= 0:
        Ad, Bd = hold(A_c, B_c, T, what)
        A = np.block([[Ad + Bd @ G_x, Bd @ G_s], [parts.H_q @ C, parts.H_s]])
        require_finite(what, "the closed-loop matrix", A)
        return A
    d = int(delay // T)
    alpha = delay / T - d
    # Γ0 acts on u[k-d] (the last (1-α)T of the sample), Γ1 on u[k-d-1]
    Ad, G0 = hold(A_c, B_c, (1 - alpha) * T, what)
    Aa, Ga = hold(A_c, B_c, alpha * T, what)
    G1 = Ad @ Ga
    Ad = Ad @ Aa
    size = n + f + (d + 1) * M
    A = np.zeros((size, size))
    A[:n, :n] = Ad
    A[n:n + f, :n], A[n:n + f, n:n + f] = parts.H_q @ C, parts.H_s
    past = n + f                                  # u[k-1], u[k-2], ..., u[k-d-1]

    def u_block(j):                               # the columns of u[k-j], j >= 1
        return slice(past + (j - 1) * M, past + j * M)
    # the plant: u[k-d] is this sample's command where d = 0
    for gamma, j in ((G0, d), (G1, d + 1)):
        if j == 0:
            A[:n, :n] += gamma @ G_x
            A[:n, n:n + f] += gamma @ G_s
        else:
            A[:n, u_block(j)] += gamma
    # the history shifts: u[k] becomes the newest past current
    A[u_block(1), :n], A[u_block(1), n:n + f] = G_x, G_s
    for j in range(2, d + 2):
        A[u_block(j), u_block(j - 1)] = np.eye(M)
    require_finite(what, "the closed-loop matrix", A)
    return A


def closed_loop_matrix(linear: Linearisation, point: RestPoint,
                       sample_time: float | None = None) -> tuple[np.ndarray, list[int]]:
    """(A, kept): the closed loop of a role linearised at its rest point, one
    sample at ``sample_time`` (default the spec's), δx[k+1] = A δx[k], over
    the state (P[kept], dP[kept], z_v, w_dis, w_reac): the plant's
    coordinates that take part (the motors, and the free bodies a contact
    holds), their rates, and the controller's filters."""
    parts = loop_parts(linear, point, sample_time)
    return sampled_loop(parts), parts.keep


def growth_rates(poles: np.ndarray, T: float) -> np.ndarray:
    """Each pole's rate of growth in 1/s (negative: decaying), ln|z| / T;
    a loop is stable while the largest is below ``NEUTRAL_RATE``."""
    return np.log(np.maximum(np.abs(poles), 1e-300)) / T


def role_loop(linear: Linearisation, point: RestPoint, sample_time: float | None = None) -> RoleLoop:
    """The closed loop of a role linearised at its rest point, at
    ``sample_time`` (default the spec's): its poles' verdict."""
    T = linear.ir.sample_time if sample_time is None else sample_time
    poles = np.linalg.eigvals(closed_loop_matrix(linear, point, T)[0])
    rates = growth_rates(poles, T)
    hz = np.abs(np.angle(poles)) / (2 * math.pi * T)
    worst = int(np.argmax(rates))
    decaying = np.flatnonzero(rates <= -NEUTRAL_RATE)
    slowest = int(decaying[np.argmax(rates[decaying])]) if len(decaying) else None
    return RoleLoop(point.role, point, T, float(abs(poles[worst])), float(rates[worst]),
                    float(hz[worst]), len(poles), int(np.sum(np.abs(rates) < NEUTRAL_RATE)),
                    None if slowest is None else float(rates[slowest]),
                    None if slowest is None else float(hz[slowest]))


def _untouched(ir, point: RestPoint, AP, AV, k: int) -> bool:
    """Whether plant coordinate k (a free body's) is held, or feels nothing
    of the rest of the plant at the rest point."""
    for b in point.held:
        if k in _body_slice(ir, b):
            return True
    M = ir.M
    body = next(b for b in range(len(ir.simulation.bodies)) if k in _body_slice(ir, b))
    rows = list(_body_slice(ir, body))
    return not (np.any(AP[rows, :M]) or np.any(AP[:M][:, rows]))


def closed_loops(ir, tuning, scenario, linear: Linearisation | None = None) -> tuple[RoleLoop, ...]:
    """Every role interval of the scenario, linearised at its rest point at
    the spec's sample time, with the functions' gains ``tuning`` (``linear``:
    their :class:`Linearisation`, built here when not given); where one is
    unstable, the largest sample time that keeps it stable. Empty without a
    simulation section."""
    if ir.simulation is None:
        return ()
    linear = Linearisation(ir, tuning) if linear is None else linear
    loops = []
    for point in rest_points(ir, scenario, linear):
        if not point.usable:
            loops.append(RoleLoop(point.role, point, ir.sample_time, math.nan, math.nan, math.nan,
                                  0, 0, None, None))
            continue
        loop = role_loop(linear, point)
        if not loop.ok and ir.communication is not None:
            loop = dataclasses.replace(loop, largest_link_samples=_longest_link(linear, point))
        if not loop.ok and loop.largest_link_samples is None:
            loop = dataclasses.replace(loop, largest_sample_time=_largest_stable(linear, point))
        loops.append(loop)
    return tuple(loops)


#: a path sample closer than this to its role's rest point (the largest
#: difference of a motor angle, rad or m) adds nothing to the rest point's check
PATH_LOOP_DISTANCE = 1e-3


def path_loops(linear: Linearisation, path, loops: tuple[RoleLoop, ...]) -> tuple[RoleLoop, ...]:
    """The whole loop of each role linearised where its scenario path goes
    farthest from the role's rest point (analysis/path.py's samples, the
    largest motor-angle difference, among those within the position
    limits): the configuration where the rest point's verdict is least
    likely to carry over. One sample a role, for the
    cost (0.3–0.8 s a linearisation on grasp18 and the Panda pair); none
    where the path stays within PATH_LOOP_DISTANCE of the rest point."""
    ir = linear.ir
    found = []
    for loop in loops:
        if not loop.point.usable:
            continue
        rest = loop.point.P[:ir.M]
        # where a limit would hold the robot instead, the path's rest (which
        # leaves the limits out) is not where it goes
        own = [s for s in path if s.role == loop.role and s.solved and s.P
               and not _beyond_limits(linear, np.array(s.P))]
        if not own:
            continue
        far = max(own, key=lambda s: float(np.max(np.abs(np.array(s.q_r) - rest))))
        if float(np.max(np.abs(np.array(far.q_r) - rest))) < PATH_LOOP_DISTANCE:
            continue
        P = np.array(far.P)
        torque = linear.static(P, far.time)[2]
        held = tuple(range(len(ir.simulation.bodies))) if far.bodies_held else ()
        point = RestPoint(loop.role, far.time, P, torque / linear.K_t, np.array(far.latched),
                          np.array(far.ref), held, True)
        found.append(role_loop(linear, point))
    return tuple(found)


def path_loop_errors(ir, loops: tuple[RoleLoop, ...], rest: tuple[RoleLoop, ...] = ()) -> list:
    """One located error at the role for each role whose whole loop is
    unstable at a configuration of its scenario path, and stable at its rest
    point (``rest``: an unstable rest point has its own error, at
    sample_time)."""
    from fmcc.errors import SpecError
    unstable_at_rest = {r.role for r in rest if not r.ok}
    errors = []
    for loop in loops:
        if loop.ok or loop.role in unstable_at_rest:
            continue
        role = ir.roles[loop.role]
        where = ", ".join(f"{n} = {0.0 if abs(v) < 1e-12 else v:.4g}"
                          for n, v in zip(ir.r_names, loop.point.P[:ir.M]))
        errors.append(SpecError(role.path, (
            f"role '{role.name}': the whole closed loop, linearised where the scenario's path takes "
            f"it at t = {loop.point.time:.4g} s ({where}), is unstable: it grows {loop.rate:.3g}/s at "
            f"{loop.frequency_hz:.3g} Hz, though it is stable at the role's rest point; lower the gains "
            f"of the functions that act there, or keep the path away from that configuration")))
    return errors


def _largest_stable(linear: Linearisation, point: RestPoint) -> float | None:
    """The largest sample time below the spec's at which the role's loop is
    stable: halving until it is (down to 1/1024 of it), then 12 bisections."""
    return bisect_largest(lambda T: role_loop(linear, point, T).stable, linear.ir.sample_time,
                          steps=12, halvings=10)


def _longest_link(linear: Linearisation, point: RestPoint) -> int | None:
    """The longest delay each way (samples, below the spec's) at which the
    role's loop is stable, by bisection: 0 where only the loop without the
    link is; None where that one is unstable too (the delay is not what
    fails)."""
    whole = loop_parts(linear, point).unlinked
    sites = linear.ir.communication.sites

    def stable(d: int) -> bool:      # role_loop's verdict on the loop with d samples each way
        A = sampled_loop(whole if d == 0 else linked(whole, d, sites))
        return float(np.max(growth_rates(np.linalg.eigvals(A), whole.T))) < NEUTRAL_RATE
    if not stable(0):
        return None
    low, high = 0, linear.ir.communication.longest      # stable at low, unstable at high
    while high - low > 1:
        middle = (low + high) // 2
        low, high = (middle, high) if stable(middle) else (low, middle)
    return low


def closed_loop_boundary(ir, tuning, scenario, limit: float = 1.0) -> float | None:
    """The sample time from which the first role's loop is unstable (the
    sweep test's boundary): doubling from the spec's, then bisection; None
    when none is up to ``limit`` or the spec's already is."""
    linear = Linearisation(ir, tuning)
    points = [p for p in rest_points(ir, scenario, linear) if p.usable]

    return first_failing(lambda T: all(role_loop(linear, p, T).stable for p in points),
                         ir.sample_time, limit, 12)


def closed_loop_errors(ir, loops: tuple[RoleLoop, ...], modes_pass: bool = False) -> list:
    """One located error at ``sample_time`` for the roles whose whole loop
    is unstable at their rest points, with the largest sample time that
    keeps them all stable; ``modes_pass``: every mode passes on its own (the
    line then says so)."""
    from fmcc.errors import SpecError
    errors = _link_errors(ir, [loop for loop in loops if not loop.ok and loop.largest_link_samples is not None])
    failing = [loop for loop in loops if not loop.ok and loop.largest_link_samples is None]
    if not failing:
        return errors
    worst = max(failing, key=lambda loop: loop.rate)
    names = ", ".join(dict.fromkeys(f"'{ir.roles[loop.role].name}'" for loop in failing))
    which = (f"role {names}, linearised at its rest point" if len(failing) == 1
             else f"roles {names}, linearised at the rest point of each")
    nyquist = 0.5 / ir.sample_time
    kind = ("a real mode" if worst.frequency_hz < 1e-9 * nyquist else
            f"an oscillation at the Nyquist frequency ({nyquist:.4g} Hz)"
            if worst.frequency_hz > (1 - 1e-9) * nyquist else f"a {worst.frequency_hz:.3g} Hz mode")
    growth = f"{kind} grows ×{worst.radius:.4g} per sample"
    largest = [loop.largest_sample_time for loop in failing]
    fix = (f"it is stable up to sample_time {min(largest):.3g} s" if all(largest)
           else "no smaller sample_time makes it stable")
    return errors + [SpecError(("sample_time",), (
        f"the whole closed loop of {which} in the scenario, is unstable at sample_time "
        f"{ir.sample_time:g} s: {growth}"
        + (" (every mode passes alone, at the nominal configuration: the modes couple)"
           if modes_pass else "") + f"; {fix}"))]


def _link_errors(ir, failing: list[RoleLoop]) -> list:
    """One located error at the link's ``delay`` for the roles whose whole
    loop is unstable with the delayed link and stable without it, with the
    longest round trip that keeps them all stable."""
    from fmcc.errors import SpecError
    if not failing:
        return []
    link, T = ir.communication, ir.sample_time
    worst = max(failing, key=lambda loop: loop.rate)
    names = ", ".join(dict.fromkeys(f"'{ir.roles[loop.role].name}'" for loop in failing))
    longest = min(loop.largest_link_samples for loop in failing)
    fix = ("it is stable only without the delay" if not longest else
           f"it is stable up to a round trip of {2 * longest * T:.6g} s ({longest} samples each way)"
           if not link.jitter else f"it is stable up to a longest delay of {longest} samples each way "
           f"({longest * T:.6g} s)")
    delay = (f"the link's round trip of {link.round_trip:g} s ({link.samples} samples each way)"
             if not link.jitter else
             f"the link's longest delay, {link.longest} samples each way ({link.samples} and a jitter of "
             f"{link.jitter})")
    return [SpecError(link.path, (
        f"the whole closed loop of role{'s' if len(failing) > 1 else ''} {names}, linearised at its rest "
        f"point, is unstable with {delay}: it grows {worst.rate:.3g}/s at {worst.frequency_hz:.3g} Hz; "
        f"{fix}, or lower the gains of the bilateral functions"))]
