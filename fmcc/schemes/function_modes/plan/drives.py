"""How the harness drives each performance limit into its bound (issue 4).

A drive runs in one role. It starts from the scenario's own state a little
after the role first begins (``SETTLE``), so that a grasp already holds the
object, and from there moves the references of the role's functions so that
the limited variable heads for its bound. The moves are ramped at a constant
rate (the whole move in ``DRIVE_RAMP`` seconds), going on past it if need be,
up to ``DRIVE_MAX_RAMP`` times, until the limit engages; then they freeze.

Which functions move is decided here, at the nominal configuration, and so
are the moves the harness falls back on. The harness then aims each drive
again, by the same rules, from the linearisation at the configuration the
drive starts from (``aim_drive`` in fmcc/runtime/fmcc_modes_harness.c): by then the scenario
may have carried the arms far from the nominal pose (the Panda pair's lift
brings the elbow within 0.07 rad of its bound), and a move aimed at the
nominal pose would run into another limit first. Where the rules find no aim
at the start, the nominal moves stand.

Which references move:

* the function the compile-time table says the limit displaces pushes alone,
  by Δ/g with g = t_L·fTr⁻¹·e_slot, Δ 1.5 times the distance to the bound
  it reaches first, in the direction where no other position limit comes
  first on the linearised path —
  Fig. 1(c), where moving carries robot B into its limit, and the physical
  story of every limit: the task that would carry the variable past its bound
  is the one the limit halts. For a velocity limit that function must be a
  velocity one;
* otherwise (the displaced function is a force one, or of the wrong kind, or
  another limit comes first in either direction), a position limit is driven
  by a joint-space move of its variable alone, dq_r = t_L⁺·Δ (Δ 1.5 times
  the distance to its nearer bound), mapped to every function's reference,
  Δx_f = t_f·dq_r, provided no force function would have to move.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fmcc.schemes.function_modes.analysis.rank import evaluate_kinematics
from fmcc.schemes.function_modes.analysis.table import FallbackEntry
from fmcc.schemes.function_modes.derive import DerivedSystem
from fmcc.schemes.function_modes.derive.plant import plant_dynamics
from fmcc.schemes.function_modes.ir import SystemIR
from fmcc.schemes.function_modes.kinds import KINDS

#: the most a drive waits for the role to settle (the ramp's timing, which
#: the harness runs, is in constants.py: DRIVE_RAMP, DRIVE_MAX_RAMP)
SETTLE = 0.5
#: a function whose move is below this is left alone
NEGLIGIBLE = 1e-9


#: a drive approaches its bound at a speed from which the stop takes no more
#: than this share of the limit's tolerance, with no more than this share of
#: the motors' current limits (the other functions and gravity take the rest)
#: (:func:`approach_speeds`)
TOLERANCE_SHARE = 0.5
CURRENT_SHARE = 0.5


#: how the harness aims a drive again at its start (``Drive.aim``): the
#: function of the only move pushes alone, or the limited variable moves alone
AIM_DISPLACED, AIM_JOINT = 0, 1


@dataclass(frozen=True)
class Drive:
    role: int
    limit: int
    #: (function, latched, delta): each reference's move, planned at the
    #: nominal configuration
    moves: tuple[tuple[int, bool, float], ...]
    #: AIM_DISPLACED or AIM_JOINT; None: the moves stand as planned
    aim: int | None = None


def drive_starts(ir: SystemIR) -> list[float]:
    """When a drive in each role starts: ``SETTLE`` seconds (at most half the
    segment) after the scenario first switches to that role, or 0 for a role
    the scenario never reaches (the drive then starts in it from rest)."""
    starts = [0.0] * len(ir.roles)
    if ir.simulation is None:
        return starts
    schedule = list(ir.simulation.role_schedule)
    ends = [t for t, _ in schedule[1:]] + [ir.simulation.duration]
    seen = set()
    for (at, role), end in zip(schedule, ends):
        if role not in seen:
            seen.add(role)
            starts[role] = at + min(SETTLE, (end - at) / 2)
    return starts


def _bound_distance(limit, value: float) -> float:
    bound = limit.upper if limit.upper - value <= value - limit.lower else limit.lower
    return bound - value


def _first_bound(ir, limit, rates, x_L) -> float | None:
    """The distance to the bound the driven limit reaches first on the
    linearised path x_L + s·rates, s > 0 or s < 0, taking the direction in
    which it is the first position limit to reach a bound; None when it is
    first in neither."""
    best = None
    for sign in (1.0, -1.0):
        def reach(j):
            rate = sign * rates[j]
            if abs(rate) < NEGLIGIBLE:
                return np.inf
            bound = ir.limits[j].upper if rate > 0 else ir.limits[j].lower
            return (bound - x_L[j]) / rate
        own = reach(limit.index)
        # a limit reached at the same time (a symmetric arm) does not come first
        others = [reach(j.index) for j in ir.limits
                  if j.kind != "motor_velocity" and j.index != limit.index]
        first = min(others, default=np.inf) >= own * (1 - 1e-9)
        if np.isfinite(own) and first and (best is None or own < best[0]):
            best = (own, sign * rates[limit.index] * own)
    return None if best is None else best[1]


def plan_drives(derived: DerivedSystem, table: list[FallbackEntry], kin: dict) -> list[Drive]:
    """The drive of every limit in every role; ``kin``: the kinematics at the
    nominal configuration."""
    ir = derived.ir
    T_F = kin["T_F"].reshape(len(ir.functions), ir.M)
    T_L = kin["T_L"].reshape(len(ir.limits), ir.M)
    x_L = kin["x_L"].ravel()
    displaced = {(e.role, e.exceptions[0]): e.displaced[0] for e in table
                 if len(e.exceptions) == 1 and e.rank_ok}
    drives = []
    for role in ir.roles:
        A = T_F[list(role.functions), :]
        for limit in ir.limits:
            moves, aim = _displaced_driver(ir, role, limit, A, T_L, x_L, displaced), AIM_DISPLACED
            if not moves and limit.kind != "motor_velocity":
                moves, aim = _joint_space_move(ir, role, limit, T_F, T_L, x_L), AIM_JOINT
            if moves:
                drives.append(Drive(role.index, limit.index, moves, aim))
    return drives


def unit_overshoot(K_p: float, K_v: float) -> float:
    """How far past its bound a limit's hold controller lets its variable
    run, per unit of the speed it arrives at: the peak of x(t) for
    ẍ + K_v·ẋ + K_p·x = 0, x(0) = 0, ẋ(0) = 1 (eq. 13's PD law on the
    limited variable, the DOB making the plant a double integrator)."""
    omega = math.sqrt(K_p)
    zeta = K_v / (2 * omega)
    if abs(zeta - 1) < 1e-9:
        return 1 / (math.e * omega)
    if zeta < 1:
        omega_d = omega * math.sqrt(1 - zeta * zeta)
        peak = math.atan2(omega_d, zeta * omega) / omega_d
        return math.exp(-zeta * omega * peak) * math.sin(omega_d * peak) / omega_d
    spread = omega * math.sqrt(zeta * zeta - 1)
    slow, fast = -zeta * omega + spread, -zeta * omega - spread
    peak = math.log(fast / slow) / (slow - fast)
    return (math.exp(slow * peak) - math.exp(fast * peak)) / (slow - fast)


def approach_speeds(derived: DerivedSystem, kin: dict) -> tuple[float, ...]:
    """Per limit, the speed a drive may bring its variable to its bound at
    (0: any), so that the drive tests the limit rather than the motor: the
    least of

    * the speed its hold controller stops from within a share s
      (``TOLERANCE_SHARE``) of its tolerance τ, s·τ / :func:`unit_overshoot`;
    * the speed the motors stop from within s·τ at a constant deceleration
      a = ``CURRENT_SHARE``·Σ_j |(t_L·∂q̈/∂i)_j|·I_max,j, √(2·a·s·τ), with
      ∂q̈/∂i the plant's response to current at its initial state.

    A limit arriving faster overshoots by what the motors' current limits
    allow, whatever its gains (the Panda's joint 7 from 3.2 rad/s on a 2.4 A
    motor: 0.23 rad). Velocity limits, and limits of zero tolerance, are not
    slowed."""
    ir = derived.ir
    T_L = kin["T_L"].reshape(len(ir.limits), ir.M)
    sim = ir.simulation
    dynamics = plant_dynamics(ir, coulomb=False)
    P, dP = ca.DM(list(sim.initial_plant)), ca.DM.zeros(sim.plant_size)
    current = ca.SX.sym("current", ir.M)
    ddq = dynamics(P, dP, current, 0)[0][:ir.M]
    response = np.array(ca.evalf(ca.jacobian(ddq, current)), dtype=float)   # ∂q̈/∂i, exact: linear in i
    I_max = np.array([m.current_limit for m in ir.motors], dtype=float)
    speeds = []
    for limit in ir.limits:
        if limit.kind == "motor_velocity" or not limit.tolerance > 0:
            speeds.append(0.0)
            continue
        stop = TOLERANCE_SHARE * limit.tolerance
        controller = stop / unit_overshoot(limit.K_p, limit.K_v)
        deceleration = CURRENT_SHARE * float(np.abs(T_L[limit.index] @ response) @ I_max)
        motors = math.sqrt(2 * deceleration * stop) if np.isfinite(deceleration) else math.inf
        speeds.append(min(controller, motors))
    return tuple(speeds)


def _displaced_driver(ir, role, limit, A, T_L, x_L, displaced):
    """The displaced function pushes alone (Fig. 1(c)). Every other
    position-like function of the role is listed after it with no move: the
    harness may aim the drive at its start as a joint-space move instead."""
    name = displaced.get((role.name, limit.name))
    if name is None:
        return None
    f = next(f for f in role.functions if ir.functions[f].name == name)
    function = ir.functions[f]
    velocity = limit.kind == "motor_velocity"
    output = KINDS[function.kind].output
    if output == "force" or velocity != (output == "velocity"):
        return None
    slot = list(role.functions).index(f)
    rates = T_L @ np.linalg.solve(A, np.eye(ir.M)[slot])
    g = float(rates[limit.index])
    if abs(g) < NEGLIGIBLE:
        return None
    distance = limit.upper if velocity else _first_bound(ir, limit, rates, x_L)
    if distance is None:
        return None
    others = () if velocity else tuple((h, ir.functions[h].latched, 0.0) for h in _movable(ir, role) if h != f)
    return ((f, function.latched, 1.5 * distance / g),) + others


def _movable(ir, role) -> list[int]:
    """The role's functions whose references a drive may move: not the
    force functions (they hold their force), not the velocity ones."""
    return [f for f in role.functions if KINDS[ir.functions[f].kind].output == "position"]


def _joint_space_move(ir, role, limit, T_F, T_L, x_L):
    """The limited variable moves alone, dq_r = t_L⁺·Δ with Δ 1.5 times the
    distance to its nearer bound, mapped to every function's reference,
    Δx_f = t_f·dq_r; None where a force function would have to move. Every
    movable function is listed, even one that need not move at the nominal
    pose: it may have to at the drive's start.

    (The harness, aiming a drive again at its start, moves the variable with
    the force functions held instead, the least-norm dq_r with t_L·dq_r = Δ
    and t_f·dq_r = 0: ``aim_joint``. Planned that way here, drives that no
    force function allowed before would join the harness; grasp18's forearm
    drives in the grasp roles, tried so, lose the grasp.)"""
    distance = 1.5 * _bound_distance(limit, float(x_L[limit.index]))
    row = T_L[limit.index]
    dx = T_F @ (row * distance / float(row @ row))
    forces = [f for f in role.functions if KINDS[ir.functions[f].kind].force_controlled]
    movable = _movable(ir, role)
    if any(abs(dx[f]) >= NEGLIGIBLE for f in forces) or all(abs(dx[f]) < NEGLIGIBLE for f in movable):
        return None
    return tuple((f, ir.functions[f].latched, float(dx[f]) if abs(dx[f]) >= NEGLIGIBLE else 0.0)
                 for f in movable)


#: how far from the nominal pose (rad, in each coordinate a position limit
#: targets) the singular drive looks for the singular set; segments searched
#: and points on each
SINGULAR_REACH = 1.0
SINGULAR_SEGMENTS = 16
SEGMENT_POINTS = 40


def plan_singular_drive(derived: DerivedSystem, kin: dict) -> Drive | None:
    """A drive into the singular set of fTr, for a run with the limits off
    (issue 4): in the first role with no force function, every position
    function's reference moves to its value at the configuration where σ_min
    of the role's fTr is smallest, found on segments from the nominal pose to
    random configurations within ``SINGULAR_REACH`` of it. None where fTr is
    constant (it has no singular set to drive into) or every role holds a
    force function."""
    ir = derived.ir
    if derived.aTr_exact is not None:
        return None
    role = next((r for r in ir.roles if not any(KINDS[ir.functions[f].kind].force_controlled for f in r.functions)),
                None)
    targets = sorted({l.target_index for l in ir.limits if l.kind == "virtual_position"})
    if role is None or not targets:
        return None
    vTr_inv = np.linalg.inv(np.array(ir.vTr.tolist(), dtype=float))
    nominal = np.array(ir.nominal_q_v, dtype=float)
    rng = np.random.default_rng(0)

    def sigma_at(q_v):
        T_F = evaluate_kinematics(derived, vTr_inv @ q_v)["T_F"].reshape(len(ir.functions), ir.M)
        return float(np.linalg.svd(T_F[list(role.functions), :], compute_uv=False)[-1])

    best = (np.inf, nominal)
    for _ in range(SINGULAR_SEGMENTS):
        far = nominal.copy()
        far[targets] += rng.uniform(-SINGULAR_REACH, SINGULAR_REACH, len(targets))
        for t in np.linspace(0, 1, SEGMENT_POINTS)[1:]:
            q_v = nominal + t * (far - nominal)
            best = min(best, (sigma_at(q_v), q_v), key=lambda b: b[0])
    x_start = kin["x_F"].ravel()
    x_end = evaluate_kinematics(derived, vTr_inv @ best[1])["x_F"].ravel()
    moves = tuple((f, ir.functions[f].latched, float(x_end[f] - x_start[f])) for f in role.functions
                  if KINDS[ir.functions[f].kind].output != "velocity" and abs(x_end[f] - x_start[f]) >= NEGLIGIBLE)
    return Drive(role.index, -1, moves) if moves else None
