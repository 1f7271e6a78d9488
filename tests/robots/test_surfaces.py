"""Fixed surfaces in the plant (issue 28, "the environment as a first-class
part of the plant"): specs/ur5_press_slide.yaml, the UR5 of
ur5_table.yaml pressing 10 N on a table that is a ``surfaces:`` plane, not
a one-sided spring, and sliding 5 cm along it against its friction.

On fmcc's plant the plane pushes the tool's point out (k·depth − c·rate,
never pulling) and rubs it (smoothed Coulomb); the plant's truth names the
contact ``table/tip_A`` and the press's force check relies on it. On MuJoCo
the plane is a world geom and the tip a pad, in a contact pair of MuJoCo's
own (docs/mujoco.md, "Surfaces").
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conftest import fresh_analysis, run_in_process
from function_modes.test_invalid_specs import one_located_line

SPEC = Path(__file__).resolve().parents[2] / "specs" / "ur5_press_slide.yaml"
#: the force function's commanded push on the table (N)
PUSH = 10.0


@pytest.fixture(scope="module")
def analysed():
    return fresh_analysis(SPEC)


def test_the_spec_resolves_a_plane_and_its_point(analysed):
    (surface,) = analysed.ir.simulation.surfaces
    assert surface.shape == "plane" and surface.normal == (0.0, 0.0, 1.0)
    assert [name for name, _ in surface.points] == ["tip_A"]
    from fmcc.schemes.function_modes.contacts import contact_names, relied_contacts
    assert contact_names(analysed.ir) == ("table/tip_A",)
    press = next(i for i, f in enumerate(analysed.ir.functions) if f.name == "press")
    assert relied_contacts(analysed.ir, press) == (0,)


def test_the_stability_analysis_sees_the_planes_normal_stiffness(analysed):
    from fmcc.schemes.function_modes.derive.plant import environment
    ir = analysed.ir
    K = environment(ir, ir.simulation.initial_q_r).stiffness
    # along the normal only: rank one, k·J_zᵀ J_z
    assert np.linalg.matrix_rank(K, tol=1e-6 * np.abs(K).max()) == 1
    assert np.trace(K) > 0


def test_the_planes_push_is_the_commanded_force_at_steady_state(tmp_path):
    csv = tmp_path / "run.csv"
    result = run_in_process("simulate", SPEC, "--csv", csv)
    assert result.returncode == 0, result.stdout + result.stderr
    table = np.genfromtxt(csv, delimiter=",", names=True)
    names = table.dtype.names
    push = table[next(n for n in names if n.startswith("contact_table"))]
    touching = table[next(n for n in names if n.startswith("touching_table"))]
    t = table["t"]
    assert touching[t >= 0.8].min() == 1.0          # pressed from the force check's start on
    assert touching[t < 0.2].max() == 0.0           # 5 mm above the table before the press
    # the truth at rest after the slide: the command, within the motors'
    # Coulomb friction that the controller's estimate counts as the table's
    settled = push[t >= 2.8].mean()
    assert settled == pytest.approx(PUSH, abs=0.5), settled
    # and the slide went the 5 cm along the table
    x = table["x_tool_x"]
    assert x[-1] - x[0] == pytest.approx(0.05, abs=1e-3)


def test_simulate_passes_its_checks_on_estimate_and_truth():
    result = run_in_process("simulate", SPEC, "--json")
    assert result.returncode == 0, result.stderr
    checks = json.loads(result.stdout)["checks"]
    press = next(c for c in checks if c["function"] == "press")
    assert press["plant_worst_error"] is not None and press["contact_lost"] is None
    assert all(c["passed"] for c in checks), checks


@pytest.mark.parametrize("real", ["double", "float"])
def test_the_compiled_harness_passes_its_checks(analysed, tmp_path, real):
    from fmcc.build import make, strict_flags
    from fmcc.codegen.write import write_directory
    from fmcc.scheme import compile_files
    write_directory(compile_files(analysed), tmp_path)
    flags = ("-O2",) if real == "double" else ("-O2", "-DFMCC_REAL=float")
    make(tmp_path, "harness", {"CC": "gcc", "CFLAGS": strict_flags(flags)})
    from fmcc.build import run_harness
    run = run_harness(tmp_path)
    assert (run.passed, run.failed) == (13, 0), run   # the scenario's 5 and both wrist drives


def test_both_engines_agree():
    result = run_in_process("simulate", SPEC, "--engine", "both", "--json")
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    compared = json.loads(result.stdout)
    assert compared["agree"]
    columns = {r["column"]: r for r in compared["trajectory"]}
    assert columns["contact_table/tip_A"]["agree"] and columns["touching_table/tip_A"]["agree"]


def test_a_retract_loses_the_contact_and_fails_the_force_check():
    """The tool pulled off the table at 2 s: the press's check relies on the
    plane's contact, so it fails on the loss even with a tolerance that the
    forces' error stays within."""
    result = run_in_process(
        "simulate", SPEC, "--json",
        "--set", "simulation.references.press=-10.0*min(max(t - 0.2, 0), 0.3)/0.3 "
                 "+ 12*min(max(100*(t - 2.0), 0), 1)",
        "--set", "simulation.checks[0].tolerance=1000.0")
    assert result.returncode == 1, result.stderr
    press = json.loads(result.stdout)["checks"][0]
    assert press["worst_error"] < 1000.0 and not press["passed"]
    lost = press["contact_lost"]
    assert lost["contact"] == "table/tip_A" and 2.0 < lost["t"] < 2.5, lost


def test_an_unknown_point_is_one_located_line(tmp_path):
    text = SPEC.read_text().replace("points: [tip_A]", "points: [tip_B]")
    spec = tmp_path / "bad_point.yaml"
    spec.write_text(text)
    found = one_located_line(run_in_process("check", spec))
    assert found["path"] == "simulation.plant.surfaces[0].points[0]", found[0]
    at = next(n for n, line in enumerate(text.splitlines(), 1) if "points: [tip_B]" in line)
    assert int(found["line"]) == at and "unknown point 'tip_B'" in found["msg"]
    assert int(found["col"]) == text.splitlines()[at - 1].index("tip_B") + 1


#: where a free body goes in the spec, before the surfaces
BODY = "    surfaces:"


@pytest.mark.parametrize("old, new, path, word", [
    ("normal: [0.0, 0.0, 1.0]", "normal: [0.0, 0.0, 0.0]", "simulation.plant.surfaces[0].normal",
     "must not be zero"),
    ("shape: plane", "shape: box", "simulation.plant.surfaces[0]", "a box needs half_sizes"),
    ("shape: plane", "shape: plane, radius: 0.1", "simulation.plant.surfaces[0]", "a plane has no radius"),
    ("points: [tip_A]", "points: [block]", "simulation.plant.surfaces[0].points[0]", "needs a sphere shape"),
])
def test_a_bad_surface_is_one_located_line(tmp_path, old, new, path, word):
    text = SPEC.read_text().replace(old, new)
    if "block" in new:   # a free body to name
        text = text.replace(BODY, "    free_bodies: [{name: block, mass: 0.5, initial: [0.5, 0.1, 0.45]}]\n" + BODY)
    spec = tmp_path / "bad_surface.yaml"
    spec.write_text(text)
    found = one_located_line(run_in_process("check", spec))
    assert found["path"] == path and word in found["msg"], found[0]


def _pair(model, first: str, second: str) -> int:
    """The index of the contact pair of the geoms named ``first`` and
    ``second`` (in either order: MuJoCo may swap them)."""
    wanted = {model.geom(first).id, model.geom(second).id}
    found = [k for k in range(model.npair) if {model.pair_geom1[k], model.pair_geom2[k]} == wanted]
    assert len(found) == 1, (first, second)
    return found[0]


def test_the_mujoco_model_has_the_plane_the_pad_and_their_pair(analysed):
    from fmcc.schemes.function_modes.mujoco.model import PAD_RADIUS, has_model, mjcf, model_spec, motor_joints
    assert has_model(analysed.ir)
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(mjcf(analysed.ir))
    table, pad = model.geom("surface_table"), model.geom("pad_tip_A")
    assert table.type[0] == mujoco.mjtGeom.mjGEOM_PLANE
    assert table.pos[2] == pytest.approx(0.41686, abs=1e-9)   # less the pad
    assert pad.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
    pair = _pair(model, "pad_tip_A", "surface_table")
    assert model.pair_dim[pair] == 3 and model.pair_friction[pair][:2] == pytest.approx([0.3, 0.3])
    # MuJoCo's own kinematics put the pad at the spec's tip, 5 mm above the
    # table (the spec's 0.41686 is to the micrometre), in the built model and
    # in the file (MuJoCo's writer keeps 6 digits of the UR5's link offsets)
    heights = []
    for which in (model_spec(analysed.ir).compile(), model):
        data = mujoco.MjData(which)
        for (joint, _), angle in zip(motor_joints(analysed.ir), analysed.ir.simulation.initial_q_r):
            data.qpos[which.joint(joint).qposadr[0]] = angle
        mujoco.mj_forward(which, data)
        pad = data.geom_xpos[which.geom("pad_tip_A").id]
        heights.append(pad[2] - PAD_RADIUS - data.geom_xpos[which.geom("surface_table").id][2])
    assert heights[0] == pytest.approx(0.005, abs=1e-6)
    assert heights[1] == pytest.approx(heights[0], abs=1e-6)


@pytest.mark.slow   # MuJoCo
def test_simulate_on_mujoco_presses_and_slides():
    pytest.importorskip("mujoco")
    result = run_in_process("simulate", SPEC, "--plant", "mujoco", "--json")
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    figures = json.loads(result.stdout)
    assert figures["harness"]["summary"] == "8 passed, 0 failed"
    force = figures["mujoco"]["surface_normal_force"]["table/tip_A"]["mean_last_quarter"]
    assert force == pytest.approx(PUSH, abs=1.0), force


PLANE = ("shape: plane, position: [0.0, 0.0, 0.42686], normal: [0.0, 0.0, 1.0]")
#: the same table top as a box's and a cylinder's upper face, the tool well inside their edges
SOLIDS = {
    "box": "shape: box, position: [0.5, 0.1, 0.37686], half_sizes: [0.2, 0.2, 0.05], rotation: [0.0, 0.0, 0.3]",
    "cylinder": "shape: cylinder, position: [0.5, 0.1, 0.37686], radius: 0.2, half_height: 0.05, "
                "axis: [0.0, 0.0, 1.0]",
}


def _contact_column(spec: Path, tmp_path: Path) -> np.ndarray:
    csv = tmp_path / f"{spec.stem}.csv"
    result = run_in_process("simulate", spec, "--csv", csv)
    assert result.returncode == 0, result.stdout + result.stderr
    table = np.genfromtxt(csv, delimiter=",", names=True)
    return table[next(n for n in table.dtype.names if n.startswith("contact_table"))]


@pytest.mark.parametrize("shape", sorted(SOLIDS))
def test_a_box_or_cylinders_top_face_pushes_as_the_plane_does(shape, tmp_path):
    """fmcc's plant: inside a box or a cylinder, near its top face, the depth
    and the normal are the plane's, so the run is the plane's."""
    text = SPEC.read_text()
    assert PLANE in text
    spec = tmp_path / f"ur5_press_{shape}.yaml"
    spec.write_text(text.replace(PLANE, SOLIDS[shape]).replace("name: ur5_press_slide", f"name: ur5_press_{shape}"))
    analysed = fresh_analysis(spec)
    from fmcc.schemes.function_modes.mujoco.model import model_spec
    mujoco = pytest.importorskip("mujoco")
    geom = model_spec(analysed.ir).compile().geom("surface_table")
    assert geom.type[0] == getattr(mujoco.mjtGeom, f"mjGEOM_{shape.upper()}")
    solid = _contact_column(spec, tmp_path)
    plane = _contact_column(SPEC, tmp_path)
    assert np.max(np.abs(solid - plane)) < 1e-6


def _with_ball(tmp_path: Path) -> Path:
    """ur5_press_slide with a ball of 0.5 kg dropped 2 mm onto the table, beside the tool."""
    text = SPEC.read_text().replace("points: [tip_A]}", "points: [tip_A, ball]}").replace(
        BODY, "    free_bodies: [{name: ball, mass: 0.5, initial: [0.8, 0.1, 0.45886], "
              "shape: {type: sphere, size: [0.03]}}]\n" + BODY).replace("name: ur5_press_slide", "name: ur5_ball")
    spec = tmp_path / "ur5_ball.yaml"
    spec.write_text(text)
    return spec


def test_a_free_ball_rests_on_the_table_with_its_weight(tmp_path):
    spec = _with_ball(tmp_path)
    csv = tmp_path / "ball.csv"
    result = run_in_process("simulate", spec, "--csv", csv)
    assert result.returncode == 0, result.stdout + result.stderr
    table = np.genfromtxt(csv, delimiter=",", names=True)
    push, touching = table["contact_tableball"], table["touching_tableball"]
    assert touching[0] == 0.0 and touching[table["t"] >= 0.5].min() == 1.0
    assert push[-1] == pytest.approx(0.5 * 9.81, rel=1e-6)
    from fmcc.schemes.function_modes.mujoco.model import PAD_RADIUS, model_spec
    pytest.importorskip("mujoco")
    model = model_spec(fresh_analysis(spec).ir).compile()
    # the ball's geom and the table's are each less a pad's radius: a margin of both
    assert model.pair_margin[_pair(model, "ball", "surface_table")] == 2 * PAD_RADIUS


def test_a_surface_thinner_than_the_pads_is_refused_by_the_mujoco_plant_alone(tmp_path):
    """A 1 cm post under the table (half sizes 5 mm): fmcc's plant has it, and
    only --plant mujoco refuses the spec, at the surface."""
    post = "- {name: post, shape: box, position: [0.9, 0.1, 0.4], half_sizes: [0.005, 0.005, 0.02], " \
           "stiffness: 1000.0, points: [tip_A]}"
    text = SPEC.read_text().replace("\n  references:", f"\n      {post}\n  references:", 1)
    assert "name: post" in text
    spec = tmp_path / "ur5_post.yaml"
    spec.write_text(text.replace("name: ur5_press_slide", "name: ur5_post"))
    from fmcc.schemes.function_modes.mujoco.model import unavailable
    analysed = fresh_analysis(spec)
    reason = unavailable(analysed.ir)
    assert reason.path == ("simulation", "plant", "surfaces", 1) and "surface 'post'" in reason.message
    files = analysed.loaded.scheme.generate(analysed)
    assert "ur5_post.mujoco-unavailable.txt" in files and "ur5_post.xml" not in files
    pytest.importorskip("mujoco")
    found = one_located_line(run_in_process("simulate", spec, "--plant", "mujoco"))
    assert found["path"] == "simulation.plant.surfaces[1]", found[0]
    assert int(found["line"]) == 1 + text.splitlines().index(f"      {post}")
