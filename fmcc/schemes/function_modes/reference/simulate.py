"""Closed-loop simulation: the reference controller against the spec's plant
(:mod:`fmcc.schemes.function_modes.derive.plant`, the same CasADi function the C harness calls).
The current loop is ideal; the controller measures the real motor angles.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from fmcc.progress import progress_bar

from fmcc.schemes.function_modes.derive import DerivedSystem
from fmcc.schemes.function_modes.constants import theta_size
from fmcc.schemes.function_modes.contacts import contact_names
from fmcc.schemes.function_modes.fallback.linalg import lu_solve
from fmcc.schemes.function_modes.reference.link import Link
from fmcc.schemes.function_modes.reference.step import ReferenceController
from fmcc.trajectory import Trajectory


class Plant:
    """The simulated robots of a spec's ``simulation.plant`` (``plant_step``)."""

    def __init__(self, derived: DerivedSystem):
        self.plant_step = derived.plant_step
        self.plant_truth = derived.plant_truth
        self.theta = np.ones(theta_size(derived.ir.M))   # the simulation section's plant

    def advance(self, P, dP, current, t):
        """Integrate one control sample with the current held (ZOH)."""
        P_next, dP_next = self.plant_step(P, dP, current, t, self.theta, 1.0)
        return np.array(P_next).ravel(), np.array(dP_next).ravel()

    def truth(self, controller: ReferenceController, P, dP, t):
        """The plant's truth (derive/plant.py, plant_truth): each function's
        true force, the environment's true torque mapped as the controller
        maps its estimate (f_a from aTrᵀ f_a = τ_env, f_F = fTa f_a; no force
        where aTr is singular, as FORCE_SINGULAR), and each contact's force
        and whether it touches; and τ_env itself, the environment's torque
        on each motor."""
        tau_env, force, touching = (np.array(v, dtype=float).ravel()
                                    for v in self.plant_truth(P, dP, t, self.theta))
        M = controller.ir.M
        aTr = controller.kinematics(P[:M])[4]
        f_a = lu_solve(aTr.T, tau_env, controller.ir.pivot_tolerance)
        f_true = controller.fTa @ (np.zeros(M) if f_a is None else f_a)
        return f_true, force, touching, tau_env


def simulate(derived: DerivedSystem, tuning, overrides: dict | None = None,
             progress: bool = False, controller: ReferenceController | None = None) -> Trajectory:
    """Run the spec's scenario with the reference controller in the loop,
    with the functions' gains ``tuning`` (tune.py; ``progress``: a bar on a
    terminal's stderr, :mod:`fmcc.progress`), or with ``controller``, a
    baseline built on it (reference/baselines.py)."""
    ir, sim = derived.ir, derived.ir.simulation
    if sim is None:
        raise ValueError("the spec has no simulation section")
    controller = ReferenceController(ir, tuning) if controller is None else controller
    plant = Plant(derived)
    steps = int(round(sim.duration / ir.sample_time))
    M, F, L = ir.M, len(ir.functions), len(ir.limits)
    N = max(len(r.functions) for r in ir.roles)
    P, dP = np.array(sim.initial_plant), np.zeros(sim.plant_size)
    if ir.communication is None:
        state = controller.initial_state(sim.role_schedule[0][1])
        step, set_role = partial(controller.step, state), partial(controller.set_role, state)
    else:   # both sides of a delayed bilateral link (reference/link.py)
        link = Link(controller, ir.communication, sim.role_schedule[0][1], P[:M])
        state, step, set_role = link.state, link.step, link.set_role
    C = len(contact_names(ir))
    rec = {k: [] for k in ("t", "q", "I", "x", "f", "ref", "xl", "status", "role", "disp",
                           "dq", "f_true", "contact", "touching", "tau_env")}
    schedule = list(sim.role_schedule[1:])
    bar = progress_bar(steps, f"{ir.name} (NumPy reference)") if progress else None
    for k in range(steps):
        t = k * ir.sample_time
        if bar is not None and k % 500 == 0:
            bar.update(min(500, steps - k))
        if schedule and t >= schedule[0][0] - 1e-12:
            set_role(schedule.pop(0)[1])
        ref = np.array(derived.scenario(t)).ravel()
        q = P[:M]
        out = step(q, ref)
        disp = -np.ones(N, int)
        disp[:len(out.displaced_by)] = out.displaced_by
        f_true, contact, touching, tau_env = plant.truth(controller, P, dP, t)
        for key, value in (("t", t), ("q", P.copy()), ("I", out.current), ("x", out.x_F),
                           ("f", out.f_F), ("ref", ref), ("xl", out.x_L), ("status", out.status),
                           ("role", state.role), ("disp", disp), ("dq", dP.copy()), ("f_true", f_true),
                           ("contact", contact), ("touching", touching), ("tau_env", tau_env)):
            rec[key].append(value)
        P, dP = plant.advance(P, dP, out.current, t)
    if bar is not None:
        bar.close()
    arr = lambda key, width, kind=float: np.array(rec[key], dtype=kind).reshape(steps, width)
    # the groups of the harness's trajectory file (engines/c.py, GROUPS)
    return Trajectory("function_modes", {
        "t": arr("t", 1), "role": arr("role", 1, int), "status": arr("status", 1, int),
        "plant": arr("q", sim.plant_size), "current": arr("I", M), "x": arr("x", F), "f": arr("f", F),
        "ref": arr("ref", F), "limit": arr("xl", L), "slot": arr("disp", N, int),
        "plant_rate": arr("dq", sim.plant_size), "f_true": arr("f_true", F),
        "contact": arr("contact", C), "touching": arr("touching", C), "tau_env": arr("tau_env", M)})
