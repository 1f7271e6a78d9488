"""The function-mode scheme's sections of ``fmcc report`` (:mod:`fmcc.report`).

The page holds the spec summary, fTr of each role at the nominal
configuration (a table: one row per function, one column per real motor),
the rank per role (eq. 9) with the workspace's worst σ_min, the fallback
table (Section III-C), the singular set (its factors' zeros), the
frequency responses of every mode (report/frequency.py), the
closed-loop simulation with its plots, embedded as base64 PNG so that the
file needs nothing beside it, and the limit drives of ``make test`` (the
harness's ``--drives``).
It is built from the same dictionaries ``fmcc check --json`` and
``fmcc simulate --json`` print, so the page and the JSON never disagree.
"""

from __future__ import annotations

from fmcc.report import e, png_of, table, verdict
from fmcc.schemes.function_modes.report.check import singular_zeros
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


def _analysis_sections(analysed, check: dict) -> list[str]:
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
    parts.append("<h2>Rank per role (eq. 9)</h2>")
    parts.append(table(["role", "rank", "of M", "how", "σ_min at q", "worst σ_min in workspace",
                         "threshold", "verdict"],
                        [[r["name"], r["rank"], check["M"], "exact" if r["exact"] else "SVD at q",
                          float(r["sigma_min"]), float(r["workspace"]["worst_sigma_min"]),
                          float(r["workspace"]["threshold"]),
                          verdict(r["rank_ok"] and r["workspace"]["ok"])] for r in check["roles"]]))
    parts.append("<h2>fTr = fTa · aTv(q) · vTr (eq. 7) at the nominal q, per role</h2>")
    for role in check["roles"]:
        parts.append(f"<h3>role {e(role['name'])}</h3>")
        parts.append(table(["priority", "function", "kind"] + check["layers"]["r"],
                            [[f["priority"], f["name"], f["kind"]] + [float(v) for v in f["row"]]
                             for f in role["functions"]]))
    parts.append("<h2>Fallback table (Section III-C)</h2>")
    parts.append(table(["role", "active limits", "displaced", "kept", "elsewhere in the workspace",
                         "verdict"],
                        [[e["role"], ", ".join(e["exceptions"]), ", ".join(e["displaced"]) or "-",
                          ", ".join(e["kept"]),
                          "; ".join(", ".join(a["displaced"]) or "none" for a in e["alternatives"]) or "-",
                          verdict(e["rank_ok"], bad=f"no room for {e['failed']}")]
                         for e in check["fallbacks"]]))
    if check.get("singular_set"):
        parts.append("<h2>Singular set of fTr</h2>")
        parts.append(table(["coordinates", "motors", "singular where"],
                            [[", ".join(b["coordinates"]), ", ".join(b["motors"]), singular_zeros(b)]
                             for b in check["singular_set"]]))
    return parts


def _simulation_sections(analysed, figures: dict, plots: list[str]) -> list[str]:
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
    return parts + plots


def _drive_sections(analysed) -> list[str]:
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
    return [f"<h2>Limit drives (make test's, the harness's --drives): {e(summary)}</h2>",
            table(["check", "result", "verdict"], rows)]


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
    has one; with ``plant`` mujoco, on MuJoCo as well)."""
    parts = _analysis_sections(analysed, check) + frequency_sections(analysed) + interference_sections(analysed)
    if analysed.ir.simulation is None:
        return parts + ["<h2>Simulation</h2><p>The spec has no simulation section.</p>"]
    from fmcc.schemes.function_modes.engines.c import c_trajectory
    from fmcc.schemes.function_modes.engines.measure import measure, plot
    # the figures only: the generated C's run (fmcc simulate's engine)
    trajectory = c_trajectory(analysed.loaded, lambda: analysed)
    figures = measure(analysed.ir, trajectory)
    plots = [png_of(lambda path: plot(analysed.ir, trajectory, path)),
             png_of(lambda path: _current_plot(analysed.ir, trajectory, path))]
    parts += _simulation_sections(analysed, figures, plots)
    if analysed.ir.limits:
        parts += _drive_sections(analysed)
    return parts + (_mujoco_sections(analysed, figures) if plant == "mujoco" else [])
