"""The harness's data: the typed contexts of ``harness_config.h`` (sizes and
the controller's names) and ``harness.c`` (tables and the CasADi plant's
calls), for the fixed harness runtime ``fmcc/runtime/fmcc_modes_harness.c``.

Every decision is made here; the templates only join lists. A table whose
count may be 0 gets one filler entry (C has no empty arrays: the runtime's
FMCC_ALLOC), which the runtime never reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fmcc.codegen.casadi_c import CasadiCall, emitted_call
from fmcc.codegen.cfloat import c_number, c_stated
from fmcc.codegen.render import c_string, prefix_of
from fmcc.schemes.function_modes.constants import (CHECK_KINDS, DELAY_MAX, DRIVE_DURATION, DRIVE_LONGEST_RAMP,
                                                   DRIVE_MAX_RAMP, DRIVE_RAMP, RELEASE_SHARE,
                                                   RELEASE_TIME_CONSTANTS, SEGMENT_KINDS)
from fmcc.schemes.function_modes.contacts import contact_names, relied_contacts
from fmcc.schemes.function_modes.constants import theta_size
from fmcc.schemes.function_modes.emit.controller import ControllerSizes
from fmcc.schemes.function_modes.kinds import KINDS

Values = tuple[str, ...]


@dataclass(frozen=True)
class HarnessConfig(ControllerSizes):
    """``harness_config.h``: what the runtime needs at compile time: the
    controller's sizes and these."""
    plant_size: int
    body_forces: int
    steps: int
    sample_time: str
    switches: int
    segments: int
    checks: int
    expected: int
    releases: int
    release_share: str
    drives: int
    moves: int
    drive_ramp: str
    drive_max_ramp: str
    drive_longest_ramp: str
    drive_steps: int
    singular_drive: int
    singular_role: int
    singular_moves: int
    theta_size: int
    delay_max: int
    contacts: int
    pivot_tolerance: str
    #: a delayed bilateral link's delay each way, in samples (0: none)
    link_samples: int
    link_jitter: int


@dataclass(frozen=True)
class HarnessData:
    """``harness.c``: the spec's tables (C literals, in the order of
    fmcc_modes_harness.h) and its CasADi functions."""
    name: str
    P: str
    initial_plant: Values
    columns: Values
    switch_time: Values
    switch_role: Values
    switch_latched_only: Values
    role_function: tuple[Values, ...]
    limit_lower: Values
    limit_upper: Values
    limit_tolerance: Values
    limit_engaged: Values
    expected_role: Values
    expected_mask: Values
    expected_slot: tuple[Values, ...]
    top_must_stay: int
    segment_from: Values
    segment_to: Values
    segment_max_ratio: Values
    segment_name: Values
    segment_role_of: tuple[Values, ...]
    check_kind: Values
    check_function: Values
    check_start: Values
    check_stop: Values
    check_tolerance: Values
    check_name: Values
    check_relies: tuple[Values, ...]
    contact_name: Values
    function_fTa: tuple[Values, ...]
    release_function: Values
    release_within: Values
    release_lag: Values
    release_decay: Values
    release_name: Values
    drive_start: Values
    drive_role: Values
    drive_limit: Values
    drive_first: Values
    drive_aim: Values
    move_function: Values
    move_latched: Values
    move_delta: Values
    limit_approach_speed: Values
    limit_is_velocity: Values
    function_is_force: Values
    link_side: Values
    singular_function: Values
    singular_latched: Values
    singular_delta: Values
    plant: CasadiCall
    forces: CasadiCall
    scenario: CasadiCall
    kinematics: CasadiCall
    truth: CasadiCall


def _table(values, filler: str = "0") -> Values:
    """A C table's entries: ``values`` as text, or one filler for none."""
    return tuple(str(v) for v in values) or (filler,)


def _rows(rows, width: int) -> tuple[Values, ...]:
    """A 2-D table's rows, or one row of zeros for none."""
    return tuple(_table(row) for row in rows) or (("0",) * width,)


def expected_fallbacks(ir, table) -> list[tuple[int, int, list[int]]]:
    """The compile-time table as (role, limit mask, slot per limit) rows; a
    set of limits whose answer changes across the workspace has one row per
    answer. A velocity limit engaged with the position limit on its joint
    shares that one's slot, which the run time marks as the position
    limit's: its own slot is -1."""
    role_index = {r.name: r.index for r in ir.roles}
    limit_index = {l.name: l.index for l in ir.limits}
    rows = []
    for entry in table:
        if not entry.rank_ok:
            continue
        role = ir.roles[role_index[entry.role]]
        names = [ir.functions[f].name for f in role.functions]
        engaged = {limit_index[limit] for limit in entry.exceptions}
        answers = [entry.displaced] + [answer for answer, _ in entry.alternatives if answer]
        for displaced in answers:
            slots = [-1] * max(1, len(ir.limits))
            mask = 0
            for limit, function in zip(entry.exceptions, displaced):
                i = limit_index[limit]
                mask |= 1 << i
                if ir.limits[i].held_by not in engaged:
                    slots[i] = names.index(function)
            rows.append((role.index, mask, slots))
    return rows


def _slowest_pole(K_p: float, K_v: float) -> float:
    """The decay rate (1/s) of the slowest pole of a PD mode's loop
    s² + K_v s + K_p (a double integrator once the DOB has done its work)."""
    discriminant = K_v * K_v - 4 * K_p
    return (K_v - math.sqrt(discriminant)) / 2 if discriminant >= 0 else K_v / 2


def _release_checks(ir, tuning) -> list[dict]:
    """The harness's release check, one per position function a limit can
    displace: its time (RELEASE_TIME_CONSTANTS time constants of its slowest
    pole), the lag K_v/K_p of its law u = K_p (x_ref − x) − K_v ẋ per unit of
    reference speed, and the per-sample decay of that allowance after the
    reference stops (its error decays so, at the slowest pole)."""
    if not ir.limits:
        return []
    checks = []
    for f in ir.functions:
        if not KINDS[f.kind].release_checked:
            continue
        gains = tuning.of(f.index)
        slowest = _slowest_pole(gains["K_p"], gains["K_v"])
        checks.append({"function": f.index, "name": c_string(f.name),
                       "within": c_number(RELEASE_TIME_CONSTANTS / slowest),
                       "lag": c_number(gains["K_v"] / gains["K_p"]),
                       # libm's exp: stated, so that the golden is the same on any machine
                       "decay": c_stated(math.exp(-slowest * ir.sample_time))})
    return checks


def _segment_roles(step, F: int) -> list[int]:
    """What each function is to a step's figures (SEGMENT_KINDS; 0 none)."""
    roles_of = [0] * F
    for code, functions in ((SEGMENT_KINDS["spring"], step.spring), (SEGMENT_KINDS["rigid"], step.rigid),
                            (SEGMENT_KINDS["grasping"], step.grasping)):
        for f in functions:
            roles_of[f] = code
    return roles_of


def _columns(ir, plant_size: int) -> Values:
    """The trajectory's column names (docs/trajectory-format.md): the
    controller's, then the plant's truth (issue 28)."""
    contacts = contact_names(ir)
    names = (["t", "role", "status"] + [f"plant:{i}" for i in range(plant_size)] + [f"current:{n}" for n in ir.r_names]
             + [f"{group}:{f.name}" for group in ("x", "f", "ref") for f in ir.functions]
             + [f"limit:{l.name}" for l in ir.limits] + [f"slot:{i}" for i in range(ir.M)]
             + [f"plant_rate:{i}" for i in range(plant_size)] + [f"f_true:{f.name}" for f in ir.functions]
             + [f"contact:{n}" for n in contacts] + [f"touching:{n}" for n in contacts]
             + [f"tau_env:{n}" for n in ir.r_names])
    return tuple(f'"{name}"' for name in names)


def _moves(drives) -> tuple[list[int], list[tuple[int, bool, float]]]:
    """Drive d's moves are moves[first[d] : first[d + 1]]."""
    first, moves = [0], []
    for drive in drives:
        moves.extend(drive.moves)
        first.append(len(moves))
    return first, moves


def harness_contexts(derived, tuning, table, plan) -> tuple[HarnessConfig, HarnessData]:
    """The harness's two contexts: ``tuning`` the functions' gains (tune.py),
    ``table`` the fallback table, ``plan`` the harness plan
    (pipeline.plan_harness). The NumPy-computed numbers (drive
    moves and speeds, the release decay) are embedded at a stated precision."""
    ir = derived.ir
    sim = ir.simulation
    P = prefix_of(ir.name)
    F, L = len(ir.functions), len(ir.limits)
    expected = expected_fallbacks(ir, table)
    displaces_top = any(slot == 0 for _, _, slots in expected for slot in slots)
    releases = _release_checks(ir, tuning)
    first, moves = _moves(plan.drives)
    singular = plan.singular
    singular_moves = singular.moves if singular is not None else ()
    contacts = contact_names(ir)
    config = HarnessConfig(
        name=ir.name, P=P, PU=P.upper(), M=ir.M, F=F, L=L, L_alloc=max(1, L), N=ir.M, R=len(ir.roles),
        linked=int(ir.communication is not None), plant_size=sim.plant_size, body_forces=max(3 * len(sim.bodies), 1),
        steps=int(round(sim.duration / ir.sample_time)), sample_time=c_number(ir.sample_time),
        switches=len(sim.role_schedule), segments=len(plan.steps), checks=len(sim.checks),
        expected=len(expected), releases=len(releases), release_share=c_number(RELEASE_SHARE),
        drives=len(plan.drives), moves=len(moves), drive_ramp=c_number(DRIVE_RAMP),
        drive_max_ramp=c_number(DRIVE_MAX_RAMP), drive_longest_ramp=c_number(DRIVE_LONGEST_RAMP),
        drive_steps=int(round(DRIVE_DURATION / ir.sample_time)),
        singular_drive=int(singular is not None), singular_role=singular.role if singular is not None else 0,
        singular_moves=len(singular_moves), theta_size=theta_size(ir.M), delay_max=DELAY_MAX,
        contacts=len(contacts), pivot_tolerance=c_number(ir.pivot_tolerance),
        link_samples=0 if ir.communication is None else ir.communication.samples,
        link_jitter=0 if ir.communication is None else ir.communication.jitter)
    data = HarnessData(
        name=ir.name, P=P,
        initial_plant=_table(c_number(v) for v in sim.initial_plant),
        columns=_columns(ir, sim.plant_size),
        switch_time=_table(c_number(t) for t, _ in sim.role_schedule),
        switch_role=_table(r for _, r in sim.role_schedule),
        switch_latched_only=_table(int(latched) for latched in plan.switch_latched_only),
        role_function=_rows([r.functions for r in ir.roles], ir.M),
        limit_lower=_table(c_number(l.lower) for l in ir.limits),
        limit_upper=_table(c_number(l.upper) for l in ir.limits),
        limit_tolerance=_table(c_number(l.tolerance) for l in ir.limits),
        limit_engaged=_table(int(l.index in sim.engaged_limits) for l in ir.limits),
        expected_role=_table(role for role, _, _ in expected),
        expected_mask=_table(mask for _, mask, _ in expected),
        expected_slot=_rows([slots for _, _, slots in expected], max(1, L)),
        top_must_stay=int(bool(ir.limits) and not displaces_top),
        segment_from=_table(c_number(s.window_start) for s in plan.steps),
        segment_to=_table(c_number(s.stop) for s in plan.steps),
        segment_max_ratio=_table(c_number(s.max_ratio if s.max_ratio is not None else -1.0)
                                 for s in plan.steps),
        segment_name=_table((c_string(s.name) for s in plan.steps), '""'),
        segment_role_of=_rows([_segment_roles(s, F) for s in plan.steps], F),
        check_kind=_table(CHECK_KINDS.index(c.kind) for c in sim.checks),
        check_function=_table(c.function for c in sim.checks),
        check_start=_table(c_number(c.start) for c in sim.checks),
        check_stop=_table(c_number(c.stop) for c in sim.checks),
        check_tolerance=_table(c_number(c.tolerance) for c in sim.checks),
        check_name=_table((c_string(f"{c.kind} of {ir.functions[c.function].name} tracks its reference")
                           for c in sim.checks), '""'),
        # per force check, 1 for each contact it relies on (lost: it fails)
        check_relies=_rows([[int(c.kind == "force" and i in relied_contacts(ir, c.function))
                             for i in range(len(contacts))] for c in sim.checks], max(1, len(contacts))),
        contact_name=_table((c_string(n) for n in contacts), '""'),
        function_fTa=_rows([[c_number(v) for v in row] for row in derived.fTa], ir.M),
        release_function=_table(r["function"] for r in releases),
        release_within=_table(r["within"] for r in releases),
        release_lag=_table(r["lag"] for r in releases),
        release_decay=_table(r["decay"] for r in releases),
        release_name=_table((r["name"] for r in releases), '""'),
        drive_start=_table(c_number(t) for t in plan.drive_starts),
        drive_role=_table(d.role for d in plan.drives),
        drive_limit=_table(d.limit for d in plan.drives),
        drive_first=_table(first),
        drive_aim=_table(d.aim for d in plan.drives),
        move_function=_table(f for f, _, _ in moves),
        move_latched=_table(int(latched) for _, latched, _ in moves),
        move_delta=_table(c_stated(delta) for _, _, delta in moves),
        limit_approach_speed=_table(c_stated(v) for v in plan.approach_speeds),
        limit_is_velocity=_table(int(l.kind == "motor_velocity") for l in ir.limits),
        function_is_force=_table(int(KINDS[f.kind].force_controlled) for f in ir.functions),
        link_side=_table(ir.communication.sites if ir.communication is not None else [0] * ir.M),
        singular_function=_table(f for f, _, _ in singular_moves),
        singular_latched=_table(int(latched) for _, latched, _ in singular_moves),
        singular_delta=_table(c_stated(delta) for _, _, delta in singular_moves),
        plant=emitted_call(derived.plant_step, P + "_"),
        forces=emitted_call(derived.plant_forces, P + "_"),
        scenario=emitted_call(derived.scenario, P + "_"),
        kinematics=emitted_call(derived.kinematics, P + "_"),
        truth=emitted_call(derived.plant_truth, P + "_"))
    return config, data
