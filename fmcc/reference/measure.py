"""Figures measured on a closed-loop trajectory (``fmcc simulate``)."""

from __future__ import annotations

import numpy as np

from fmcc.reference.simulate import Trajectory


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
    bounds = [t for t, _ in sim.role_schedule] + [sim.duration]
    for (start, role_index), stop in zip(sim.role_schedule, bounds[1:]):
        role = ir.roles[role_index]
        window = (tr.t >= start) & (tr.t < stop)
        grasps = [f for f in role.functions if ir.functions[f].kind == "grasping"]
        errors = [float(np.mean(np.abs(-tr.f_F[window, f] - tr.ref[window, f]))) for f in grasps]
        steps.append({"name": role.name, "start": start, "stop": stop,
                      "grasp_force_error": max(errors) if errors else None,
                      "interference_ratio": None})
    result["steps"] = steps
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
