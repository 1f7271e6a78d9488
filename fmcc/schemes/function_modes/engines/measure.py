"""Figures measured on a closed-loop trajectory (``fmcc simulate``), of
either engine: a :class:`fmcc.trajectory.Trajectory` with the function-mode
groups (engines/c.py, GROUPS; docs/trajectory-format.md), read here by name."""

from __future__ import annotations

import numpy as np

from fmcc.schemes.function_modes.constants import OPERATIONALITY_HZ, STATUS_BITS, TRACKING_HZ
from fmcc.schemes.function_modes.contacts import contact_names, relied_contacts
from fmcc.schemes.function_modes.kinds import KINDS
from fmcc.schemes.function_modes.plan.steps import latched_only_switch, plan_steps
from fmcc.trajectory import Trajectory


def displaced_functions(ir, role_of: np.ndarray, displaced_by: np.ndarray, limit: int) -> set[str]:
    """The functions limit ``limit`` displaced anywhere in a run: the
    function in each role slot it held, in the role of that sample
    (``displaced_by``: samples × role slots, a limit's index or -1)."""
    displaced = set()
    for k in np.flatnonzero(np.any(displaced_by == limit, axis=1)):
        role = ir.roles[role_of[k]]
        for slot in np.flatnonzero(displaced_by[k] == limit):
            displaced.add(ir.functions[role.functions[slot]].name)
    return displaced


def measure(ir, trajectory: Trajectory) -> dict:
    """Limit excursions, fallbacks seen, tracking errors and per-role figures
    of a trajectory of the spec ``ir`` (from either engine)."""
    sim = ir.simulation
    t, role_of, status = trajectory.t, trajectory.column("role"), trajectory.column("status")
    x_F, f_F, ref = trajectory.group("x"), trajectory.group("f"), trajectory.group("ref")
    displaced_by = trajectory.group("slot")
    result: dict = {"spec": ir.name, "duration": sim.duration, "samples": int(len(t)),
                    "bad_steps": bad_steps(trajectory)}
    limits = []
    for limit in ir.limits:
        values = trajectory.group("limit")[:, limit.index]
        if limit.kind == "motor_velocity":
            values = np.gradient(motor_angles(ir, trajectory)[:, limit.target_index], t)
        beyond = np.maximum(values - limit.upper, limit.lower - values)
        active = np.any(displaced_by == limit.index, axis=1)
        displaced = displaced_functions(ir, role_of, displaced_by, limit.index)
        # where the worst excursion was: its time, role and the function the
        # limit displaced there (None: none; the harness's "limit NAME held")
        worst = int(np.argmax(beyond))
        worst_role = ir.roles[role_of[worst]]
        worst_slots = np.flatnonzero(displaced_by[worst] == limit.index)
        # np.max, not max(0, …): a NaN excursion (a run that blew up) stays NaN,
        # and fails the limit
        excursion = float(np.max(np.maximum(beyond, 0.0), initial=0.0))
        limits.append({"name": limit.name, "engaged": bool(active.any()),
                       "active_time": float(active.sum() * ir.sample_time),
                       "max_excursion": excursion,
                       "tolerance": limit.tolerance, "displaced": sorted(displaced),
                       "passed": excursion <= limit.tolerance,
                       "worst_t": float(t[worst]), "worst_role": worst_role.name,
                       "worst_displacing": ir.functions[worst_role.functions[worst_slots[0]]].name
                       if worst_slots.size else None})
    result["limits"] = limits
    result["checks"] = [_check(ir, trajectory, check) for check in sim.checks]
    if ir.bilateral:
        result["bilateral"] = bilateral_figures(ir, trajectory)
    steps = []
    for plan in plan_steps(ir):
        window = (t >= plan.window_start) & (t < plan.stop)
        ptp = lambda f: float(np.ptp(x_F[window, f])) if window.any() else 0.0
        ratio = None
        if plan.spring and window.any():
            ratio = max((ptp(f) for f in plan.rigid), default=0.0) / max(max(ptp(f) for f in plan.spring), 1e-300)
        # a step the run ends before (a shortened --set simulation.duration) measures nothing
        errors = [float(np.mean(np.abs(-f_F[window, f] - ref[window, f]))) for f in plan.grasping
                  if window.any()]
        steps.append({"name": plan.name, "start": plan.start, "stop": plan.stop,
                      "interference_ratio": ratio,
                      "rigid_motion": {ir.functions[f].name: ptp(f) for f in plan.rigid},
                      "spring_motion": {ir.functions[f].name: ptp(f) for f in plan.spring},
                      "grasp_force_error": max(errors) if errors else None})
    result["steps"] = steps
    # bumpless switching: the largest jump of any current reference at each
    # role switch, beside the largest jump between samples outside switches
    current = trajectory.group("current")
    jumps = np.max(np.abs(np.diff(current, axis=0)), axis=1) if len(t) > 1 else np.zeros(0)
    switch = np.flatnonzero(np.diff(role_of) != 0)
    others = np.delete(jumps, switch)
    result["largest_other_current_jump"] = float(others.max()) if others.size else 0.0
    result["switches"] = [{"to": ir.roles[role_of[k + 1]].name, "t": float(t[k + 1]),
                           "current_jump": float(jumps[k]),
                           "latched_only": latched_only_switch(ir, int(role_of[k]), int(role_of[k + 1]))}
                          for k in switch]
    return result


#: the status bits that make a step bad, as the generated harness counts
#: them ("outputs finite and solvable", fmcc_modes_harness.c)
BAD_STATUS = STATUS_BITS["NONFINITE_INPUT"] | STATUS_BITS["SINGULAR"]


def bad_steps(trajectory: Trajectory) -> int:
    """The steps whose outputs are not finite or that the controller could
    not solve (a non-finite input, a singular fTr): the harness's count."""
    outputs = np.hstack([trajectory.group(name) for name in ("current", "x", "f")])
    bad = (trajectory.column("status") & BAD_STATUS) != 0
    return int(np.sum(bad | ~np.all(np.isfinite(outputs), axis=1)))


def _worst(error: np.ndarray) -> float:
    # NaN where a sample is NaN (np.max propagates it), and NaN <= tolerance
    # is False: a check over a run that blew up fails
    return float(np.abs(error).max()) if error.size else 0.0


def _check(ir, trajectory: Trajectory, check) -> dict:
    """A tracking check, as the harness judges it (fmcc_modes_harness.c,
    report_force_check): a position check on the mode's position; a force
    check on the estimate the controller acts on (−f_F, group ``f``) and on
    the plant's true force (``f_true``), failing when either is past the
    tolerance or a contact it relies on is lost in its window
    (:func:`contact_lost`). ``worst_error`` is the larger of the two. The
    plant's truth is None on a plant that has none (an external plant
    that gives no truth: NaN columns; a file of a harness before issue 28:
    no columns). On MuJoCo it is MuJoCo's (mujoco/loop.py, ``truth``)."""
    t, ref = trajectory.t, trajectory.group("ref")
    window = (t >= check.start) & (t <= check.stop)
    f = check.function
    if check.kind != "force":
        worst = _worst(trajectory.group("x")[window, f] - ref[window, f])
        return {"kind": check.kind, "function": ir.functions[f].name, "worst_error": worst,
                "tolerance": check.tolerance, "passed": bool(worst <= check.tolerance)}
    estimate = _worst(-trajectory.group("f")[window, f] - ref[window, f])
    true_force = trajectory.group("f_true")
    truth = -true_force[window, f] - ref[window, f] if true_force.shape[1] else np.array([np.nan])
    plant = None if np.isnan(truth).any() else _worst(truth)
    lost = contact_lost(ir, trajectory, window, relied_contacts(ir, f)) if plant is not None else None
    worst = estimate if plant is None else max(estimate, plant)
    return {"kind": check.kind, "function": ir.functions[f].name, "worst_error": worst,
            "estimate_worst_error": estimate, "plant_worst_error": plant, "tolerance": check.tolerance,
            "contact_lost": lost, "passed": bool(worst <= check.tolerance and lost is None)}


#: the steady state of a bilateral run: the scenario's last fifth
STEADY_FRACTION = 0.2


def tone_amplitudes(t: np.ndarray, y: np.ndarray, frequencies, origin: float = 0.0) -> np.ndarray:
    """The complex amplitude (sine coefficient + j·cosine coefficient) at each
    frequency (Hz) in the columns of y, by least squares with a quadratic
    trend (what is left of a loop's settling): y ≈ Σ Im(A e^{j2πf(t − origin)})."""
    phase = 2 * np.pi * np.outer(t - origin, list(frequencies))
    s = (t - t.mean()) / (t[-1] - t[0])
    trend = np.stack([np.ones_like(s), s, s * s], axis=1)
    c, *_ = np.linalg.lstsq(np.hstack([trend, np.sin(phase), np.cos(phase)]), y, rcond=None)
    k, first = phase.shape[1], trend.shape[1]
    return c[first:first + k] + 1j * c[first + k:]


#: a figure's tone is there when its force amplitude is at least this
#: fraction of the window's largest force (else the figure is None)
TONE_PRESENT = 1e-3


def _pair_signals(pair, x: np.ndarray, true_force: np.ndarray):
    """(x_m, x_s, f_m, f_s): the two coordinates and the two true forces,
    from the pair's modes α·x_m − x_s and x_m + β·x_s (their rows are
    independent: the determinant is αβ + 1)."""
    a, b = pair.position_scale, pair.force_scale
    d = a * b + 1.0
    x_m = (b * x[:, pair.position] + x[:, pair.force]) / d
    f_p, f_f = true_force[:, pair.position], true_force[:, pair.force]
    return x_m, a * x_m - x[:, pair.position], (b * f_p + f_f) / d, (a * f_f - f_p) / d


def _tone(t, window, series, hz: float, scale: float = 0.0):
    """Each series' amplitude at hz over the window, or None where the
    first (the operator's force) carries no tone there: none above
    TONE_PRESENT of its own largest value, or of ``scale`` (the largest
    force of the run in the window: a pair the operator does not push,
    whose force is rounding, has no tone of its own)."""
    if not window.any():
        return None
    found = tone_amplitudes(t[window], np.stack([s[window] for s in series], axis=1), [hz])[0]
    if not abs(found[0]) > TONE_PRESENT * max(float(np.max(np.abs(series[0][window]))), scale):
        return None
    return found


def _frequency_figures(pair, t, x, true_force) -> dict:
    """The pair's force tracking error at 10 Hz, |F(f_m + β f_s)| / |F(f_m)|,
    and its operationality force at 1 Hz, |F(f_m)| / |F(x_m)| times the
    window's amplitude: the force the operator needs to move the master by
    that much in free motion. None without the window, the truth or the tone."""
    found = {"force_tracking_error_10hz": None, "operationality_force_1hz": None,
             "reproducibility_error_10hz": None, "impedance_felt_10hz": None,
             "impedance_environment_10hz": None}
    if not true_force.shape[1]:
        return found
    x_m, x_s, f_m, f_s = _pair_signals(pair, x, true_force)
    if pair.force_tracking is not None:
        start, stop = pair.force_tracking
        a, b = pair.position_scale, pair.force_scale
        window = (t >= start) & (t < stop)
        tone = _tone(t, window, [f_m, f_m + b * f_s, x_m, f_s, x_s], TRACKING_HZ,
                     float(np.max(np.abs(true_force[window]))))
        if tone is not None:
            found["force_tracking_error_10hz"] = float(abs(tone[1]) / abs(tone[0]))
            # reproducibility: the impedance the operator feels, f_m / x_m,
            # against the environment's, -f_s / x_s, which an ideal pair
            # (x_s = α x_m, f_m = -β f_s) makes α β times the latter; only
            # where both sides move and the slave is loaded at the tone
            if all(abs(tone[k]) > TONE_PRESENT * float(np.max(np.abs(s[window])))
                   for k, s in ((2, x_m), (3, f_s), (4, x_s))):
                felt, environment = tone[0] / tone[2], -tone[3] / tone[4]
                found["impedance_felt_10hz"] = float(abs(felt))
                found["impedance_environment_10hz"] = float(abs(environment))
                found["reproducibility_error_10hz"] = float(abs(felt / (a * b * environment) - 1))
    if pair.operationality is not None:
        start, stop, amplitude = pair.operationality
        window = (t >= start) & (t < stop)
        tone = _tone(t, window, [f_m, x_m], OPERATIONALITY_HZ, float(np.max(np.abs(true_force[window]))))
        if tone is not None and abs(tone[1]) > 0:
            found["operationality_force_1hz"] = float(abs(tone[0]) / abs(tone[1]) * amplitude)
    return found


def _largest(values):
    """The largest of the pairs' figures that have one (a pair the
    scenario's tone does not drive has none); None where none has."""
    present = [v for v in values if v is not None]
    return max(present) if present else None


def bilateral_figures(ir, trajectory: Trajectory) -> dict:
    """The field's figures of a bilateral run (docs/bilateral.md): at its
    steady state, the scenario's last :data:`STEADY_FRACTION`, per pair the
    largest position error |α·x_m − x_s| (the position function's mode) and
    force error |f_m + β·f_s| (the force function's mode's force, the
    plant's truth and the RFOBs' estimate); in the declaration's windows the
    force tracking at 10 Hz and the operationality at 1 Hz (the plant's
    truth); the communication delay; and the largest over the pairs. The
    truth is None on a plant that has none."""
    t = trajectory.t
    start = (1.0 - STEADY_FRACTION) * ir.simulation.duration
    window = t >= start
    x, f, true_force = trajectory.group("x"), trajectory.group("f"), trajectory.group("f_true")
    pairs = []
    for pair in ir.bilateral:
        truth = true_force[window, pair.force] if true_force.shape[1] else np.array([np.nan])
        pairs.append({"name": pair.name, "master": pair.master, "slave": pair.slave,
                      "position_error_steady": _worst(x[window, pair.position]),
                      "force_error_steady": None if np.isnan(truth).any() else _worst(truth),
                      "force_error_steady_estimate": _worst(f[window, pair.force]),
                      **_frequency_figures(pair, t, x, true_force)})
    return {"steady_from": float(start),
            "position_error_steady": max(p["position_error_steady"] for p in pairs),
            "force_error_steady": _largest([p["force_error_steady"] for p in pairs]),
            "force_error_steady_estimate": max(p["force_error_steady_estimate"] for p in pairs),
            "force_tracking_error_10hz": _largest([p["force_tracking_error_10hz"] for p in pairs]),
            "operationality_force_1hz": _largest([p["operationality_force_1hz"] for p in pairs]),
            "reproducibility_error_10hz": _largest([p["reproducibility_error_10hz"] for p in pairs]),
            # the round trip of the link between master and slave (docs/bilateral.md, "Delay")
            "delay_s": 0.0 if ir.communication is None else ir.communication.round_trip,
            # how much longer one message may take each way
            "delay_jitter_s": 0.0 if ir.communication is None else ir.communication.jitter * ir.sample_time,
            "pairs": pairs}


def contact_lost(ir, trajectory: Trajectory, window: np.ndarray, relied: tuple[int, ...]) -> dict | None:
    """The first loss of a contact a force check relies on
    (:func:`fmcc.schemes.function_modes.contacts.relied_contacts`): one that
    touched in the check's window and then did not. Its name, the time, and
    how long it stayed lost (samples to its next touch or the window's end,
    times the sample time); None when none was lost."""
    touching = trajectory.group("touching")[window] > 0.5
    times = trajectory.t[window]
    first = None
    for c in relied:
        touched = np.flatnonzero(touching[:, c])
        if not touched.size:
            continue
        gone = np.flatnonzero(~touching[touched[0]:, c])
        if not gone.size:
            continue
        start = touched[0] + gone[0]
        if first is None or start < first[1]:
            back = np.flatnonzero(touching[start:, c])
            first = (c, start, back[0] if back.size else len(times) - start)
    if first is None:
        return None
    c, start, samples = first
    return {"contact": contact_names(ir)[c], "t": float(times[start]),
            "duration": float(samples * ir.sample_time)}


def check_detail(check: dict) -> str:
    """The harness's detail of a check's PASS/FAIL line."""
    if check["kind"] != "force":
        return f"worst error {check['worst_error']:.4g}, tolerance {check['tolerance']:.4g}"
    plant = "- (an external plant)" if check["plant_worst_error"] is None else f"{check['plant_worst_error']:.4g}"
    lost = check["contact_lost"]
    return (f"worst error {check['worst_error']:.4g}, tolerance {check['tolerance']:.4g}; estimate worst error "
            f"{check['estimate_worst_error']:.4g}, plant worst error {plant}"
            + (f", contact {lost['contact']} lost at t = {lost['t']:.4g} s for {lost['duration']:.4g} s"
               if lost else ""))


def motor_angles(ir, trajectory: Trajectory) -> np.ndarray:
    """The real motors' angles (samples × M): the plant's first coordinates,
    before the free bodies' x, y, z."""
    return trajectory.group("plant")[:, :ir.M]


def csv_table(ir, trajectory: Trajectory) -> tuple[list[str], np.ndarray]:
    """The flat table of ``fmcc simulate --csv``: the motors' angles (not
    the free bodies), currents, functions' positions, forces and references
    and the limits' values, each named as in every release so far; then the
    plant's truth (issue 28): each function's true force, each contact's
    force and touching flag, and the environment's force on each motor as a
    sensor in its drive reads it (``F_NAME``, the log's column: docs/logs.md)."""
    functions = [f.name for f in ir.functions]
    contacts = contact_names(ir)
    names = {
        "t": ["t"], "role": ["role"], "status": ["status"],
        "plant": [f"q_{n}" for n in ir.r_names], "current": [f"I_{n}" for n in ir.r_names],
        "x": [f"x_{n}" for n in functions], "f": [f"f_{n}" for n in functions],
        "ref": [f"ref_{n}" for n in functions], "limit": [f"x_{l.name}" for l in ir.limits]}
    if trajectory.group("f_true").shape[1]:   # a run with the plant's truth
        names.update({"f_true": [f"f_true_{n}" for n in functions],
                      "contact": [f"contact_{n}" for n in contacts],
                      "touching": [f"touching_{n}" for n in contacts]})
    if trajectory.group("tau_env").shape[1]:
        names["tau_env"] = [f"F_{n}" for n in ir.r_names]
    return trajectory.table(names)


def _mode_groups(ir) -> dict[str, list[tuple[str, int]]]:
    """Modes grouped by the coordinate they are based on (d, θ, z …: an arm
    coordinate's name without its arm suffix); one entry per distinct mode,
    labelled with the functions that use it. Velocity functions are left out."""
    groups: dict[str, dict[tuple, list[str]]] = {}
    first: dict[tuple, int] = {}
    arms = set(ir.a_arms)
    for f in ir.functions:
        if KINDS[f.kind].output == "velocity":
            continue
        stems = sorted({name.rsplit("_", 1)[0] if name.rsplit("_", 1)[-1] in arms else name
                        for name, c in zip(ir.a_names, f.mode) if c})
        key = "+".join(stems)
        groups.setdefault(key, {}).setdefault(f.mode, []).append(f.name)
        first.setdefault(f.mode, f.index)
    return {key: [(" / ".join(names), first[mode]) for mode, names in modes.items()]
            for key, modes in groups.items()}


def plot(ir, trajectory: Trajectory, path: str, engine: str = "generated C") -> None:
    """Mode positions (top) and the forces they apply (bottom), one column per
    coordinate the modes are based on, over the scenario's steps — like the
    paper's Figs. 11 (d) and 12 (z)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    times, x_F, f_F = trajectory.t, trajectory.group("x"), trajectory.group("f")
    groups = _mode_groups(ir)
    fig, axes = plt.subplots(2, len(groups), sharex=True, squeeze=False,
                             figsize=(5 * len(groups), 6))
    switches = [(t, ir.roles[r].name) for t, r in ir.simulation.role_schedule]
    for column, (key, modes) in enumerate(groups.items()):
        top, bottom = axes[0][column], axes[1][column]
        for label, f in modes:
            top.plot(times, x_F[:, f] - x_F[0, f], label=label)
            bottom.plot(times, -f_F[:, f], label=label)
        for ax in (top, bottom):
            for t, name in switches:
                ax.axvline(t, color="grey", lw=0.5)
            ax.grid(alpha=0.3)
        for t, name in switches:
            top.text(t, 1.0, f" {name}", transform=top.get_xaxis_transform(), fontsize=7, va="bottom")
        top.set_title(f"based on {key}", pad=14)
        top.set_ylabel("mode position − its initial value")
        bottom.set_ylabel("force applied by the mode")
        bottom.set_xlabel("t (s)")
        top.legend(fontsize=7)
    active = np.any(trajectory.group("slot") >= 0, axis=1)
    if active.any():
        axes[0][0].fill_between(times, 0, 1, where=active, transform=axes[0][0].get_xaxis_transform(),
                                color="red", alpha=0.1, label="limit active")
    fig.suptitle(f"{ir.name}: closed loop ({engine})")
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


def summary(figures: dict) -> str:
    """The text form of :func:`measure` (``fmcc simulate`` without ``--json``)."""
    lines = []
    if figures["bad_steps"]:
        # the harness's line (make test), and the run fails on it
        lines.append(f"FAIL outputs finite and solvable: {figures['bad_steps']} of "
                     f"{figures['samples']} steps bad")
    for limit in figures["limits"]:
        lines.append(f"limit {limit['name']}: engaged {limit['engaged']}, displaced "
                     f"{limit['displaced'] or '-'}, worst excursion {limit['max_excursion']:.3g}")
        if not limit["passed"]:
            lines.append(f"FAIL limit {limit['name']} held: worst excursion {limit['max_excursion']:.3g} beyond "
                         f"its bound, tolerance {limit['tolerance']:.3g}, at t = {limit['worst_t']:.4g} s in "
                         f"role {limit['worst_role']}, displacing {limit['worst_displacing'] or 'nothing'}")
    for check in figures["checks"]:   # the harness's lines (force: estimate and plant)
        lines.append(f"{'PASS' if check['passed'] else 'FAIL'} {check['kind']} of {check['function']} "
                     f"tracks its reference: {check_detail(check)}")

    def number(value, fmt):
        return "-" if value is None else format(value, fmt)
    for step in figures["steps"]:
        lines.append(f"step {step['name']} [{step['start']:g}, {step['stop']:g}] s: interference ratio "
                     f"{number(step['interference_ratio'], '.4f')}, grasp force error "
                     f"{number(step['grasp_force_error'], '.4g')} N (mean)")
    for pair in figures.get("bilateral", {}).get("pairs", []):
        lines.append(f"bilateral {pair['name']} {pair['master']}:{pair['slave']} at rest (from "
                     f"{figures['bilateral']['steady_from']:g} s): position error "
                     f"{pair['position_error_steady']:.3g}, force error "
                     f"{number(pair['force_error_steady'], '.3g')} N (estimate "
                     f"{pair['force_error_steady_estimate']:.3g} N)")
        if pair["force_tracking_error_10hz"] is not None or pair["operationality_force_1hz"] is not None:
            tracking = pair["force_tracking_error_10hz"]
            lines.append(f"bilateral {pair['name']} {pair['master']}:{pair['slave']}: force tracking error at 10 Hz "
                         f"{'-' if tracking is None else f'{100 * tracking:.3g} %'}, operationality force at 1 Hz "
                         f"{number(pair['operationality_force_1hz'], '.3g')} N")
        if pair["reproducibility_error_10hz"] is not None:
            lines.append(f"bilateral {pair['name']} {pair['master']}:{pair['slave']}: impedance felt at 10 Hz "
                         f"{pair['impedance_felt_10hz']:.4g}, the environment's "
                         f"{pair['impedance_environment_10hz']:.4g} (reproducibility error "
                         f"{100 * pair['reproducibility_error_10hz']:.3g} %)")
    for switch in figures["switches"]:
        lines.append(f"switch to {switch['to']} at {switch['t']:g} s: largest current jump "
                     f"{switch['current_jump']:.4g} A (elsewhere at most "
                     f"{figures['largest_other_current_jump']:.4g} A)")
    # the verdict's count, as the harness closes (a bad run and every limit
    # past its tolerance count as failed checks, simulation_run)
    verdicts = ([figures["bad_steps"] == 0] + [l["passed"] for l in figures["limits"]]
                + [c["passed"] for c in figures["checks"]])
    lines.append(f"{sum(verdicts)} passed, {len(verdicts) - sum(verdicts)} failed")
    return "\n".join(lines)


def simulation_run(ir, trajectory: Trajectory, engine: str):
    """The :class:`~fmcc.scheme.SimulationRun` of either engine's trajectory:
    figures, verdict, text, CSV table and plot. ``ir`` may be the
    figure view of the cache (``c_engine.figure_view``)."""
    from fmcc.scheme import SimulationRun
    figures = measure(ir, trajectory)
    names, table = csv_table(ir, trajectory)
    # a run with bad steps, or a limit past its tolerance, fails as a tracking check does
    passed = (figures["bad_steps"] == 0 and all(c["passed"] for c in figures["checks"])
              and all(l["passed"] for l in figures["limits"]))
    return SimulationRun(figures, passed, summary(figures),
                         names, table, lambda path: plot(ir, trajectory, path, engine))
