"""Figures measured on a closed-loop trajectory (``fmcc simulate``)."""

from __future__ import annotations

import numpy as np

from fmcc.reference.simulate import Trajectory
from fmcc.reference.steps import latched_only_switch, plan_steps


def measure(derived, trajectory: Trajectory) -> dict:
    """Limit excursions, fallbacks seen, tracking errors and per-role figures."""
    ir, sim = derived.ir, derived.ir.simulation
    tr = trajectory
    result: dict = {"spec": ir.name, "duration": sim.duration, "samples": int(len(tr.t)),
                    "bad_steps": int(np.sum((tr.status & 3) != 0))}
    limits = []
    for limit in ir.limits:
        values = tr.x_L[:, limit.index]
        if limit.kind == "motor_velocity":
            values = np.gradient(tr.q_r[:, limit.target_index], tr.t)
        beyond = np.maximum(values - limit.upper, limit.lower - values)
        active = np.any(tr.displaced_by == limit.index, axis=1)
        displaced = set()
        for k in np.flatnonzero(active):
            role = ir.roles[tr.role[k]]
            for slot in np.flatnonzero(tr.displaced_by[k] == limit.index):
                displaced.add(ir.functions[role.functions[slot]].name)
        limits.append({"name": limit.name, "engaged": bool(active.any()),
                       "active_time": float(active.sum() * ir.sample_time),
                       "max_excursion": float(max(0.0, beyond.max())),
                       "tolerance": limit.tolerance, "displaced": sorted(displaced)})
    result["limits"] = limits
    checks = []
    for check in sim.checks:
        window = (tr.t >= check.start) & (tr.t <= check.stop)
        f = check.function
        error = (-tr.f_F[window, f] - tr.ref[window, f]) if check.kind == "force" \
            else (tr.x_F[window, f] - tr.ref[window, f])
        worst = float(np.abs(error).max()) if error.size else 0.0
        checks.append({"kind": check.kind, "function": ir.functions[f].name,
                       "worst_error": worst, "tolerance": check.tolerance,
                       "passed": worst <= check.tolerance})
    result["checks"] = checks
    steps = []
    for plan in plan_steps(ir):
        window = (tr.t >= plan.window_start) & (tr.t < plan.stop)
        ptp = lambda f: float(np.ptp(tr.x_F[window, f])) if window.any() else 0.0
        ratio = None
        if plan.spring:
            ratio = max((ptp(f) for f in plan.rigid), default=0.0) / max(max(ptp(f) for f in plan.spring), 1e-300)
        errors = [float(np.mean(np.abs(-tr.f_F[window, f] - tr.ref[window, f]))) for f in plan.grasping]
        steps.append({"name": plan.name, "start": plan.start, "stop": plan.stop,
                      "interference_ratio": ratio,
                      "rigid_motion": {ir.functions[f].name: ptp(f) for f in plan.rigid},
                      "spring_motion": {ir.functions[f].name: ptp(f) for f in plan.spring},
                      "grasp_force_error": max(errors) if errors else None})
    result["steps"] = steps
    # bumpless switching: the largest jump of any current reference at each
    # role switch, beside the largest jump between samples outside switches
    jumps = np.max(np.abs(np.diff(tr.current, axis=0)), axis=1) if len(tr.t) > 1 else np.zeros(0)
    switch = np.flatnonzero(np.diff(tr.role) != 0)
    others = np.delete(jumps, switch)
    result["largest_other_current_jump"] = float(others.max()) if others.size else 0.0
    result["switches"] = [{"to": ir.roles[tr.role[k + 1]].name, "t": float(tr.t[k + 1]),
                           "current_jump": float(jumps[k]),
                           "latched_only": latched_only_switch(ir, int(tr.role[k]), int(tr.role[k + 1]))}
                          for k in switch]
    return result


def plot(derived, trajectory: Trajectory, path: str) -> None:
    """Mode positions and forces over time, one panel each (like Figs. 11, 12)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ir, tr = derived.ir, trajectory
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for f in ir.functions:
        top.plot(tr.t, tr.x_F[:, f.index], label=f.name)
        bottom.plot(tr.t, -tr.f_F[:, f.index], label=f"{f.name} (applied)")
    for limit in ir.limits:
        if limit.kind != "motor_velocity":
            top.plot(tr.t, tr.x_L[:, limit.index], "--", label=f"{limit.target} ({limit.name})")
            top.axhline(limit.upper, color="grey", lw=0.5)
    active = np.any(tr.displaced_by >= 0, axis=1)
    if active.any():
        top.fill_between(tr.t, 0, 1, where=active, transform=top.get_xaxis_transform(),
                         color="red", alpha=0.1, label="limit active")
    top.set_ylabel("mode position")
    bottom.set_ylabel("mode force applied (N)")
    bottom.set_xlabel("t (s)")
    top.legend(fontsize=8)
    bottom.legend(fontsize=8)
    top.set_title(f"{ir.name}: closed loop (NumPy reference)")
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)
