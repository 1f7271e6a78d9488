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


def _sections(text: str) -> list[str]:
    import re
    return re.findall(r"<h2>([^<]*)</h2>", text)


def test_the_report_opens_with_a_summary_of_every_verdict(tmp_path):
    """Issue 31: the summary is the first section and the run's plots follow
    it; it has a row a verdict, each with the check's or the run's figure;
    the large tables are folded (<details>), their rows still in the page."""
    page = tmp_path / "report.html"
    assert run_in_process("report", ROOT / "specs" / "two_robot_1d.yaml", "-o", page).returncode == 0
    text = page.read_text()
    order = _sections(text)
    assert order[0] == "Summary" and order[1] == "Spec" and "Stability and robustness (docs/stability.md)" in order
    summary = text[text.index("<h2>Summary</h2>"):text.index("<h2>Spec</h2>")]
    for row in ("rank (eq. 9)", "mode loops", "whole loop at rest", "robustness, carry", "modal interference",
                "fallbacks (Section III-C)", "scenario checks", "limit drives (make test)"):
        assert f"<td>{row}</td>" in summary, row
    assert "least phase margin 48°" in summary and "3 passed, 0 failed" in summary
    assert 'class="bad"' not in summary
    # the run's two plots between the summary and the spec
    assert summary.count('src="data:image/png;base64,') == 2
    fallbacks = text[text.index("<h2>Fallback table (Section III-C)</h2>"):]
    assert fallbacks.index("<details><summary>1 entry, 0 without room</summary>") < fallbacks.index("<table>")


def test_a_failing_verdict_is_marked_in_the_summary(tmp_path):
    """A check that fails in the run is FAILS in red in the summary (a
    tolerance on two_robot_1d's grasp that the run does not keep)."""
    spec = tmp_path / "tight.yaml"
    text = (ROOT / "specs" / "two_robot_1d.yaml").read_text()
    assert "start: 0.4, tolerance: 3.0}" in text
    spec.write_text(text.replace("start: 0.4, tolerance: 3.0}", "start: 0.4, tolerance: 1.0e-6}"))
    page = tmp_path / "report.html"
    assert run_in_process("report", spec, "-o", page).returncode == 0
    summary = page.read_text().split("<h2>Spec</h2>")[0]
    row = summary[summary.index("<td>scenario checks</td>"):]
    assert row.split("</tr>")[0].endswith('<td><span class="bad">FAILS</span></td>')


@pytest.mark.slow   # grasp18's report (its analysis and the run) and a browser
def test_grasp18s_report_first_screen_in_chromium(tmp_path):
    """Issue 31: grasp18's report opened in headless Chromium (Debian's
    chromium, installed by .ci/run): a screenshot of its first screen, the
    summary and the run's plots, 1280 × 900, not blank. The page works without
    a network: Chromium runs with it cut off."""
    import shutil
    import subprocess

    import numpy as np
    from conftest import require_tool
    require_tool("chromium")
    page = tmp_path / "report.html"
    assert run_in_process("report", ROOT / "specs" / "grasp18.yaml", "-o", page).returncode == 0
    assert _sections(page.read_text())[0] == "Summary"
    shot = tmp_path / "first_screen.png"
    subprocess.run([shutil.which("chromium"), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                    "--proxy-server=127.0.0.1:9", "--window-size=1280,900", f"--screenshot={shot}",
                    page.as_uri()], check=True, capture_output=True, timeout=120)
    import matplotlib.image
    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[:2] == (900, 1280)
    # text and a plot: many distinct shades, and dark pixels (text) on the light page
    grey = pixels[..., :3].mean(axis=2)
    assert len(np.unique(np.round(grey, 2))) > 20 and (grey < 0.3).mean() > 0.005
