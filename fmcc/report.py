"""``fmcc report SPEC -o report.html``: one self-contained HTML page.

The page holds the spec summary, fTr of each role at the nominal
configuration (a table: one row per function, one column per real motor),
the rank per role (eq. 9) with the workspace's worst σ_min, the fallback
table (Section III-C), the singular set and the closed-loop simulation with
its plots, embedded as base64 PNG so that the file needs nothing beside it.
It is built from the same dictionaries ``fmcc check --json`` and
``fmcc simulate --json`` print, so the page and the JSON never disagree.
"""

from __future__ import annotations

import base64
import html
import tempfile
from pathlib import Path

from fmcc import __version__

_STYLE = """
body { font-family: sans-serif; max-width: 75em; margin: 1em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 90%; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: left; }
td.n { text-align: right; font-family: monospace; }
.bad { color: #b00; font-weight: bold; }
img { max-width: 100%; }
"""


def _e(value) -> str:
    return html.escape(str(value))


def _table(header: list[str], rows: list[list]) -> str:
    out = ["<table><tr>" + "".join(f"<th>{_e(h)}</th>" for h in header) + "</tr>"]
    for row in rows:
        cells = []
        for value in row:
            if isinstance(value, float):
                cells.append(f'<td class="n">{value:.6g}</td>')
            else:
                cells.append(f"<td>{value if isinstance(value, _Raw) else _e(value)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out) + "</table>"


class _Raw(str):
    """Already-escaped HTML for a table cell."""


def _verdict(ok: bool, good: str = "ok", bad: str = "FAILS") -> _Raw:
    return _Raw(_e(good) if ok else f'<span class="bad">{_e(bad)}</span>')


def _png(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{_e(path.stem)}" src="data:image/png;base64,{data}">'


def _current_plot(derived, trajectory, path: Path) -> None:
    """Current references of the real motors against their limits."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ir = derived.ir
    fig, ax = plt.subplots(figsize=(10, 3.5))
    for i, name in enumerate(ir.r_names):
        ax.plot(trajectory.t, trajectory.current[:, i], lw=0.8, label=name)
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
    parts = ["<h2>Spec</h2>", _table(["field", "value"], [
        ["name", ir.name], ["description", ir.description], ["file", analysed.loaded.document.file],
        ["M (real motors)", ir.M], ["sample time (s)", ir.sample_time],
        ["layer r", ", ".join(check["layers"]["r"])], ["layer v", ", ".join(check["layers"]["v"])],
        ["layer a", ", ".join(check["layers"]["a"])],
        ["task functions", ", ".join(f"{f.name} ({f.kind})" for f in ir.functions)],
        ["roles", ", ".join(r["name"] for r in check["roles"])],
        ["nominal q_r", ", ".join(f"{v:.6g}" for v in check["q"])]])]
    if check["limits"]:
        parts += ["<h3>Performance limits</h3>", _table(
            ["priority", "name", "kind", "target", "lower", "upper"],
            [[l["priority"], l["name"], l["kind"], l["target"], float(l["lower"]), float(l["upper"])]
             for l in check["limits"]])]
    parts.append("<h2>Rank per role (eq. 9)</h2>")
    parts.append(_table(["role", "rank", "of M", "how", "σ_min at q", "worst σ_min in workspace",
                         "threshold", "verdict"],
                        [[r["name"], r["rank"], check["M"], "exact" if r["exact"] else "SVD at q",
                          float(r["sigma_min"]), float(r["workspace"]["worst_sigma_min"]),
                          float(r["workspace"]["threshold"]),
                          _verdict(r["rank_ok"] and r["workspace"]["ok"])] for r in check["roles"]]))
    parts.append("<h2>fTr = fTa · aTv(q) · vTr (eq. 7) at the nominal q, per role</h2>")
    for role in check["roles"]:
        parts.append(f"<h3>role {_e(role['name'])}</h3>")
        parts.append(_table(["priority", "function", "kind"] + check["layers"]["r"],
                            [[f["priority"], f["name"], f["kind"]] + [float(v) for v in f["row"]]
                             for f in role["functions"]]))
    parts.append("<h2>Fallback table (Section III-C)</h2>")
    parts.append(_table(["role", "active limits", "displaced", "kept", "elsewhere in the workspace",
                         "verdict"],
                        [[e["role"], ", ".join(e["exceptions"]), ", ".join(e["displaced"]) or "-",
                          ", ".join(e["kept"]),
                          "; ".join(", ".join(a["displaced"]) or "none" for a in e["alternatives"]) or "-",
                          _verdict(e["rank_ok"], bad=f"no room for {e['failed']}")]
                         for e in check["fallbacks"]]))
    if check.get("singular_set"):
        parts.append("<h2>Singular set of fTr</h2>")
        parts.append(_table(["coordinates", "motors", "factors of det"],
                            [[", ".join(b["coordinates"]), ", ".join(b["motors"]),
                              " · ".join(b["factors"]) or b["determinant"]]
                             for b in check["singular_set"]]))
    return parts


def _simulation_sections(analysed, figures: dict, plots: list[str]) -> list[str]:
    parts = [f"<h2>Closed-loop simulation (NumPy reference), {figures['duration']:g} s, "
             f"{figures['samples']} samples</h2>"]
    if figures["checks"]:
        parts.append(_table(["check", "function", "worst error", "tolerance", "verdict"],
                            [[c["kind"], c["function"], float(c["worst_error"]), float(c["tolerance"]),
                              _verdict(c["passed"])] for c in figures["checks"]]))
    if figures["steps"]:
        number = lambda v: "-" if v is None else float(v)
        parts.append(_table(["step", "start (s)", "stop (s)", "interference ratio",
                             "grasp force error (N, mean)"],
                            [[s["name"], float(s["start"]), float(s["stop"]),
                              number(s["interference_ratio"]), number(s["grasp_force_error"])]
                             for s in figures["steps"]]))
    if figures["limits"]:
        parts.append(_table(["limit", "engaged", "displaced", "worst excursion"],
                            [[l["name"], l["engaged"], l["displaced"] or "-", float(l["max_excursion"])]
                             for l in figures["limits"]]))
    return parts + plots


def report_html(analysed) -> str:
    """The page for an analysed spec (runs the simulation when it has one)."""
    from fmcc.analysis.report import check_report
    from fmcc.analysis.singular import singular_set
    check = check_report(analysed)
    check["singular_set"] = [{"coordinates": list(b.coordinates), "motors": list(b.motors),
                              "determinant": b.determinant, "factors": list(b.factors)}
                             for b in singular_set(analysed.ir)]
    ir = analysed.ir
    body = [f"<h1>fmcc report: {_e(ir.name)}</h1>",
            f"<p>fmcc {_e(__version__)}; spec {_e(analysed.loaded.document.file)}</p>"]
    body += _analysis_sections(analysed, check)
    if ir.simulation is not None:
        from fmcc.reference.measure import measure, plot
        from fmcc.reference.simulate import simulate
        trajectory = simulate(analysed.derived)
        figures = measure(analysed.derived, trajectory)
        with tempfile.TemporaryDirectory() as scratch:
            modes, currents = Path(scratch) / "modes.png", Path(scratch) / "currents.png"
            plot(analysed.derived, trajectory, str(modes))
            _current_plot(analysed.derived, trajectory, currents)
            plots = [_png(modes), _png(currents)]
        body += _simulation_sections(analysed, figures, plots)
    else:
        body.append("<h2>Simulation</h2><p>The spec has no simulation section.</p>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>fmcc report: {_e(ir.name)}</title><style>{_STYLE}</style></head>\n<body>\n"
            + "\n".join(body) + "\n</body></html>\n")


def write_report(analysed, path: str | Path) -> None:
    """Write the page atomically (a temporary file beside it, then a rename)."""
    import os
    path = Path(path)
    text = report_html(analysed)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.resolve().parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            out.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)   # mkstemp makes it private
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
