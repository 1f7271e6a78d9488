"""A plant's limitation does not stop compile (issue 28, item 1):
tests/robots/specs/ur5_table.yaml, a UR5 from example-robot-data pressing
its tool on a table, a one-sided spring on the tool's height z_A.

That mode is not linear in the motors, so the MuJoCo plant, whose springs
are tendons over the motors' joints, cannot represent it. fmcc's own plant
can: ``check``, ``compile`` and ``simulate`` work as for any spec, the
compiled directory holds a note where the MuJoCo model would be, and only
``simulate --plant mujoco`` refuses the spec, with one line located at the
spring's mode.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import fresh_analysis, run_in_process
from function_modes.test_invalid_specs import one_located_line

SPEC = Path(__file__).resolve().parent / "specs" / "ur5_table.yaml"


@pytest.fixture(scope="module")
def analysed():
    return fresh_analysis(SPEC)


def test_the_table_is_out_of_the_mujoco_plants_reach_at_the_spring(analysed):
    from fmcc.schemes.function_modes.mujoco.model import has_model, unavailable
    reason = unavailable(analysed.ir)
    assert reason is not None and not has_model(analysed.ir)
    assert reason.path == ("simulation", "plant", "springs", 0, "mode")
    assert "spring 'table'" in reason.message and "not linear in the motors" in reason.message


def test_compile_leaves_the_mujoco_model_out_and_says_why(analysed):
    files = analysed.loaded.scheme.generate(analysed)
    assert "ur5_table.xml" not in files
    note = files["ur5_table.mujoco-unavailable.txt"]
    assert "simulation.plant.springs[0].mode: spring 'table'" in note
    # the rest of the directory is there: the harness runs on fmcc's plant
    assert {"harness.c", "Makefile", "CMakeLists.txt", "fmcc_ur5_table_sim.c"} <= set(files)


def test_simulate_on_fmccs_plant_presses_on_the_table():
    result = run_in_process("simulate", SPEC, "--json")
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    press = next(c for c in figures["checks"] if c["function"] == "press")
    assert press["passed"] and press["worst_error"] < 1.0, press


def test_simulate_on_mujoco_refuses_with_one_line_at_the_spring():
    pytest.importorskip("mujoco")
    found = one_located_line(run_in_process("simulate", SPEC, "--plant", "mujoco"))
    assert found["path"] == "simulation.plant.springs[0].mode", found[0]
    spring_line = next(n for n, text in enumerate(SPEC.read_text().splitlines(), 1) if "name: table" in text)
    assert int(found["line"]) == spring_line and "spring 'table'" in found["msg"]
