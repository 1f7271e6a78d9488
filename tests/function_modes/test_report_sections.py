"""``fmcc report``'s function-scheme sections (issue 28): the singular set
says where each block of aTv loses rank (never ``None``), and the page
holds the limit drives of ``make test`` beside the scenario."""

from __future__ import annotations

import pytest

from conftest import ROOT, run_in_process
from fmcc.schemes.function_modes.report.check import singular_zeros


@pytest.mark.parametrize("block, words", [
    ({"factors": ["sin(q3)", "l1 + cos(q2)"], "determinant": "sin(q3)*(l1 + cos(q2))"},
     "sin(q3) = 0 or l1 + cos(q2) = 0"),
    ({"factors": [], "determinant": None}, "not expanded (block too large)"),
    ({"factors": [], "determinant": "2"}, "nowhere (det = 2)"),
], ids=["factors", "too_large", "constant"])
def test_the_singular_set_is_said_in_words(block, words):
    assert singular_zeros(block) == words


def test_the_report_holds_the_limit_drives(tmp_path):
    page = tmp_path / "report.html"
    result = run_in_process("report", ROOT / "specs" / "two_robot_1d.yaml", "-o", page)
    assert result.returncode == 0, result.stderr
    text = page.read_text()
    assert "Limit drives (make test's, the harness's --drives): 3 passed, 0 failed" in text
    assert "<td>limit B_position driven into its bound</td>" in text and ">None<" not in text
