"""``fmcc report``'s "Frequency responses" (issue 31): each mode's loop L
and sensitivity S are the ones the check's margins are read from, so the
curves and the check's numbers cannot disagree."""

from __future__ import annotations

import numpy as np
import pytest

from fmcc.schemes.function_modes.analysis.stability import gain_crossings, mode_responses


@pytest.mark.parametrize("name", ["two_robot_1d", "bilateral_1d"])
def test_the_curves_give_the_checks_margins(analysed_spec, name):
    analysed = analysed_spec(name)
    ir = analysed.ir
    compared = 0
    for report in analysed.stability:
        for response in mode_responses(ir, report):
            s = report.situations[response.situation]
            found = gain_crossings(response.L, response.omega)
            if s.phase_margin_deg is None:
                assert not found
            else:
                assert min(pm for pm, _ in found) == pytest.approx(s.phase_margin_deg, abs=1e-9)
            if s.sensitivity_peak is not None:
                assert np.max(np.abs(response.S)) == pytest.approx(s.sensitivity_peak, rel=1e-12)
            compared += 1
    # every function of every role, every situation (the force loop twice: free, contact)
    assert compared == sum(len(r.situations) for r in analysed.stability) > 0


def test_the_report_has_a_figure_and_a_table_per_role(analysed_spec):
    from fmcc.schemes.function_modes.report.frequency import frequency_sections
    analysed = analysed_spec("bilateral_1d")
    html = "".join(frequency_sections(analysed))
    assert html.startswith("<h2>Frequency responses</h2>")
    assert html.count('src="data:image/png;base64,') == len(analysed.ir.roles)
    # the force function's two situations and the position function's one
    assert html.count("<td>teleop_force_x_m</td>") == 2 and html.count("<td>teleop_position_x_m</td>") == 1
