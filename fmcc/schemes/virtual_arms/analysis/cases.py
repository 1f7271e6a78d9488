"""Section 3.3: which case a configuration is in, from the rank of the
concatenated Jacobian J_v (ln × m) against l·n.

- redundant: rank(J_v) = l·n — every virtual end point can reach its goal (eq. 23);
- over-constrained: rank(J_v) < l·n and l·n > m — too many virtual arms for
  the joints; the end points settle where the weighted error is least (eq. 24);
- singular: rank(J_v) < l·n although l·n ≤ m — the end points' places leave
  no joint between them (e.g. an arm on joint 1, or two on one link).

Arms in conflict are found greedily in priority order (largest wⁱ first, then
spec order): an arm whose two rows do not raise the rank of the rows kept so
far by two conflicts with those earlier arms.

The desired configuration is the θ at which E (eq. 13) is least, found by
damped Gauss–Newton from θ(0): where the closed loop with Q1 comes to rest
(eq. 22), the point of eq. 24 in the over-constrained case.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmcc.schemes.virtual_arms.reference import step as ref
from fmcc.schemes.virtual_arms.ir import VarmSystem


@dataclass(frozen=True)
class CaseReport:
    """One configuration's case (Section 3.3); ``sigma_min`` is J_v's
    (l·n)-th singular value."""
    configuration: str
    q: tuple[float, ...]
    rank: int
    rows: int
    sigma_min: float
    case: str
    #: (arm, earlier arms it conflicts with)
    conflicts: tuple[tuple[str, tuple[str, ...]], ...]


def stacked_jacobian(system: VarmSystem, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Concatenated X_v (2n) and J_v (2n × m) of eqs. 2 and 21."""
    p = ref.pose(system, theta)
    parts = [ref.jacobian(p, a.link, a.distance) for a in system.arms]
    return np.concatenate([x for x, _ in parts]), np.vstack([J for _, J in parts])


def _rank(J: np.ndarray, tolerance: float, scale: float) -> int:
    if J.size == 0:
        return 0
    sv = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(sv > tolerance * scale))


def classify(system: VarmSystem, theta, configuration: str) -> CaseReport:
    theta = np.asarray(theta, dtype=float)
    _, J = stacked_jacobian(system, theta)
    sv = np.linalg.svd(J, compute_uv=False)
    scale = max(float(sv[0]), 1e-300)
    rank = _rank(J, system.rank_tolerance, scale)
    rows = system.l * system.n
    if rank == rows:
        case = "redundant"
    elif rows > system.m:
        case = "over-constrained"
    else:
        case = "singular"
    order = sorted(range(system.n), key=lambda i: (-system.arms[i].priority, i))
    kept: list[int] = []
    conflicts = []
    for i in order:
        trial = [j for k in kept + [i] for j in (2 * k, 2 * k + 1)]
        before = _rank(J[[j for k in kept for j in (2 * k, 2 * k + 1)]], system.rank_tolerance, scale)
        if _rank(J[trial], system.rank_tolerance, scale) - before < system.l:
            conflicts.append((system.arms[i].name, tuple(system.arms[k].name for k in kept)))
        kept.append(i)
    # the rows-th singular value of J_v: zero when there are more rows than joints
    sigma_min = float(sv[rows - 1]) if rows <= len(sv) else 0.0
    return CaseReport(configuration, tuple(float(v) for v in theta), rank, rows, sigma_min, case,
                      tuple(conflicts))


def desired_configuration(system: VarmSystem, iterations: int = 500) -> np.ndarray:
    """θ minimising E = ½ Σ eᵢᵀ Wⁱ eᵢ at t = 0, by Levenberg–Marquardt from θ(0)."""
    theta = np.array(system.q0, dtype=float)
    target = ref.desired(system, 0.0).ravel()
    weights = np.concatenate([a.W for a in system.arms])
    damping = 1e-3
    for _ in range(iterations):
        x, J = stacked_jacobian(system, theta)
        e = target - x
        A = J.T @ (weights[:, None] * J)
        step = np.linalg.solve(A + damping * np.eye(system.m), J.T @ (weights * e))
        new = theta + step
        if np.sum(weights * (target - stacked_jacobian(system, new)[0]) ** 2) <= np.sum(weights * e ** 2):
            theta, damping = new, max(damping / 3, 1e-12)
            if np.linalg.norm(step) < 1e-13:
                break
        else:
            damping *= 4
    return theta


def case_reports(system: VarmSystem) -> tuple[CaseReport, CaseReport]:
    return (classify(system, system.q0, "initial"),
            classify(system, desired_configuration(system), "desired"))


def report_dict(system: VarmSystem, reports) -> dict:
    """``fmcc check --json`` for the virtual-arm scheme (DESIGN.md)."""
    return {
        "spec": system.name, "scheme": "virtual_arms", "m": system.m, "n": system.n, "l": system.l,
        "virtual_arms": [{"name": a.name, "link": a.link + 1, "distance": a.distance,
                          "priority": a.priority} for a in system.arms],
        "configurations": [{"configuration": r.configuration, "q": list(r.q), "rank": r.rank,
                            "rows": r.rows, "sigma_min": r.sigma_min, "case": r.case,
                            "conflicts": [{"arm": a, "with": list(w)} for a, w in r.conflicts]}
                           for r in reports],
    }


def report_text(report: dict) -> str:
    lines = [f"{report['spec']}: m = {report['m']} joints, n = {report['n']} virtual arms, "
             f"l·n = {report['l'] * report['n']}"]
    for c in report["configurations"]:
        lines.append(f"  {c['configuration']} configuration q = [{', '.join(f'{v:.6g}' for v in c['q'])}]: "
                     f"rank(J_v) = {c['rank']} of {c['rows']} -> {c['case']}")
        for conflict in c["conflicts"]:
            others = ", ".join(f"'{n}'" for n in conflict["with"]) or "nothing (its own rows are deficient)"
            lines.append(f"    virtual arm '{conflict['arm']}' is in conflict with {others}")
    return "\n".join(lines)
