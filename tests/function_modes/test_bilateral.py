"""Bilateral control as a declaration (issue 31; docs/bilateral.md): a
master–slave pair written out as a position function on the differential
mode and a force function on the common mode, located at the declaration
when wrong, and bilateral_1d's closed loop within the field's figures."""

from __future__ import annotations

import json

import pytest

from conftest import ROOT, run_in_process
from function_modes.test_invalid_specs import one_located_line

SPEC = ROOT / "specs" / "bilateral_1d.yaml"
PAIR = "    pairs: {x_m: x_s}           # master coordinate: slave coordinate\n"


def _variant(tmp_path, old: str, new: str, name: str = "b"):
    text = SPEC.read_text()
    assert old in text
    path = tmp_path / f"{name}.yaml"
    path.write_text(text.replace(old, new))
    return path


def test_the_declaration_is_two_functions_on_the_differential_and_common_modes(analysed_spec):
    ir = analysed_spec("bilateral_1d").ir
    kinds = {f.name: f.kind for f in ir.functions}
    assert kinds == {"teleop_position_x_m": "position", "teleop_force_x_m": "force"}
    rows = {f.name: [float(v) for v in f.mode] for f in ir.functions}
    assert rows == {"teleop_position_x_m": [1.0, -1.0], "teleop_force_x_m": [1.0, 1.0]}


def test_the_scales_enter_the_modes_rows(tmp_path):
    from conftest import fresh_analysis
    spec = _variant(tmp_path, PAIR, PAIR + "    position_scale: 2.0\n    force_scale: 0.5\n")
    rows = {f.name: [float(v) for v in f.mode] for f in fresh_analysis(spec).ir.functions}
    # x_s follows 2·x_m; the operator feels half the slave's force: f_m + 0.5·f_s → 0
    assert rows == {"teleop_position_x_m": [2.0, -1.0], "teleop_force_x_m": [1.0, 0.5]}


@pytest.mark.parametrize("old, new, code, path, word, at", [
    # the pydantic model's own error, at the declaration
    ("{K_p: 10000.0, K_v: 200.0}", "{K_p: -1.0, K_v: 200.0}", 2, "bilateral[0].position.gains.K_p",
     "greater than 0", "K_p: -1.0"),
    # a name the written-out modes use, at the pair (once per mode that uses it)
    (PAIR, PAIR.replace("x_s}", "x_q}"), 2, "bilateral[0].pairs.x_m", "unknown name 'x_q'", "pairs: {x_m: x_q}"),
    # the analysis' verdict on a written-out function's gains, at the declaration's gains
    ("bandwidth_hz: 5.0", "bandwidth_hz: 20.0", 1, "bilateral[0].force.gains.K_f", "gain margin",
     "bandwidth_hz: 20.0"),
    # a written-out name another function has
    ("roles:\n", "functions:\n  - {name: teleop_force_x_m, kind: position, mode: x_m, gains: {K_p: 1.0, K_v: 1.0}}"
     "\n\nroles:\n", 2, "bilateral[0].name", "duplicate function name 'teleop_force_x_m'", "- name: teleop "),
])
def test_a_mistake_in_what_the_declaration_writes_out_is_located_at_it(tmp_path, old, new, code, path, word, at):
    spec = _variant(tmp_path, old, new)
    done = run_in_process("check", spec)
    assert done.returncode == code and "Traceback" not in done.stderr, done.stderr
    lines = [line for line in done.stderr.splitlines() if f": {path}: " in line and word in line]
    assert lines and all(line.startswith(f"{spec}:") for line in done.stderr.splitlines()), done.stderr
    number = int(lines[0].split(":")[1])
    assert at in spec.read_text().splitlines()[number - 1], lines[0]


def test_a_spec_without_any_function_is_refused_at_its_top(tmp_path):
    text = SPEC.read_text()
    start, end = text.index("bilateral:\n"), text.index("roles:\n")
    spec = tmp_path / "none.yaml"
    spec.write_text(text[:start] + text[end:])
    found = one_located_line(run_in_process("check", spec))
    assert found["path"] == "functions" and "at least one function" in found["msg"]


def test_bilateral_1d_tracks_position_and_force_against_the_wall():
    """At rest against the 2 kN/m wall, with the true rotors 10 % off nominal
    and unidentified friction: |x_m − x_s| < 10 µm and |f_m + f_s| < 0.1 N on
    the plant's truth, the generated C in closed loop."""
    done = run_in_process("simulate", SPEC, "--json")
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout)
    checks = {c["function"]: c for c in figures["checks"]}
    assert checks["teleop_position_x_m"]["worst_error"] < 1e-5
    assert checks["teleop_force_x_m"]["plant_worst_error"] < 0.1
    assert all(c["passed"] for c in checks.values())
    # the field's figures at rest, the scenario's last fifth
    bilateral = figures["bilateral"]
    assert bilateral["steady_from"] == pytest.approx(0.8 * 2.0)
    (pair,) = bilateral["pairs"]
    assert (pair["name"], pair["master"], pair["slave"]) == ("teleop", "x_m", "x_s")
    assert 0 < bilateral["position_error_steady"] == pair["position_error_steady"] < 1e-5
    assert 0 < bilateral["force_error_steady"] == pair["force_error_steady"] < 0.1
    assert "bilateral teleop x_m:x_s at rest" in run_in_process("simulate", SPEC).stdout


def test_a_spec_without_a_declaration_has_no_bilateral_figures():
    done = run_in_process("simulate", ROOT / "specs" / "two_robot_1d.yaml", "--json")
    assert "bilateral" not in json.loads(done.stdout)
