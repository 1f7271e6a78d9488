"""What ``fmcc check`` prints: one dict (the JSON of DESIGN.md) and its text form."""

from __future__ import annotations

def _number(value: float) -> float:
    value = float(value)
    return 0.0 if abs(value) < 1e-15 else round(value, 12)


def check_report(analysed) -> dict:
    """The machine-readable check result (keys fixed by DESIGN.md)."""
    ir = analysed.ir
    q_r = ir.nominal_q_r
    T_L = analysed.nominal["T_L"].reshape(len(ir.limits), ir.M)
    roles = []
    for report, role, space in zip(analysed.ranks, ir.roles, analysed.workspace):
        roles.append({
            "name": role.name, "rank": report.rank, "rank_ok": report.rank_ok,
            "exact": report.exact, "sigma_min": _number(report.sigma_min),
            "workspace": {"samples": space.samples, "worst_sigma_min": _number(space.worst_sigma_min),
                          "worst_q_v": [_number(v) for v in space.worst_q_v],
                          "threshold": ir.min_sigma,
                          "ok": report.exact or space.worst_sigma_min >= ir.min_sigma},
            "functions": [{"name": ir.functions[f].name, "kind": ir.functions[f].kind,
                           "priority": p, "row": [_number(v) for v in row]}
                          for f, p, row in zip(role.functions, role.priorities, report.rows)],
        })
    return {
        "spec": ir.name,
        "M": ir.M,
        "N": ir.M,
        "layers": {"r": list(ir.r_names), "v": list(ir.v_names), "a": list(ir.a_names),
                   "f": [ir.functions[f].name for f in ir.roles[0].functions]},
        "q": [_number(v) for v in q_r],
        "limited": [ir.v_names[l.target_index] for l in ir.limits if l.kind == "virtual_position"],
        "roles": roles,
        "limits": [{"name": l.name, "kind": l.kind, "target": l.target, "priority": l.priority,
                    "lower": l.lower, "upper": l.upper, "row": [_number(v) for v in T_L[l.index]]}
                   for l in ir.limits],
        "fallbacks": [{"role": e.role, "exceptions": list(e.exceptions),
                       "displaced": list(e.displaced), "rank_ok": e.rank_ok, "exact": e.exact,
                       "failed": e.failed,
                       "alternatives": [{"displaced": list(answer), "q_v": [_number(v) for v in q_v]}
                                        for answer, q_v in e.alternatives],
                       "kept": [ir.functions[f].name for f in
                                next(r for r in ir.roles if r.name == e.role).functions
                                if ir.functions[f].name not in e.displaced]}
                      for e in analysed.fallbacks],
    }


def _row(values) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def check_text(report: dict) -> str:
    """The human-readable form of :func:`check_report`."""
    lines = [f"{report['spec']}: M = {report['M']} real motors, N = {report['N']} functions per role, "
             f"{len(report['roles'])} role(s), {len(report['limits'])} limit(s)"]
    for layer in ("r", "v", "a"):
        lines.append(f"  layer {layer}: {', '.join(report['layers'][layer])}")
    lines.append(f"  nominal q_r = {_row(report['q'])}")
    for role in report["roles"]:
        verdict = "ok" if role["rank_ok"] else "FAILS eq. 9"
        how = "exact" if role["exact"] else "SVD at q"
        lines.append(f"role {role['name']}: rank {role['rank']} of M = {report['M']} ({how}), "
                     f"sigma_min {role['sigma_min']:.4g}: {verdict}")
        space = role["workspace"]
        if space["samples"] > 1 and not role["exact"]:
            where = ", ".join(f"{n}={v:.3g}" for n, v in zip(report["layers"]["v"], space["worst_q_v"])
                              if n in report["limited"])
            verdict = "ok" if space["ok"] else "TOO CLOSE TO THE SINGULAR SET"
            lines.append(f"  worst sigma_min over {space['samples']} samples of the limited joints' "
                         f"ranges: {space['worst_sigma_min']:.4g} (threshold {space['threshold']:g}, "
                         f"{verdict}) at {where}")
        for f in role["functions"]:
            lines.append(f"  {f['priority']:>3}  {f['name']:<16} {f['kind']:<16} fTr row {_row(f['row'])}")
    singular = report.get("singular_set", [])
    if singular:
        lines.append("singular set of fTr (where a block of aTv loses rank):")
        for block in singular:
            zeros = " or ".join(f"{f} = 0" for f in block["factors"]) or "not expanded (block too large)"
            lines.append(f"  {', '.join(block['coordinates'])}: {zeros}")
    if report["limits"]:
        lines.append("performance limits (above every task function):")
        for l in report["limits"]:
            lines.append(f"  {l['priority']:>3}  {l['name']:<16} {l['kind']:<16} {l['target']} in "
                         f"[{l['lower']:g}, {l['upper']:g}]  row {_row(l['row'])}")
    if report["fallbacks"]:
        lines.append("priority fallbacks (Section III-C):")
        for e in report["fallbacks"]:
            exceptions = " + ".join(e["exceptions"])
            if e["rank_ok"]:
                moves = ", ".join(f"{x} halts '{d}'" for x, d in zip(e["exceptions"], e["displaced"]))
                # every task function displaced: the limits alone hold the
                # system (both robots at their bounds, docs/design-choices.md)
                kept = f"keeps {', '.join(e['kept'])}" if e["kept"] else "keeps no task function"
                lines.append(f"  {e['role']}: {exceptions}: {moves}; {kept}")
                for alternative in e["alternatives"]:
                    where = ", ".join(f"{n}={v:.3g}" for n, v in zip(report["layers"]["v"], alternative["q_v"])
                                      if n in report["limited"])
                    what = (f"halts {', '.join(repr(d) for d in alternative['displaced'])}"
                            if alternative["displaced"] else "FINDS NO ROOM")
                    lines.append(f"      elsewhere it {what}, e.g. at {where}")
            else:
                lines.append(f"  {e['role']}: {exceptions}: no function can make room for {e['failed']}")
    return "\n".join(lines)
