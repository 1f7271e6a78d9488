"""Invalid virtual-arm specs: exit 2 and one located line
``FILE:LINE:COL: PATH: message`` from the same loader as the function scheme."""

from __future__ import annotations

import re

import pytest

from conftest import ROOT, run_in_process

BASE = (ROOT / "specs" / "planar3_fig3a.yaml").read_text()
ERROR_LINE = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+):(?P<col>\d+): (?P<path>\S+): (?P<msg>.+)$")

# (replace this, with that, expected path, a word of the message)
CASES = [
    ("scheme: virtual_arms", "scheme: virtual_armz", "scheme", "virtual_arms"),
    ("    W: [300.0, 100.0]", "    W: [300.0, -100.0]", "virtual_arms[0].W[1]", "greater than 0"),
    ("    B: [120.0, 160.0, 7.0]", "    B: [120.0, 160.0]", "virtual_arms[0].B", "one entry per joint"),
    ("    attach: {link: 3, fraction: 1.0}", "    attach: {link: 4}", "virtual_arms[0].attach.link",
     "does not exist"),
    ("    attach: {link: 3, fraction: 1.0}", "    attach: {joint: 2, link: 3}", "virtual_arms[0].attach",
     "exactly one"),
    ("    desired: [0.0, 1.5]", "    desired: [0.0, \"1.5 + os.system(1)\"]", "virtual_arms[0].desired[1]",
     "unexpected character"),
    ("    desired: [0.0, 1.5]", "    desired: [0.0, \"1.5 + x\"]", "virtual_arms[0].desired[1]",
     "unknown name 'x'"),
    ("  kind: none", "  kind: manipulabilty", "potential.kind", "input should be"),
    ("  epsilon: 1.0", "  epsilon: 1.0\n  colour: red", "potential.colour", "unknown key 'colour'"),
    ("gravity: 0.0", "gravity: true", "gravity", "not a boolean"),
    # potentials outside their domain, or not positive, at the initial posture (q1 = 2.967)
    ("  kind: none", "  kind: expression\n  expression: sqrt(q1 - 3.0)", "potential.expression",
     "not defined at the initial posture"),
    ("  kind: none", "  kind: expression\n  expression: acos(q2)", "potential.expression",
     "outside its domain"),
    ("  kind: none", "  kind: expression\n  expression: -5*q1*q1", "potential.expression",
     "must be positive"),
]


@pytest.mark.parametrize("old,new,path,word", CASES, ids=[c[2] + ":" + c[3] for c in CASES])
def test_invalid_varm_spec_gives_one_located_line(old, new, path, word, tmp_path):
    assert old in BASE
    text = BASE.replace(old, new, 1)
    spec = tmp_path / "broken.yaml"
    spec.write_text(text)
    line_of_change = text[:text.index(new)].count("\n") + 1 + (1 if new.startswith(("  epsilon: 1.0\n", "  kind: expression\n")) else 0)
    for command in (["check"], ["compile", "-o", str(tmp_path / "out")]):
        run = run_in_process(*command, spec)
        assert run.returncode == 2, run.stderr
        assert "Traceback" not in run.stderr
        lines = run.stderr.strip().splitlines()
        assert len(lines) == 1, run.stderr
        match = ERROR_LINE.match(lines[0])
        assert match, lines[0]
        assert match["path"].rstrip(":") == path, lines[0]
        assert word in match["msg"], lines[0]
        assert int(match["line"]) == line_of_change, lines[0]
    assert not (tmp_path / "out").exists()


def test_every_independent_mistake_gets_its_own_line(tmp_path):
    """Mistakes of the resolve stage in different fields (an attachment, B,
    the initial posture) are all reported, in file order, each located."""
    changes = [("    attach: {link: 3, fraction: 1.0}", "    attach: {link: 4, fraction: 1.0}",
                "virtual_arms[0].attach.link", "does not exist"),
               ("    B: [120.0, 160.0, 7.0]", "    B: [120.0, 160.0]", "virtual_arms[0].B",
                "one entry per joint"),
               ("  q: [2.967146, -2.792473, -1.091282]", "  q: [2.967146, -2.792473]", "initial.q",
                "one entry per joint")]
    text = BASE
    for old, new, _, _ in changes:
        assert old in text
        text = text.replace(old, new, 1)
    spec = tmp_path / "broken.yaml"
    spec.write_text(text)
    run = run_in_process("check", spec)
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == len(changes), run.stderr
    for line, (_, new, path, word) in zip(lines, changes):
        match = ERROR_LINE.match(line)
        assert match and match["path"].rstrip(":") == path and word in match["msg"], line
        assert int(match["line"]) == text[:text.index(new)].count("\n") + 1, line
