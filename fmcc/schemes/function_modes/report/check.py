"""What ``fmcc check`` prints: one dict (the JSON of DESIGN.md) and its text form.

The text is made from the dict alone, and this module imports the analysis
only inside :func:`check_report`: a check answered from the cache
(fmcc.engine) prints without loading SymPy, CasADi or SciPy.
"""

from __future__ import annotations


def _file_line(source: str) -> str:
    """A URDF source FILE:LINE as the text report shows it: the file's name
    only (the JSON keeps the whole path)."""
    return source.replace("\\", "/").rsplit("/", 1)[-1]

def _number(value: float) -> float:
    value = float(value)
    return 0.0 if abs(value) < 1e-15 else round(value, 12)


def _stability(report) -> dict:
    """A mode's entry: its least favourable situation's figures, flat (the
    keys of the issue's JSON), and every situation's."""
    situation, worst = report.worst
    return {"ok": report.ok, "situation": situation, **worst.as_dict(),
            "inertia": _number(report.inertia),
            "contact_stiffness": None if report.stiffness is None else _number(report.stiffness),
            "force_gain": _number(report.force_gain),
            "situations": {name: s.as_dict() for name, s in report.situations.items()}}


def _sampling(analysed) -> dict:
    """The sample time, the Nyquist frequency, the filters' cutoffs against
    it, the thresholds, and the located lines of every failing mode."""
    import math

    from fmcc.schemes.function_modes.analysis.verdicts import located_stability_errors
    ir, o = analysed.ir, analysed.ir.observers
    nyquist = 0.5 / ir.sample_time
    cutoffs = {"velocity": o.G_v, "disturbance": o.G_dis, "reaction_force": o.G_f}
    return {"sample_time": ir.sample_time, "nyquist_hz": _number(nyquist),
            "cutoffs_hz": {k: _number(v / (2 * math.pi)) for k, v in cutoffs.items()},
            "above_nyquist": [k for k, v in cutoffs.items() if v / (2 * math.pi) > nyquist],
            "min_gain_margin_db": ir.min_gain_margin_db,
            "min_phase_margin_deg": ir.min_phase_margin_deg,
            "max_sensitivity": ir.max_sensitivity,
            "closed_loop": [loop.as_json(ir) for loop in analysed.closed_loops],
            "robustness": [r.as_json(ir) for r in analysed.robustness],
            "path_loops": [loop.as_json(ir) for loop in analysed.path_loops],
            "path_modes": [modes.as_json() for modes in analysed.path_modes],
            "errors": located_stability_errors(analysed)}


def _held(ir, exceptions) -> dict:
    """``{"held_by": {velocity limit: position limit}}`` for the velocity
    limits of a set engaged with the position limit on their joint, which
    share its slot (its hold implies theirs); empty where there are none."""
    index = {l.name: l for l in ir.limits}
    held = {name: ir.limits[index[name].held_by].name for name in exceptions
            if index[name].held_by >= 0 and ir.limits[index[name].held_by].name in exceptions}
    return {"held_by": held} if held else {}


def _path(along, ir) -> dict:
    """A role's σ_min along the scenario's path (analysis/path.py)."""
    worst = along.worst
    return {"samples": along.samples, "solved": along.solved,
            "sigma_min": None if along.sigma_min is None else _number(along.sigma_min),
            "worst_time": None if worst is None else _number(worst.time),
            "worst_q_r": None if worst is None else [_number(v) for v in worst.q_r],
            "worst_configuration": None if worst is None else [_number(v) for v in worst.q_v],
            "threshold": ir.min_sigma,
            "ok": along.sigma_min is None or along.sigma_min >= ir.min_sigma}


def _short(value: float) -> float:
    """6 significant digits: a figure of a linearisation's frequency
    response, whose last bits differ across BLAS kernels (as RoleLoop's)."""
    return float(f"{float(value):.6g}")


def _interference(analysed, role: int) -> dict:
    """A role's largest modal interference |G_ij/G_ii| between modes of one
    unit up to half the Nyquist frequency (analysis/interference.py), over
    its scenario intervals; None where no two of its modes share a unit or
    it has no stable rest point."""
    ir = analysed.ir
    peaks = [(found.peak(), found) for found in analysed.interference() if found.role == role]
    peaks = [(p, found) for p, found in peaks if p is not None]
    if not peaks:
        return {"interference_peak": None, "interference_peak_hz": None, "interference_pair": None}
    (value, hz, i, j), found = max(peaks, key=lambda pair: pair[0][0])
    return {"interference_peak": _short(value), "interference_peak_hz": _short(hz),
            "interference_pair": {"output": ir.functions[found.functions[i]].name,
                                  "input": ir.functions[found.functions[j]].name}}


def _answer(answer) -> dict:
    return {"role": answer.role, "limits": list(answer.exceptions), "displaced": list(answer.displaced),
            "t": _number(answer.time), "q_v": [_number(v) for v in answer.q_v]}


def _path_agreement(analysed) -> dict:
    """The run-time exception procedure against the table along the path."""
    agreement = analysed.path_agreement
    return {"samples": agreement.samples, "entries_checked": agreement.checked, "mismatches": len(agreement.mismatches),
            "mismatched": [_answer(a) for a in agreement.mismatches],
            "changes": [{**_answer(a), "from": list(before), "to": list(a.displaced)}
                        for before, a in agreement.changes]}


def check_report(analysed) -> dict:
    """The machine-readable check result (keys fixed by DESIGN.md)."""
    from fmcc.schemes.function_modes.analysis.verdicts import (located_agreement_errors,
                                                              located_path_loop_errors,
                                                              located_path_mode_errors,
                                                              located_sigma_errors,
                                                              located_uncertainty_errors)
    ir = analysed.ir
    modes = {(r.role, r.name): _stability(r) for r in analysed.stability}
    q_r = ir.nominal_q_r
    T_L = analysed.nominal["T_L"].reshape(len(ir.limits), ir.M)
    roles = []
    along = analysed.path_sigma or [None] * len(ir.roles)
    for index, (report, role, space, path) in enumerate(zip(analysed.ranks, ir.roles, analysed.workspace, along)):
        roles.append({
            "name": role.name, "rank": report.rank, "rank_ok": report.rank_ok,
            "exact": report.exact, "sigma_min": _number(report.sigma_min),
            "workspace": {"samples": space.samples, "worst_sigma_min": _number(space.worst_sigma_min),
                          "worst_q_v": [_number(v) for v in space.worst_q_v],
                          "threshold": ir.min_sigma,
                          "ok": report.exact or space.worst_sigma_min >= ir.min_sigma},
            "path": None if path is None else _path(path, ir) | ({"ok": True} if report.exact else {}),
            "functions": [{"name": ir.functions[f].name, "kind": ir.functions[f].kind,
                           "priority": p, "row": [_number(v) for v in row],
                           "gains": {k: _number(v) for k, v in analysed.tuning.gains[f]},
                           "bandwidth": None if ir.functions[f].bandwidth is None
                           else dict(ir.functions[f].bandwidth),
                           "stability": modes[role.name, ir.functions[f].name]}
                          for f, p, row in zip(role.functions, role.priorities, report.rows)],
            **_interference(analysed, index),
        })
    return {
        "spec": ir.name,
        "M": ir.M,
        "N": ir.M,
        "layers": {"r": list(ir.r_names), "v": list(ir.v_names), "a": list(ir.a_names),
                   "f": [ir.functions[f].name for f in ir.roles[0].functions]},
        "q": [_number(v) for v in q_r],
        "limited": [ir.v_names[l.target_index] for l in ir.limits if l.kind == "virtual_position"],
        "motors": [{"name": m.name, "current_limit": m.current_limit,
                    **({"current_source": m.current_source} if m.current_source else {})}
                   for m in ir.motors],
        "roles": roles,
        "limits": [{"name": l.name, "kind": l.kind, "target": l.target, "priority": l.priority,
                    "lower": l.lower, "upper": l.upper, "row": [_number(v) for v in T_L[l.index]],
                    "stability": modes[None, l.name], **({"source": l.source} if l.source else {}),
                    **({"held_by": ir.limits[l.held_by].name} if l.held_by >= 0 else {})}
                   for l in ir.limits],
        "fallbacks": [{"role": e.role, "exceptions": list(e.exceptions),
                       "displaced": list(e.displaced), "rank_ok": e.rank_ok, "exact": e.exact,
                       "failed": e.failed,
                       "alternatives": [{"displaced": list(answer), "q_v": [_number(v) for v in q_v]}
                                        for answer, q_v in e.alternatives],
                       "kept": [ir.functions[f].name for f in
                                next(r for r in ir.roles if r.name == e.role).functions
                                if ir.functions[f].name not in e.displaced],
                       **_held(ir, e.exceptions)}
                      for e in analysed.fallbacks],
        "path_agreement": _path_agreement(analysed),
        "stability": _sampling(analysed),
        "verdict_errors": (located_sigma_errors(analysed) + located_agreement_errors(analysed)
                           + located_path_mode_errors(analysed) + located_path_loop_errors(analysed)
                           + located_uncertainty_errors(analysed)),
    }


def _path_modes_text(modes: dict) -> str:
    """The failing modes of a role's path, or its least phase margin."""
    bad = [m for m in modes["modes"] if not m["ok"]]
    if bad:
        return "; ".join(f"{m['function']} fails at t = {m['t']:.4g} s" for m in bad)
    margins = [m for m in modes["modes"] if m["phase_margin_deg"] is not None]
    if not margins:
        return "all pass"
    least = min(margins, key=lambda m: m["phase_margin_deg"])
    peak = f", Ms {least['sensitivity_peak']:.3g}" if least["sensitivity_peak"] is not None else ""
    return (f"all pass; least phase margin {least['phase_margin_deg']:.3g} deg ({least['function']}, "
            f"t = {least['t']:.4g} s{peak})")


#: changes of a fallback's answer along the path the text shows (the JSON has all)
CHANGES_SHOWN = 10


def _row(values) -> str:
    """A row of fTr in the text: entries below 1e-9 of the row's largest are
    rounding (a tool's -1e-11 where its axis is exactly vertical) and print
    as 0; the JSON keeps them."""
    largest = max((abs(v) for v in values), default=0.0)
    return "[" + ", ".join("0" if abs(v) <= 1e-9 * largest else f"{v:g}" for v in values) + "]"


def _figure(value, unit: str) -> str:
    return "-" if value is None else f"{value:.3g}{unit}"


def _mode_line(name: str, kind: str, s: dict) -> str:
    verdict = "ok" if s["ok"] else ("UNSTABLE" if not s["stable"] else "SHORT OF MARGINS")
    where = "" if s["situation"] == "free" else f" (contact {s['contact_stiffness']:.3g})"
    return (f"    {name:<18} {kind:<16} {_figure(s['bandwidth_hz'], ' Hz'):>10} "
            f"{_figure(s['gain_margin_db'], ' dB'):>9} {_figure(s['phase_margin_deg'], ' deg'):>9} "
            f"{_figure(s['damping'], ''):>6} {_figure(s['sensitivity_peak'], ''):>6}  {verdict}{where}")


def stability_text(report: dict) -> list[str]:
    """The per-mode table: bandwidth, margins, least damping, verdict."""
    sampling = report["stability"]
    cutoffs = ", ".join(f"{k} {v:.4g} Hz" for k, v in sampling["cutoffs_hz"].items())
    above = (f"; above Nyquist: {', '.join(sampling['above_nyquist'])}" if sampling["above_nyquist"]
             else "")
    lines = [f"mode loops at sample_time {sampling['sample_time']:g} s (Nyquist "
             f"{sampling['nyquist_hz']:.4g} Hz; cutoffs {cutoffs}{above}; required "
             f"{sampling['min_gain_margin_db']:g} dB, {sampling['min_phase_margin_deg']:g} deg, "
             f"Ms at most {sampling['max_sensitivity']:g}; Ms: the loop broken at the plant's input):",
             f"    {'function':<18} {'kind':<16} {'bandwidth':>10} {'gain m.':>9} {'phase m.':>9} "
             f"{'zeta':>6} {'Ms':>6}  verdict (least favourable situation)"]
    for role in report["roles"]:
        lines.append(f"  role {role['name']}:")
        lines += [_mode_line(f["name"], f["kind"], f["stability"]) for f in role["functions"]]
    if report["limits"]:
        lines.append("  limits' hold controllers:")
        lines += [_mode_line(l["name"], l["kind"], l["stability"]) for l in report["limits"]]
    if sampling["path_modes"]:
        lines.append("  modes along each role's scenario path (the least favourable sample of each function):")
        for modes in sampling["path_modes"]:
            lines.append(f"    {modes['role']:<18} {modes['samples']} samples: {_path_modes_text(modes)}")
    if sampling["closed_loop"]:
        lines.append("  whole closed loop per role of the scenario, linearised at its rest point:")
        for loop in sampling["closed_loop"]:
            where = f"t = {loop['rest_point']['time']:g} s"
            lines.append(f"    {loop['role']:<18} {where:<16} {loop_verdict(loop)}")
    if sampling["path_loops"]:
        lines.append("  whole closed loop where each role's scenario path goes farthest from its rest point:")
        for loop in sampling["path_loops"]:
            where = f"t = {loop['rest_point']['time']:g} s"
            lines.append(f"    {loop['role']:<18} {where:<16} {loop_verdict(loop)}")
    peaks = [role for role in report["roles"] if role.get("interference_peak") is not None]
    if peaks:
        lines.append("  modal interference of each role's whole loop at its rest point (the largest "
                     "|G_ij/G_ii| between modes of one unit, up to half the Nyquist frequency):")
        for role in peaks:
            pair = role["interference_pair"]
            lines.append(f"    {role['name']:<18} {role['interference_peak']:.3g} at "
                         f"{role['interference_peak_hz']:.3g} Hz ({pair['input']} on {pair['output']})")
    if sampling["robustness"]:
        lines.append("  robustness of each role's whole loop at its rest point (true/nominal ratios, "
                     "uniform over the motors, that keep it stable):")
        for r in sampling["robustness"]:
            lines.append(f"    {r['role']:<18} {robustness_text(r)}")
        if any(r["motor_inputs"] for r in sampling["robustness"]):
            lines.append("  margins of each role's whole loop at the motors' currents (Ms, PM: one motor's loop "
                         "broken, the others closed; sigma: all motors at once):")
            for r in sampling["robustness"]:
                if r["motor_inputs"]:
                    lines.append(f"    {r['role']:<18} {inputs_text(r['motor_inputs'])}")
    by_bandwidth = {f["name"]: f for role in report["roles"] for f in role["functions"] if f["bandwidth"]}
    if by_bandwidth:
        lines.append("  gains computed from bandwidth:")
        for name, f in by_bandwidth.items():
            asked = ", ".join(f"{k} {v:g}" for k, v in f["bandwidth"].items())
            gains = ", ".join(f"{k} = {v:.6g}" for k, v in f["gains"].items())
            lines.append(f"    {name:<18} {asked}: {gains}")
    return lines


def loop_verdict(loop: dict) -> str:
    """A whole loop's verdict in the text (its RoleLoop.as_json)."""
    rest = loop["rest_point"]
    if not rest["solved"]:
        return "no rest point found: not checked"
    if rest["beyond_limits"]:
        return f"rests beyond {', '.join(rest['beyond_limits'])}: not checked"
    if loop["stable"]:
        decay = ("" if loop["slowest_decay"] is None else
                 f"slowest decay {loop['slowest_decay']:.3g}/s at {loop['slowest_decay_hz']:.3g} Hz, ")
        return f"{loop['states']} states, {decay}{loop['neutral_poles']} neutral  ok" + _jitter_text(loop)
    return (f"{loop['states']} states, grows {loop['growth_rate']:.3g}/s at {loop['frequency_hz']:.3g} Hz  UNSTABLE"
            + (f" (stable up to sample_time {loop['largest_sample_time']:.3g} s)"
               if loop["largest_sample_time"] else ""))


def _jitter_text(loop: dict) -> str:
    """A jittered link's sufficient test (analysis/link_jitter.py) in words."""
    proven = loop.get("link_jitter_proven")
    if proven is None:
        return ""
    gain = loop["link_jitter_gain"]
    if gain is None:
        return "; the link's varying delay: not proven (the loop at the shortest delay does not decay)"
    verdict = "every sequence of delays proven stable" if proven else "not proven for a delay that varies"
    return f"; the link's varying delay: small-gain figure {gain:.3g} ({verdict})"


def robustness_text(r: dict) -> str:
    """One role's robustness intervals (analysis/robustness.py) in words."""
    def interval(pair, what):
        if pair is None:
            return f"{what} unstable at its nominal value"
        low = "below 0.1" if pair[0] is None else f"{pair[0]:.3g}"
        high = "above 10" if pair[1] is None else f"{pair[1]:.3g}"
        return f"{what} x[{low}, {high}]"
    plant = r["plant_inertia_ratio"]
    plant_text = f"{plant[0]:.3g}" if plant[0] == plant[1] else f"{plant[0]:.3g} to {plant[1]:.3g}"
    if r["delay_margin_s"] is None:
        delay = f"delay margin above {r['delay_searched_samples']:g} samples"
    elif r["delay_margin_s"] == 0:
        delay = "unstable without delay"
    else:
        delay = f"delay margin {1e3 * r['delay_margin_s']:.3g} ms ({r['delay_margin_samples']:.3g} samples)"
    torque = r["plant_torque_constant_ratio"]
    torque_text = "" if torque == [1.0, 1.0] else (
        f" (the simulated plant: x{torque[0]:.3g})" if torque[0] == torque[1]
        else f" (the simulated plant: x{torque[0]:.3g} to {torque[1]:.3g})")
    return (f"{interval(r['inertia_ratio'], 'rotor inertia')} (the simulated plant: x{plant_text}), "
            f"{interval(r['torque_constant_ratio'], 'torque constant')}{torque_text}, {delay}")


def inputs_text(m: dict) -> str:
    """One role's margins at the motor currents (analysis/margins.py) in words."""
    worst = next(x for x in m["motors"] if x["motor"] == m["sensitivity_peak_motor"])
    pm = "-" if worst["phase_margin_deg"] is None else f"{worst['phase_margin_deg']:.3g} deg"
    delays = [x["delay_margin_s"] for x in m["motors"] if x["delay_margin_s"] is not None]
    delay = f", delay margin {1e3 * min(delays):.3g} ms" if delays else ""
    gains = m["disk_gain_range"]
    high = "any" if gains[1] is None else f"{gains[1]:.3g}"
    return (f"Ms {worst['sensitivity_peak']:.3g} at {worst['sensitivity_peak_hz']:.3g} Hz ({worst['motor']}, "
            f"PM {pm}{delay}); sigma(S) {m['singular_sensitivity_peak']:.3g} at "
            f"{m['singular_sensitivity_peak_hz']:.3g} Hz: every current together may be off by "
            f"x[{gains[0]:.3g}, {high}] or {m['disk_phase_margin_deg']:.3g} deg")


def singular_zeros(block: dict) -> str:
    """Where one block of the check's ``singular_set`` loses rank, in words:
    its factors' zeros; a block too large to expand (its determinant
    ``None``) or one whose determinant has no factor that vanishes says so
    (the text and the report page alike)."""
    if block["factors"]:
        return " or ".join(f"{f} = 0" for f in block["factors"])
    if block["determinant"] is None:
        return "not expanded (block too large)"
    return f"nowhere (det = {block['determinant']})"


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
                         f"{verdict}) at {where or 'the nominal configuration (no joint has a position limit)'}")
        path = role.get("path")
        if path and path["samples"] and not role["exact"]:
            if path["sigma_min"] is None:
                lines.append(f"  sigma_min along the scenario's path: none of its {path['samples']} samples solved")
            else:
                where = ", ".join(f"{n}={v:.3g}" for n, v in zip(report["layers"]["v"], path["worst_configuration"]))
                verdict = "ok" if path["ok"] else "TOO CLOSE TO THE SINGULAR SET"
                lines.append(f"  worst sigma_min along the scenario's path ({path['solved']} of "
                             f"{path['samples']} samples solved): {path['sigma_min']:.4g} (threshold "
                             f"{path['threshold']:g}, {verdict}) at t = {path['worst_time']:g} s, {where}")
        for f in role["functions"]:
            lines.append(f"  {f['priority']:>3}  {f['name']:<16} {f['kind']:<16} fTr row {_row(f['row'])}")
    singular = report.get("singular_set", [])
    if singular:
        lines.append("singular set of fTr (where a block of aTv loses rank):")
        for block in singular:
            lines.append(f"  {', '.join(block['coordinates'])}: {singular_zeros(block)}")
    if report["limits"]:
        lines.append("performance limits (above every task function):")
        for l in report["limits"]:
            lines.append(f"  {l['priority']:>3}  {l['name']:<16} {l['kind']:<16} {l['target']} in "
                         f"[{l['lower']:g}, {l['upper']:g}]  row {_row(l['row'])}"
                         + (f"  from {_file_line(l['source'])}" if "source" in l else ""))
    from_urdf = [m for m in report["motors"] if "current_source" in m]
    if from_urdf:
        lines.append("current limits from the URDF's efforts (through the torque constant):")
        lines += [f"  {m['name']:<16} {m['current_limit']:.4g} A  from {_file_line(m['current_source'])}"
                  for m in from_urdf]
    if report["fallbacks"]:
        lines.append("priority fallbacks (Section III-C):")
        for e in report["fallbacks"]:
            exceptions = " + ".join(e["exceptions"])
            if e["rank_ok"]:
                held = e.get("held_by", {})
                moves = ", ".join(f"{x} is held by {held[x]}'s hold" if x in held else f"{x} halts '{d}'"
                                  for x, d in zip(e["exceptions"], e["displaced"]))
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
        agreement = report["path_agreement"]
        if agreement["samples"]:
            lines.append(f"  along the scenario's path ({agreement['samples']} samples): the run-time procedure "
                         f"against the table, {agreement['entries_checked']} entries checked, "
                         f"{agreement['mismatches']} mismatches; {len(agreement['changes'])} change(s) of answer")
            for change in agreement["changes"][:CHANGES_SHOWN]:
                before = ", ".join(repr(d) for d in change["from"]) or "no room"
                after = ", ".join(repr(d) for d in change["to"]) or "no room"
                where = ", ".join(f"{n}={v:.3g}" for n, v in zip(report["layers"]["v"], change["q_v"]))
                lines.append(f"      {change['role']}: {' + '.join(change['limits'])} halts {after} instead of "
                             f"{before} from t = {change['t']:g} s, at {where}")
            if len(agreement["changes"]) > CHANGES_SHOWN:
                lines.append(f"      ... and {len(agreement['changes']) - CHANGES_SHOWN} more (--json lists them)")
    lines += stability_text(report)
    return "\n".join(lines)
