"""``fmcc simulate --engine both``: the generated C's run against the NumPy
reference's, figure by figure and column by column of the trajectory.

Both engines integrate the same plant (one CasADi function, generated as C
for the harness and called from Python for the reference) with the same
controller arithmetic, so they differ by rounding: the order of floating-point
operations differs (CasADi's C against NumPy), and a difference of an ulp
at a discrete event (a limit engaging, a current saturating) can move that
event by a sample. The tolerances below are for that and no more; they are
measured in docs/engines.md.
"""

from __future__ import annotations

import math

import numpy as np

#: a figure: |c - reference| <= FIGURE_RTOL * max(|c|, |reference|) + FIGURE_ATOL
FIGURE_RTOL = 1e-6
FIGURE_ATOL = 1e-9
#: a trajectory column: max |c - reference| <= TRAJECTORY_RTOL * the column's
#: largest magnitude + TRAJECTORY_ATOL
TRAJECTORY_RTOL = 1e-6
TRAJECTORY_ATOL = 1e-9


def _leaves(value, path=""):
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _leaves(item, f"{path}.{key}" if path else str(key))
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            yield from _leaves(item, f"{path}[{i}]")
    else:
        yield path, value


def compare_figures(c: dict, reference: dict) -> list[dict]:
    """One row per leaf of the figures: the two values, their difference and
    its tolerance (a number), or equality (anything else)."""
    rows, theirs = [], dict(_leaves(reference))
    ours = dict(_leaves(c))
    for path in list(ours) + [p for p in theirs if p not in ours]:
        a, b = ours.get(path), theirs.get(path)
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (a, b))
        if numeric and math.isfinite(a) and math.isfinite(b):
            difference = abs(a - b)
            tolerance = FIGURE_RTOL * max(abs(a), abs(b)) + FIGURE_ATOL
            rows.append({"figure": path, "c": a, "reference": b, "difference": difference,
                         "tolerance": tolerance, "agree": difference <= tolerance})
        else:
            rows.append({"figure": path, "c": a, "reference": b, "difference": None,
                         "tolerance": "equal", "agree": a == b})
    return rows


def compare_trajectories(columns: list[str], c: np.ndarray, reference: np.ndarray) -> list[dict]:
    """One row per column: the largest difference over the run and its
    tolerance; runs of different lengths disagree outright."""
    if c.shape != reference.shape:
        return [{"column": "(shape)", "difference": None, "tolerance": f"{reference.shape}",
                 "agree": False}]
    rows = []
    for j, name in enumerate(columns):
        difference = float(np.max(np.abs(c[:, j] - reference[:, j]))) if len(c) else 0.0
        tolerance = TRAJECTORY_RTOL * float(np.max(np.abs(reference[:, j]), initial=0.0)) + TRAJECTORY_ATOL
        rows.append({"column": name, "difference": difference, "tolerance": tolerance,
                     "agree": bool(difference <= tolerance)})
    return rows


def compare_runs(c_run, reference_run) -> dict:
    """The JSON of ``--engine both``."""
    figures = compare_figures(c_run.figures, reference_run.figures)
    trajectory = compare_trajectories(c_run.columns, np.asarray(c_run.table, float),
                                      np.asarray(reference_run.table, float))
    return {"agree": all(r["agree"] for r in figures + trajectory), "figures": figures,
            "trajectory": trajectory, "c": c_run.figures, "reference": reference_run.figures}


def comparison_text(result: dict) -> str:
    lines = [f"engines agree: {result['agree']}"]
    for kind, key in (("figures", "figure"), ("trajectory", "column")):
        numeric = [r for r in result[kind] if r["difference"] is not None]
        if numeric:
            top = max(numeric, key=lambda r: r["difference"] / r["tolerance"])
            lines.append(f"  {kind}: {len(result[kind])} compared; closest to its tolerance "
                         f"{top[key]}: difference {top['difference']:.3g}, tolerance {top['tolerance']:.3g}")
        for row in (r for r in result[kind] if not r["agree"]):
            lines.append(f"  DISAGREE {row[key]}: difference {row['difference']}, tolerance {row['tolerance']}")
    return "\n".join(lines)
