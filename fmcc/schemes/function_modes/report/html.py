"""The function-mode scheme's sections of ``fmcc report`` (:mod:`fmcc.report`).

The page opens with a summary of every verdict on one screen, and the
run's plots beside it; then the spec, the stability and robustness of every
mode and role, and fTr of each role at the nominal
configuration (a table: one row per function, one column per real motor),
the rank per role (eq. 9) with the workspace's worst σ_min, the fallback
table (Section III-C), the singular set (its factors' zeros), the
frequency responses of every mode (report/frequency.py), the
closed-loop simulation's tables (its plots, embedded as base64 PNG so that
the file needs nothing beside it, are under the summary), and the limit
drives of ``make test`` (the harness's ``--drives``). The large tables
(fTr, the fallback table, the singular set, the drives) are folded
(``<details>``): the browser's find in page still searches them.
It is built from the same dictionaries ``fmcc check --json`` and
``fmcc simulate --json`` print, so the page and the JSON never disagree.
"""

from __future__ import annotations

from fmcc.report import Raw, collapsed, e, png_of, table, verdict
from fmcc.schemes.function_modes.report.check import loop_verdict, robustness_text, singular_zeros
from fmcc.schemes.function_modes.report.frequency import frequency_sections, interference_sections


def _current_plot(ir, trajectory, path: str) -> None:
    """Current references of the real motors against their limits."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(10, 3.5))
    for i, name in enumerate(ir.r_names):
        ax.plot(trajectory.t, trajectory.group("current")[:, i], lw=0.8, label=name)
    limit = max(m.current_limit for m in ir.motors)
    ax.axhline(limit, color="red", lw=0.5)
    ax.axhline(-limit, color="red", lw=0.5)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("current reference (A)")
    ax.set_title(f"{ir.name}: current references (red: largest current limit)")
    ax.grid(alpha=0.3)
    if len(ir.r_names) <= 12:
        ax.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)


def _spec_sections(analysed, check: dict) -> list[str]:
    """The spec in short, and its performance limits."""
    ir = analysed.ir
    parts = ["<h2>Spec</h2>", table(["field", "value"], [
        ["name", ir.name], ["description", ir.description], ["file", analysed.loaded.document.file],
        ["M (real motors)", ir.M], ["sample time (s)", ir.sample_time],
        ["layer r", ", ".join(check["layers"]["r"])], ["layer v", ", ".join(check["layers"]["v"])],
        ["layer a", ", ".join(check["layers"]["a"])],
        ["task functions", ", ".join(f"{f.name} ({f.kind})" for f in ir.functions)],
        ["roles", ", ".join(r["name"] for r in check["roles"])],
        ["nominal q_r", ", ".join(f"{v:.6g}" for v in check["q"])]])]
    if check["limits"]:
        parts += ["<h3>Performance limits</h3>", table(
            ["priority", "name", "kind", "target", "lower", "upper"],
            [[l["priority"], l["name"], l["kind"], l["target"], float(l["lower"]), float(l["upper"])]
             for l in check["limits"]])]
    return parts


def _structure_sections(check: dict) -> list[str]:
    """Rank per role, fTr, the fallback table and the singular set."""
    parts = ["<h2>Rank per role (eq. 9)</h2>"]
    parts.append(table(["role", "rank", "of M", "how", "σ_min at q", "worst σ_min in workspace",
                         "threshold", "verdict"],
                        [[r["name"], r["rank"], check["M"], "exact" if r["exact"] else "SVD at q",
                          float(r["sigma_min"]), float(r["workspace"]["worst_sigma_min"]),
                          float(r["workspace"]["threshold"]),
                          verdict(r["rank_ok"] and r["workspace"]["ok"])] for r in check["roles"]]))
    parts.append("<h2>fTr = fTa · aTv(q) · vTr (eq. 7) at the nominal q, per role</h2>")
    for role in check["roles"]:
        parts.append(collapsed(f"role {role['name']}: {len(role['functions'])} functions × {check['M']} motors",
                               table(["priority", "function", "kind"] + check["layers"]["r"],
                                     [[f["priority"], f["name"], f["kind"]] + [float(v) for v in f["row"]]
                                      for f in role["functions"]])))
    parts.append("<h2>Fallback table (Section III-C)</h2>")
    failed = sum(not entry["rank_ok"] for entry in check["fallbacks"])
    parts.append(collapsed(f"{_count(len(check['fallbacks']), 'entry', 'entries')}, {failed} without room",
                           table(["role", "active limits", "displaced", "kept", "elsewhere in the workspace",
                                  "verdict"],
                                 [[e["role"], ", ".join(e["exceptions"]), ", ".join(e["displaced"]) or "-",
                                   ", ".join(e["kept"]),
                                   "; ".join(", ".join(a["displaced"]) or "none" for a in e["alternatives"])
                                   or "-", verdict(e["rank_ok"], bad=f"no room for {e['failed']}")]
                                  for e in check["fallbacks"]])))
    if check.get("singular_set"):
        parts.append("<h2>Singular set of fTr</h2>")
        parts.append(collapsed(f"{len(check['singular_set'])} blocks",
                               table(["coordinates", "motors", "singular where"],
                                     [[", ".join(b["coordinates"]), ", ".join(b["motors"]), singular_zeros(b)]
                                      for b in check["singular_set"]])))
    return parts


def _count(n: int, one: str, many: str) -> str:
    return f"{n} {one if n == 1 else many}"


def _percent(value) -> str:
    return "-" if value is None else f"{100 * value:.3g} %"


def _number(value, digits: str = ".3g") -> str:
    return "-" if value is None else format(value, digits)


def _modes(check: dict) -> list[tuple[str, str, str, dict]]:
    """(role, name, kind, stability) of every function of every role and of every limit."""
    return ([(role["name"], f["name"], f["kind"], f["stability"]) for role in check["roles"]
             for f in role["functions"]]
            + [("(limits)", l["name"], l["kind"], l["stability"]) for l in check["limits"]])


def _stability_sections(check: dict) -> list[str]:
    """Every mode's loop (analysis/stability.py), every role's whole loop at
    its rest point, and its robustness intervals (docs/stability.md)."""
    sampling = check["stability"]
    parts = ["<h2>Stability and robustness (docs/stability.md)</h2>",
             f"<p>Sample time {sampling['sample_time']:g} s (Nyquist {sampling['nyquist_hz']:.4g} Hz); required: "
             f"gain margin {sampling['min_gain_margin_db']:g} dB, phase margin "
             f"{sampling['min_phase_margin_deg']:g}°, Ms at most {sampling['max_sensitivity']:g}.</p>"]
    parts.append(collapsed(f"every mode's loop ({len(_modes(check))}): bandwidth, margins, damping, Ms",
                           table(["role", "function", "kind", "situation", "bandwidth (Hz)", "gain margin (dB)",
                                  "phase margin (°)", "ζ", "Ms", "verdict"],
                                 [[role, name, kind, s["situation"], _number(s["bandwidth_hz"]),
                                   _number(s["gain_margin_db"]), _number(s["phase_margin_deg"]),
                                   _number(s["damping"]), _number(s["sensitivity_peak"]), verdict(s["ok"])]
                                  for role, name, kind, s in _modes(check)])))
    if sampling["closed_loop"]:
        parts.append("<h3>The whole loop at each role's rest point</h3>")
        parts.append(table(["role", "rest at (s)", "verdict"],
                           [[loop["role"], loop["rest_point"]["time"], loop_verdict(loop)]
                            for loop in sampling["closed_loop"]]))
    if sampling["robustness"]:
        parts.append("<h3>Robustness of each role's whole loop (true/nominal ratios that keep it stable)</h3>")
        parts.append(table(["role", "intervals"], [[r["role"], robustness_text(r)] for r in sampling["robustness"]]))
    return parts


#: the check's located errors the summary prints (fmcc check prints them all)
ERRORS_SHOWN = 3


def _summary(check: dict, figures: dict | None, drives: tuple[str, bool] | None) -> list[str]:
    """One row a verdict: rank, the modes' loops, the whole loops, robustness,
    interference, the fallbacks, the path, the scenario's checks, the limit
    drives, a bilateral pair's figures; each with its worst figure."""
    rows = []
    roles = check["roles"]
    bad = [r["name"] for r in roles if not (r["rank_ok"] and r["workspace"]["ok"])]
    least = min((r["workspace"]["worst_sigma_min"] for r in roles if not r["exact"]), default=None)
    rows.append(["rank (eq. 9)", f"{len(roles) - len(bad)} of {len(roles)} roles full rank at q and over the "
                 f"workspace" + ("" if least is None else f"; least σ_min {least:.3g}")
                 + (f"; failing: {', '.join(bad)}" if bad else ""), verdict(not bad)])
    modes = _modes(check)
    failing = [name for _, name, _, s in modes if not s["ok"]]
    margins = [(s["phase_margin_deg"], name) for _, name, _, s in modes if s["phase_margin_deg"] is not None]
    pm = min(margins) if margins else None
    rows.append(["mode loops", f"{len(modes) - len(failing)} of {len(modes)} keep their margins"
                 + ("" if pm is None else f"; least phase margin {pm[0]:.3g}° ({pm[1]})")
                 + (f"; failing: {', '.join(failing)}" if failing else ""), verdict(not failing)])
    loops = check["stability"]["closed_loop"]
    if loops:
        unstable = [loop["role"] for loop in loops if not loop["ok"]]
        rows.append(["whole loop at rest", "; ".join(f"{loop['role']}: {loop_verdict(loop)}" for loop in loops),
                     verdict(not unstable)])
    for r in check["stability"]["robustness"]:
        rows.append([f"robustness, {r['role']}", robustness_text(r), verdict(True, good="-")])
    peaks = [r for r in roles if r.get("interference_peak") is not None]
    if peaks:
        rows.append(["modal interference", "; ".join(
            f"{r['name']}: {r['interference_peak']:.3g} at {r['interference_peak_hz']:.3g} Hz "
            f"({r['interference_pair']['input']} on {r['interference_pair']['output']})" for r in peaks),
            verdict(True, good="-")])
    no_room = [entry for entry in check["fallbacks"] if not entry["rank_ok"]]
    rows.append(["fallbacks (Section III-C)", f"{_count(len(check['fallbacks']), 'entry', 'entries')}, "
                 f"{len(no_room)} without room",
                 verdict(not no_room)])
    agreement = check["path_agreement"]
    rows.append(["run-time procedure along the path", f"{agreement['entries_checked']} entries checked at "
                 f"{agreement['samples']} samples, {agreement['mismatches']} mismatches",
                 verdict(agreement["mismatches"] == 0)])
    errors = check["verdict_errors"] + check["stability"]["errors"]
    shown = "<br>".join(e(line) for line in errors[:ERRORS_SHOWN])
    more = f"<br>and {len(errors) - ERRORS_SHOWN} more" if len(errors) > ERRORS_SHOWN else ""
    rows.append(["located errors of the check", Raw(shown + more if errors else "none"),
                 verdict(not errors)])
    if figures is not None:
        passed = sum(c["passed"] for c in figures["checks"])
        limits_ok = all(l["passed"] for l in figures["limits"])
        rows.append(["scenario checks", f"{passed} of {len(figures['checks'])} pass; the limits' excursions "
                     + ("within their tolerances" if limits_ok else "beyond a tolerance"),
                     verdict(passed == len(figures["checks"]) and limits_ok)])
        bilateral = figures.get("bilateral")
        if bilateral:
            tracking = bilateral["force_tracking_error_10hz"]
            rows.append(["bilateral figures", f"at rest |x_m − x_s| {bilateral['position_error_steady']:.3g}, "
                         f"|f_m + f_s| {_number(bilateral['force_error_steady'])} N; force tracking at 10 Hz "
                         f"{'-' if tracking is None else f'{100 * tracking:.3g} %'}; operationality at 1 Hz "
                         f"{_number(bilateral['operationality_force_1hz'])} N; reproducibility error at 10 Hz "
                         f"{_percent(bilateral['reproducibility_error_10hz'])}", verdict(True, good="-")])
    if drives is not None:
        rows.append(["limit drives (make test)", drives[0], verdict(drives[1])])
    return ["<h2>Summary</h2>", table(["", "what the check and the run found", "verdict"], rows)
            .replace("<table>", '<table class="summary">', 1)]


def _simulation_sections(analysed, figures: dict) -> list[str]:
    parts = [f"<h2>Closed-loop simulation (the generated C), {figures['duration']:g} s, "
             f"{figures['samples']} samples</h2>"]
    if figures["checks"]:
        parts.append(table(["check", "function", "worst error", "tolerance", "verdict"],
                            [[c["kind"], c["function"], float(c["worst_error"]), float(c["tolerance"]),
                              verdict(c["passed"])] for c in figures["checks"]]))
    if figures["steps"]:
        number = lambda v: "-" if v is None else float(v)
        parts.append(table(["step", "start (s)", "stop (s)", "interference ratio",
                             "grasp force error (N, mean)"],
                            [[s["name"], float(s["start"]), float(s["stop"]),
                              number(s["interference_ratio"]), number(s["grasp_force_error"])]
                             for s in figures["steps"]]))
    if figures["limits"]:
        parts.append(table(["limit", "engaged", "displaced", "worst excursion"],
                            [[l["name"], l["engaged"], l["displaced"] or "-", float(l["max_excursion"])]
                             for l in figures["limits"]]))
    return parts


def _drive_sections(analysed) -> tuple[list[str], tuple[str, bool]]:
    """The limit drives of ``make test`` (the harness's ``--drives``: every
    limit driven into its bound in every role that has a drive,
    docs/design-choices.md, "Limit drives"), run by the cached harness
    the scenario ran on: each check's line and the drives' summary."""
    from fmcc.build import run_harness
    from fmcc.engine import cached_harness
    from fmcc.schemes.function_modes.engines.c import entry_of
    loaded = analysed.loaded
    harness, _ = cached_harness(loaded.path, loaded.overrides, lambda: entry_of(analysed))
    run = run_harness(harness.parent, "--drives", timeout=3600)
    rows = []
    for line in run.stdout.splitlines():
        if line.startswith(("PASS ", "FAIL ")):
            check, _, detail = line[5:].partition(": ")
            rows.append([check, detail, verdict(line.startswith("PASS"))])
    summary = f"{run.passed} passed, {run.failed} failed" if run.passed >= 0 else "no summary line"
    return ([f"<h2>Limit drives (make test's, the harness's --drives): {e(summary)}</h2>",
             collapsed(f"{len(rows)} checks", table(["check", "result", "verdict"], rows))],
            (summary, run.passed >= 0 and run.failed == 0))


def _mujoco_sections(analysed, figures: dict) -> list[str]:
    """The run on MuJoCo (``--plant mujoco``): its figures beside fmcc's
    plant's, the object's grip, and a rendered frame per role."""
    import tempfile
    from pathlib import Path
    from fmcc.report import png
    from fmcc.schemes.function_modes.mujoco.loop import simulate_on_mujoco
    with tempfile.TemporaryDirectory() as scratch:
        frames = Path(scratch) / "frames"   # a new folder, as --frames must be (fmcc.outputs)
        run = simulate_on_mujoco(analysed.loaded, lambda: analysed, frames)
        images = [png(frames / name) for name in run.figures["mujoco"].get("frames", [])]
    on = run.figures
    number = lambda v: "-" if v is None else float(v)  # noqa: E731
    parts = [f"<h2>On MuJoCo {e(on['mujoco']['mujoco_version'])} (docs/mujoco.md)</h2>",
             f"<p>The generated harness with the generated MuJoCo model as its plant: "
             f"{e(on['harness']['summary'])}; object held: {verdict(on['object_held']['passed'])} "
             f"({e(on['object_held']['detail'])}).</p>"]
    parts.append(table(["step", "interference ratio, fmcc's plant", "on MuJoCo",
                        "grasp force error (N, mean), fmcc's plant", "on MuJoCo"],
                       [[a["name"], number(a["interference_ratio"]), number(b["interference_ratio"]),
                         number(a["grasp_force_error"]), number(b["grasp_force_error"])]
                        for a, b in zip(figures["steps"], on["steps"])]))
    forces = on["mujoco"]["mean_normal_force"]
    if forces:
        parts.append(table(["pad", "mean normal force from the grasp (N)", "largest slip (mm)"],
                           [[pad[4:], number(force), 1000 * on["mujoco"]["slip_per_pad"][pad]]
                            for pad, force in forces.items()]))
    return parts + images


def sections(analysed, check: dict, plant: str = "fmcc") -> list[str]:
    """The page's sections for an analysed spec (runs the simulation when it
    has one; with ``plant`` mujoco, on MuJoCo as well): the summary and the
    run's plots first, then the analysis, then the run's tables."""
    ir = analysed.ir
    analysis = (_spec_sections(analysed, check) + _stability_sections(check) + _structure_sections(check)
                + frequency_sections(analysed) + interference_sections(analysed))
    if ir.simulation is None:
        return (_summary(check, None, None) + analysis
                + ["<h2>Simulation</h2><p>The spec has no simulation section.</p>"])
    from fmcc.schemes.function_modes.engines.c import c_trajectory
    from fmcc.schemes.function_modes.engines.measure import measure, plot
    # the figures only: the generated C's run (fmcc simulate's engine)
    trajectory = c_trajectory(analysed.loaded, lambda: analysed)
    figures = measure(ir, trajectory)
    plots = [png_of(lambda path: plot(ir, trajectory, path)),
             png_of(lambda path: _current_plot(ir, trajectory, path))]
    drive_parts, drives = _drive_sections(analysed) if ir.limits else ([], None)
    return (_summary(check, figures, drives) + plots + analysis
            + _simulation_sections(analysed, figures) + drive_parts
            + (_mujoco_sections(analysed, figures) if plant == "mujoco" else []))
