"""``fmcc report``'s "Frequency responses" (issue 31): each role's modes'
loops in the frequency domain, as the field reads a controller.

For every function of every role, and every situation its loop is analysed
in (free space; in contact where its law feeds force back), the loop L
broken at the law's input and the sensitivity S at the plant's input, on
the grid and from the loops the check's margins are read on
(analysis/stability.py, ``mode_responses``): where |L| crosses 0 dB the
phase is the check's phase margin away from −180°, and the peak of |S| is
its Ms. One figure a role (|L|, ∠L and |S| against frequency up to
Nyquist), and a table of the crossovers and margins beside it.

Then each role's modal interference on its whole loop at its rest point
(analysis/interference.py), with the DOB on and off: the matrix of the peaks
of |G_ij/G_ii| up to half the Nyquist frequency, and the largest
off-diagonal ratio against frequency.
"""

from __future__ import annotations

import math

import numpy as np

from fmcc.report import bode_figure, e, png_of, table


def _bode(ir, role: str, responses, path: str) -> None:
    curves = [(response.omega / (2 * math.pi), response.L, response.S,
               dict(lw=0.9, color=f"C{k % 10}", ls="--" if response.situation == "contact" else "-",
                    label=f"{name} ({response.situation})"))
              for k, (name, response) in enumerate(responses)]
    bode_figure(path, f"{ir.name}, role {role}: L and S of each mode (dashed: in contact; red: the Ms bound)",
                "frequency (Hz), up to Nyquist", ("|L| (dB)", "∠L (deg)", "|S| (dB)"), curves,
                ((0.0, "black"), (-180.0, "black"), (20 * math.log10(ir.max_sensitivity), "red")),
                legend=len(responses) <= 12)


def frequency_sections(analysed) -> list[str]:
    """The section: per role, its figure and its table."""
    from fmcc.schemes.function_modes.analysis.stability import mode_responses
    ir = analysed.ir
    number = lambda v: "-" if v is None else float(f"{v:.4g}")  # noqa: E731
    parts = ["<h2>Frequency responses</h2>",
             "<p>Each mode's loop as the per-mode analysis has it (docs/stability.md): L broken at the "
             "law's input, S at the plant's input, up to the Nyquist frequency. The crossover, the "
             "margins and Ms in the table are the check's.</p>"]
    for role in ir.roles:
        reports = [r for r in analysed.stability if r.role == role.name]
        responses = [(r.name, response) for r in reports for response in mode_responses(ir, r)]
        parts.append(f"<h3>role {e(role.name)}</h3>")
        parts.append(png_of(lambda path, role=role.name, responses=responses: _bode(ir, role, responses, path)))
        parts.append(table(["function", "situation", "crossover (Hz)", "gain margin (dB)", "phase margin (deg)",
                            "Ms"],
                           [[r.name, name, number(s.crossover_hz), number(s.gain_margin_db),
                             number(s.phase_margin_deg), number(s.sensitivity_peak)]
                            for r in reports for name, s in r.situations.items()]))
    return parts


def _interference_figure(ir, on, off, path: str) -> None:
    """The peak matrices (DOB on, off) and the worst ratio against frequency."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = [ir.functions[f].name for f in on.functions]
    N = len(names)
    fig, axes = plt.subplots(1, 3, figsize=(14, 5.2 + 0.06 * N), layout="constrained",
                             gridspec_kw={"width_ratios": [1, 1, 1.3]})
    worst = {}
    for ax, found, label in ((axes[0], on, "DOB on"), (axes[1], off, "DOB off")):
        off_diagonal = found.off_diagonal()
        peaks = np.nanmax(off_diagonal, axis=0) if N > 1 else np.zeros((1, 1))
        with np.errstate(divide="ignore"):
            image = ax.imshow(np.log10(np.where(peaks > 0, peaks, np.nan)), cmap="viridis", vmin=-4, vmax=1)
        ax.set_xticks(range(N), names, rotation=90, fontsize=6)
        ax.set_yticks(range(N), names if ax is axes[0] else [], fontsize=6)
        ax.set_xlabel("input j (acceleration reference)", fontsize=8)
        ax.set_title(f"{label}: log10 peak |G_ij/G_ii|", fontsize=9)
        worst[label] = np.nanmax(off_diagonal.reshape(len(found.omega), -1), axis=1) if N > 1 else None
    axes[0].set_ylabel("output i (mode position)", fontsize=8)
    fig.colorbar(image, ax=axes[:2], shrink=0.8)
    for label, ls in (("DOB on", "-"), ("DOB off", "--")):
        if worst[label] is not None:
            axes[2].loglog(on.omega / (2 * math.pi), worst[label], ls=ls, color="C0", label=label)
    axes[2].set_xlabel("frequency (Hz), up to half Nyquist")
    axes[2].set_ylabel("largest |G_ij/G_ii|, i ≠ j")
    axes[2].grid(alpha=0.3, which="both")
    axes[2].legend(fontsize=8)
    fig.suptitle(f"{ir.name}, role {ir.roles[on.role].name}: modal interference at the rest point", fontsize=10)
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


def interference_sections(analysed) -> list[str]:
    """Per role interval with a stable rest point, its figure and the peaks."""
    ir = analysed.ir
    on, off = analysed.interference(True), analysed.interference(False)
    if not on:
        return []
    number = lambda v: "-" if v is None else float(f"{v:.4g}")  # noqa: E731
    parts = ["<h3>Modal interference</h3>",
             "<p>The whole loop linearised at each role's rest point (docs/stability.md, \"Modal "
             "interference\"): input j an acceleration added to function j's command, output i mode "
             "i's position, every law closed; |G_ij/G_ii| is mode i's response to mode j's acceleration "
             "reference against its response to its own. With the DOB on and off, up to half the "
             "Nyquist frequency.</p>"]
    rows = []
    for a, b in zip(on, off):
        parts.append(png_of(lambda path, a=a, b=b: _interference_figure(ir, a, b, path)))
        for found, label in ((a, "on"), (b, "off")):
            peak = found.peak()
            rows.append([ir.roles[a.role].name, label] + (["-"] * 4 if peak is None else [
                number(peak[0]), number(peak[1]), ir.functions[found.functions[peak[3]]].name,
                ir.functions[found.functions[peak[2]]].name]))
    parts.append(table(["role", "DOB", "peak |G_ij/G_ii| (modes of one unit)", "at (Hz)", "input j", "output i"],
                       rows))
    return parts
