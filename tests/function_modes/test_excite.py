"""``fmcc excite``: a plan that moves every arm coordinate along its own
multisine, within the spec's limits, whose log identifies the robot
(docs/logs.md, "Excitation")."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fmcc.schemes.function_modes.excite import multisine, tones
from fmcc.spec.yamlload import read_yaml

from conftest import ROOT, run_in_process

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
GRASP18 = ROOT / "specs" / "grasp18.yaml"


def run(*argv) -> tuple[int, str, str]:
    done = run_in_process(*argv)
    return done.returncode, done.stdout, done.stderr


def test_each_coordinate_gets_its_own_tones_and_the_peak_asked():
    found = tones(3, 10.0, (0.5, 2.0))
    flat = sorted(f for fs in found for f in fs)
    assert len(flat) == len(set(flat)) == 16 and flat[0] == 0.5 and flat[-1] == 2.0
    amplitudes, phases = multisine(found[0], 0.05, 10.0)
    grid = np.linspace(0, 10, 200001)
    signal = sum(a * np.sin(2 * np.pi * f * grid + p) for a, f, p in zip(amplitudes, found[0], phases))
    assert np.max(np.abs(signal)) == pytest.approx(0.05, rel=1e-3)
    # equal velocity in every tone: the amplitude falls as 1/f
    assert np.allclose(np.array(amplitudes) * np.array(found[0]), amplitudes[0] * found[0][0])


def test_the_plan_identifies_two_robot_1d_and_keeps_within_its_limit(tmp_path):
    plan, log = tmp_path / "plan.yaml", tmp_path / "plan.csv"
    code, out, err = run("excite", TWO_ROBOT, "-o", plan)
    assert code == 0, err
    data = read_yaml(plan).data
    assert [r["name"] for r in data["roles"]] == ["excite"]
    assert [f["mode"] for f in data["functions"]] == ["x_A", "x_B"]
    assert "springs" not in data["simulation"]["plant"] and data["limits"][0]["name"] == "B_position"
    code, _, err = run("simulate", plan, "--log", log, "--json")
    assert code == 0, err
    code, out, err = run("simulate", plan, "--json")
    assert not json.loads(out)["limits"][0]["engaged"]
    code, out, err = run("identify", TWO_ROBOT, log, "--json")
    assert code == 0, err
    for motor, (J, b, c) in zip(json.loads(out)["motors"], [(0.6, 2.0, 0.5), (0.4, 3.0, 0.8)]):
        assert motor["inertia"] == pytest.approx(J, rel=0.002)
        assert motor["viscous"] == pytest.approx(b, rel=0.01)
        assert motor["coulomb"] == pytest.approx(c, rel=0.01)


@pytest.mark.parametrize("argv, words", [
    (["--band", "3:1"], "--band takes LOW:HIGH"),
    (["--band", "1:1.05", "--duration", "5"], "fewer than the 2 arm coordinates"),
    (["--duration", "-1"], "--duration takes seconds"),
])
def test_a_bad_option_is_one_line_and_writes_nothing(tmp_path, argv, words):
    plan = tmp_path / "plan.yaml"
    code, _, err = run("excite", TWO_ROBOT, "-o", plan, *argv)
    assert code == 2 and err.count("\n") == 1 and words in err, err
    assert not plan.exists()


@pytest.mark.slow
def test_grasp18s_plan_keeps_off_its_limits_and_identifies_its_rotors_and_links(tmp_path):
    """Its coordinates scaled each as far as 40 % of the room its joints'
    limits leave needs; the rotors (x1.3), the links (x1.1) and their
    gravity found, and the plant integrator's half substep as the delay."""
    plan, log = tmp_path / "plan.yaml", tmp_path / "plan.csv"
    assert run("excite", GRASP18, "-o", plan)[0] == 0
    # d and z, which the shoulders' limits bound, scaled to 40 % of their
    # room; the others keep the peak asked (0.05): one common factor cut them too
    notes = [line for line in plan.read_text().splitlines() if line.startswith("#   ")]
    assert len(notes) == 18
    for note in notes:
        bounded = note.lstrip("# ").startswith(("d_", "z_"))
        assert ("for limit shoulder_q2_" in note) == bounded and ("peak 0.05," in note) != bounded, note
    code, out, _ = run("simulate", plan, "--log", log, "--json")
    figures = json.loads(out)
    assert code == 0 and not any(limit["engaged"] for limit in figures["limits"])
    code, out, err = run("identify", GRASP18, log, "--json")
    assert code == 0, err
    result = json.loads(out)
    assert all(m["inertia"] == pytest.approx(0.65, rel=0.02) for m in result["motors"])
    assert all(m["coulomb"] == pytest.approx(0.01, rel=0.1) for m in result["motors"])
    assert result["links"]["link_mass_factor"] == pytest.approx(1.1, rel=0.02)
    assert result["links"]["gravity"] == pytest.approx(1.1 * 9.81, rel=0.01)
    assert result["delay_s"] == pytest.approx(-0.5e-4, rel=0.1)    # half of 5 substeps of 0.5 ms
