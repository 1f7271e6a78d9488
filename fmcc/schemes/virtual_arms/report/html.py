"""The virtual-arm scheme's sections of ``fmcc report`` (:mod:`fmcc.report`):
the arm and its virtual arms, the case of Section 3.3 at the initial and the
desired configuration, the simulation's figures with the stick-figure
and potential plots (Figs. 3–5), and the closed loop's frequency responses
at the run's rest point (report/frequency.py)."""

from __future__ import annotations

from fmcc.report import png_of, table, verdict


def sections(analysed, check: dict) -> list[str]:
    from fmcc.schemes.virtual_arms.engines.c import c_trajectory
    from fmcc.schemes.virtual_arms.engines.plot import plot
    from fmcc.schemes.virtual_arms.engines.run import figures
    system = analysed.system
    parts = ["<h2>Spec</h2>", table(["field", "value"], [
        ["name", system.name], ["scheme", "virtual_arms"],
        ["joints m", system.m], ["virtual arms n", system.n], ["step (s)", system.step],
        ["duration (s)", system.duration]])]
    parts += ["<h3>Virtual arms</h3>", table(
        ["name", "link", "distance along it (m)", "priority weight"],
        [[a["name"], a["link"], float(a["distance"]), float(a["priority"])] for a in check["virtual_arms"]])]
    parts.append("<h2>Cases (Section 3.3)</h2>")
    parts.append(table(["configuration", "q", "rank(J_v)", "rows", "σ_min", "case", "conflicts"],
                       [[c["configuration"], ", ".join(f"{v:.4g}" for v in c["q"]), c["rank"], c["rows"],
                         float(c["sigma_min"]), c["case"],
                         "; ".join(f"{x['arm']} with {', '.join(x['with']) or 'itself'}"
                                   for x in c["conflicts"]) or "-"]
                        for c in check["configurations"]]))
    # the figures only: the generated C's run (fmcc simulate's engine)
    trajectory = c_trajectory(analysed)
    result = figures(system, analysed.cases, trajectory)
    parts.append(f"<h2>Closed-loop simulation (generated C), {result['duration']:g} s</h2>")
    parts.append(table(["virtual arm", "final end point", "end-point error (m)"],
                       [[name, ", ".join(f"{v:.6g}" for v in result["final_points"][name]), float(error)]
                        for name, error in result["end_point_errors"].items()]))
    parts.append(table(["figure", "value"], [
        ["final q", ", ".join(f"{v:.6g}" for v in result["final_q"])],
        ["H(0)", float(result["H_initial"])], ["H(end)", float(result["H_final"])],
        ["largest rise of H per step", float(result["H_largest_rise"])],
        ["tolerance", float(result["H_tolerance"])],
        ["H non-increasing (eq. 20)", verdict(result["H_nonincreasing"], "yes", "no")]]))
    parts.append(png_of(lambda path: plot(system, trajectory, path)))
    from fmcc.schemes.virtual_arms.report.frequency import frequency_sections
    parts += frequency_sections(analysed, trajectory)
    return parts
