"""``fmcc report``'s "Frequency responses" for a virtual-arm spec (issue 31):
the closed loop linearised at the run's rest point
(analysis/frequency.py), each virtual arm's end-point coordinate against its
goal: the tracking response T and the sensitivity S = 1 − T, and the
interference between the arms' goals, |G_kl / G_kk|."""

from __future__ import annotations

import math

import numpy as np

from fmcc.report import bode_figure, e, png_of, table


def _bode(system, response, path: str) -> None:
    hz = response.omega / (2 * math.pi)
    curves = [(hz, response.tracking(k), response.sensitivity(k),
               dict(lw=0.9, color=f"C{(k // 2) % 10}", ls="-" if k % 2 == 0 else "--", label=name))
              for k, name in enumerate(response.channels)]
    bode_figure(path, f"{system.name}: each end point's response to its goal (T; S = 1 − T), at the rest point",
                "frequency (Hz)", ("|T| (dB)", "∠T (deg)", "|S| (dB)"), curves, ((-3.0, "black"), None, None),
                legend=len(response.channels) <= 12)


def _interference_figure(system, response, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ratios = response.ratios()
    names = list(response.channels)
    N = len(names)
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2 + 0.06 * N), layout="constrained")
    peaks = np.nanmax(ratios, axis=0)
    with np.errstate(divide="ignore"):
        image = axes[0].imshow(np.log10(np.where(peaks > 0, peaks, np.nan)), cmap="viridis", vmin=-4, vmax=1)
    axes[0].set_xticks(range(N), names, rotation=90, fontsize=6)
    axes[0].set_yticks(range(N), names, fontsize=6)
    axes[0].set_xlabel("goal l", fontsize=8)
    axes[0].set_ylabel("end point k", fontsize=8)
    axes[0].set_title("log10 peak |G_kl/G_kk|", fontsize=9)
    fig.colorbar(image, ax=axes[0], shrink=0.8)
    axes[1].loglog(response.omega / (2 * math.pi), np.nanmax(ratios.reshape(len(response.omega), -1), axis=1))
    axes[1].set_xlabel("frequency (Hz)")
    axes[1].set_ylabel("largest |G_kl/G_kk|, k ≠ l")
    axes[1].grid(alpha=0.3, which="both")
    fig.suptitle(f"{system.name}: interference between the virtual arms' goals at the rest point", fontsize=10)
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


def bandwidth_hz(response, k: int) -> float | None:
    """Where channel k's |T| first falls below −3 dB, or None on the grid."""
    below = np.flatnonzero(np.abs(response.tracking(k)) < 10 ** (-3 / 20))
    return None if not below.size else float(response.omega[below[0]] / (2 * math.pi))


def frequency_sections(analysed, trajectory) -> list[str]:
    """The section, about the last sample of ``trajectory`` (the generated
    C's run the report shows)."""
    from fmcc.schemes.virtual_arms.analysis.frequency import rest_response
    system = analysed.system
    last = np.concatenate([trajectory.group("theta")[-1], trajectory.group("dtheta")[-1], trajectory.column("s")[-1:]])
    if not np.isfinite(last).all():
        return ["<h2>Frequency responses</h2>",
                "<p>None: the run's last state is not finite, so there is no rest point to linearise at.</p>"]
    response = rest_response(analysed.derived, trajectory)
    if not (np.isfinite(response.A).all() and np.isfinite(response.G).all()):
        return ["<h2>Frequency responses</h2>",
                "<p>None: the closed loop's linearisation at the run's last state is not finite.</p>"]
    number = lambda v: "-" if v is None else float(f"{v:.4g}")  # noqa: E731
    rest = ("at rest" if response.at_rest else
            f"<b>not at rest</b> (largest joint speed {response.speed:.3g} rad/s): a linearisation about a "
            "moving state, shown for reference")
    parts = ["<h2>Frequency responses</h2>",
             "<p>The closed loop (eqs. 4, 8–10) linearised at the run's last sample, "
             f"q = [{', '.join(f'{v:.4g}' for v in response.theta)}], {rest}, with λ held at "
             f"{response.lam:.4g} (docs/virtual-arms.md, \"Frequency responses\"). T is each end-point "
             "coordinate's response to its own goal, S = 1 − T its goal's error.</p>",
             png_of(lambda path: _bode(system, response, path))]
    rows = []
    for k, name in enumerate(response.channels):
        T, S = response.tracking(k), response.sensitivity(k)
        rows.append([name, number(float(np.abs(T[0]))), number(bandwidth_hz(response, k)),
                     number(float(np.max(np.abs(S))))])
    parts.append(table(["end point", "|T| at the lowest frequency", "bandwidth, −3 dB (Hz)", "peak |S|"], rows))
    peak = response.peak()
    if peak is not None:
        parts.append(png_of(lambda path: _interference_figure(system, response, path)))
        ratio, hz, k, l = peak
        parts.append(f"<p>Largest interference: end point {e(response.channels[k])} answers goal "
                     f"{e(response.channels[l])} {ratio:.4g} times as much as its own, at {hz:.4g} Hz.</p>")
    return parts
