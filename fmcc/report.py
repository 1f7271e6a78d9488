"""``fmcc report SPEC -o report.html``: one self-contained HTML page.

The page is built from the same dictionaries ``fmcc check --json`` and
``fmcc simulate --json`` print, so that the page and the JSON never disagree;
the scheme supplies its sections (:meth:`fmcc.scheme.Scheme.report_sections`),
plots are embedded as base64 PNG so that the file needs nothing beside it.
This module holds the page and the table helpers every scheme uses.
"""

from __future__ import annotations

import base64
import html
import tempfile
from pathlib import Path

from fmcc import __version__
from fmcc.codegen.write import write_file
from fmcc.outputs import check_target

_STYLE = """
body { font-family: sans-serif; max-width: 75em; margin: 1em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 90%; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: left; }
td.n { text-align: right; font-family: monospace; }
.bad { color: #b00; font-weight: bold; }
img { max-width: 100%; }
details { margin: 0.3em 0 0.8em; }
summary { cursor: pointer; font-weight: bold; }
table.summary td:first-child { font-weight: bold; white-space: nowrap; }
"""


def e(value) -> str:
    return html.escape(str(value))


def table(header: list[str], rows: list[list]) -> str:
    out = ["<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr>"]
    for row in rows:
        cells = []
        for value in row:
            if isinstance(value, float):
                cells.append(f'<td class="n">{value:.6g}</td>')
            else:
                cells.append(f"<td>{value if isinstance(value, Raw) else e(value)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out) + "</table>"


class Raw(str):
    """Already-escaped HTML for a table cell."""


def verdict(ok: bool, good: str = "ok", bad: str = "FAILS") -> Raw:
    return Raw(e(good) if ok else f'<span class="bad">{e(bad)}</span>')


def collapsed(title: str, content: str) -> str:
    """``content`` folded under ``title``: a large table the reader opens at
    will. The browser's find in page searches it closed, and opens it at a
    match (Chromium's hidden=until-found for <details>)."""
    return f"<details><summary>{e(title)}</summary>\n{content}\n</details>"


def png(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{e(path.stem)}" src="data:image/png;base64,{data}">'


def png_of(draw) -> str:
    """An <img> of what ``draw(path)`` writes into a PNG file."""
    with tempfile.TemporaryDirectory() as scratch:
        path = Path(scratch) / "plot.png"
        draw(str(path))
        return png(path)


def bode_figure(path: str, title: str, xlabel: str, ylabels: tuple[str, str, str], curves, guides,
                legend: bool) -> None:
    """A three-panel frequency-response figure in a PNG at ``path``: the
    loop's (or tracking response's) magnitude in dB and phase in degrees,
    and the sensitivity's magnitude in dB. ``curves``: (Hz, response,
    sensitivity, matplotlib style) each; ``guides``: a horizontal line per
    panel, (y, colour) or None."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for hz, response, sensitivity, style in curves:
        axes[0].semilogx(hz, 20 * np.log10(np.abs(response)), **style)
        axes[1].semilogx(hz, np.degrees(np.unwrap(np.angle(response))), **style)
        axes[2].semilogx(hz, 20 * np.log10(np.abs(sensitivity)), **style)
    for ax, guide, label in zip(axes, guides, ylabels):
        if guide is not None:
            ax.axhline(guide[0], color=guide[1], lw=0.5)
        ax.set_ylabel(label)
    axes[2].set_xlabel(xlabel)
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    if legend:
        axes[0].legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


def page(name: str, spec_file: str, sections: list[str]) -> str:
    """The whole document."""
    body = [f"<h1>fmcc report: {e(name)}</h1>", f"<p>fmcc {e(__version__)}; spec {e(spec_file)}</p>"]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>fmcc report: {e(name)}</title><style>{_STYLE}</style></head>\n<body>\n"
            + "\n".join(body + sections) + "\n</body></html>\n")


def write_report(text: str, path: str | Path, option: str, reads=()) -> None:
    """Write the page for ``option``: the output rule first (:mod:`fmcc.outputs`:
    never over ``reads``, the spec first, a link or a file fmcc did not write),
    then issue 13's locked atomic write (:func:`fmcc.codegen.write.write_file`)."""
    check_target(option, path, "html", [str(read) for read in reads])
    write_file(text, path, not_over=reads)
