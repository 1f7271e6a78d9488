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
"""

from __future__ import annotations

import math

import numpy as np

from fmcc.report import e, png_of, table


def _bode(ir, role: str, responses, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for k, (name, response) in enumerate(responses):
        style = dict(lw=0.9, color=f"C{k % 10}", ls="--" if response.situation == "contact" else "-",
                     label=f"{name} ({response.situation})")
        hz = response.omega / (2 * math.pi)
        axes[0].semilogx(hz, 20 * np.log10(np.abs(response.L)), **style)
        axes[1].semilogx(hz, np.degrees(np.unwrap(np.angle(response.L))), **style)
        axes[2].semilogx(hz, 20 * np.log10(np.abs(response.S)), **style)
    axes[0].axhline(0.0, color="black", lw=0.5)
    axes[1].axhline(-180.0, color="black", lw=0.5)
    axes[2].axhline(20 * math.log10(ir.max_sensitivity), color="red", lw=0.5)
    axes[0].set_ylabel("|L| (dB)")
    axes[1].set_ylabel("∠L (deg)")
    axes[2].set_ylabel("|S| (dB)")
    axes[2].set_xlabel("frequency (Hz), up to Nyquist")
    axes[0].set_title(f"{ir.name}, role {role}: L and S of each mode (dashed: in contact; red: the Ms bound)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    if len(responses) <= 12:
        axes[0].legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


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
