"""MuJoCo as the function scheme's plant (issue 17; docs/mujoco.md).

* The generated model is the spec's kinematics: MuJoCo's own forward
  kinematics puts every pad (an arm point of a contact) where the spec's
  expressions do, and the arms weigh what the spec's links do.
* The generated harness, with MuJoCo as its plant (``fmcc simulate --plant
  mujoco``; slow tier), passes its checks, and MuJoCo's own contact forces are the
  grasp the controller was asked for; a broken controller fails: without the
  DOB, grasp18's modes interfere; without a grasp force, the object drops.
* A spec that MuJoCo cannot model says why, located, with exit 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from conftest import ROOT, run_in_process, slow_if_heavy
from function_modes.test_invalid_specs import ERROR_LINE

mujoco = pytest.importorskip("mujoco")

from fmcc.errors import SpecError  # noqa: E402
from fmcc.schemes.function_modes.mujoco.model import (chain_bodies, mjcf, model_spec,  # noqa: E402
                                                      motor_joints, place)
from fmcc.spec import expr  # noqa: E402

SPECS = ROOT / "specs"


def _set_motors(model, data, ir, q_r) -> None:
    """MuJoCo's joints at the real motors ``q_r``: the motors' own joints,
    and each coupled joint at its ratio to them."""
    for r, (name, _) in enumerate(motor_joints(ir)):
        data.qpos[model.joint(name).qposadr[0]] = q_r[r]
    own = {name for name, direct in motor_joints(ir) if direct}
    for chain in ir.chains:
        for joint in chain.joints:
            name = f"{joint.name}_{chain.arm}"
            if joint.type != "fixed" and name not in own:
                data.qpos[model.joint(name).qposadr[0]] = np.dot(joint.coupling, q_r) + joint.offset


# grasp18's in the slow tier too: the default tier keeps under 10 minutes on 2 cores
@pytest.mark.parametrize("name", slow_if_heavy(["two_robot_1d", "grasp18", "panda_pair_carry"],
                                               heavy={"grasp18", "panda_pair_carry"}))
def test_mujocos_kinematics_of_the_model_is_the_specs(name, analysed_spec):
    ir = analysed_spec(name).ir
    model = model_spec(ir).compile()     # the builder's own numbers; the file's are next
    data = mujoco.MjData(model)
    contacts = ir.simulation.contacts
    q = ca.SX.sym("q", ir.M)
    q_v = ca.mtimes(ca.DM(np.array(ir.vTr.tolist(), dtype=float)), q)
    env = {v: q_v[i] for i, v in enumerate(ir.v_names)}
    points = ca.Function("points", [q], [ca.vertcat(*[expr.to_casadi(n, env, {}) for c in contacts
                                                         for n in c.point]) if contacts else ca.SX(0)])
    rng = np.random.default_rng(3)
    for _ in range(20):
        q_r = np.array(ir.nominal_q_r) + rng.uniform(-0.5, 0.5, ir.M)
        _set_motors(model, data, ir, q_r)
        mujoco.mj_kinematics(model, data)
        expected = np.array(points(q_r)).ravel()
        for k, contact in enumerate(contacts):
            pad = data.geom_xpos[model.geom(f"pad_{contact.point_name}").id]
            assert np.abs(pad - expected[3 * k:3 * k + 3]).max() < 1e-9, contact.point_name
    # the arms weigh what the spec's (or the URDF's) links do, times the plant's factor
    arms = sum(model.body_mass[b] for b in range(1, model.nbody)
               if model.body(b).name not in {body.name for body in ir.simulation.bodies}
               and not model.body(b).name.startswith("rotor_"))
    links = sum(link.mass for link in ir.links) * ir.simulation.link_mass_factor
    assert arms == pytest.approx(links, abs=1e-6 * max(1.0, links) + 1e-5)


#: the arrays of the model that carry the spec's numbers
CARRIED = ("body_pos", "body_quat", "body_mass", "body_inertia", "body_ipos", "dof_armature", "dof_damping",
           "dof_frictionloss", "geom_size", "geom_pos", "geom_friction", "pair_solref", "pair_friction",
           "pair_margin", "tendon_solref_lim", "tendon_range", "wrap_prm", "eq_data", "eq_solref",
           "actuator_gear", "opt.timestep", "opt.gravity")


def test_the_model_file_is_the_built_model_to_mujocos_six_digits(analysed_spec):
    """The generated NAME.xml (MjSpec.to_xml, which writes 6 significant
    digits) is the built model within that rounding, array by array, and
    has the same structure."""
    ir = analysed_spec("grasp18").ir
    built = model_spec(ir).compile()
    written = mujoco.MjModel.from_xml_string(mjcf(ir))
    assert (built.nbody, built.njnt, built.ngeom, built.npair, built.ntendon, built.neq, built.nu) == \
        (written.nbody, written.njnt, written.ngeom, written.npair, written.ntendon, written.neq, written.nu)
    for name in CARRIED:
        pair = (built.opt, written.opt) if name.startswith("opt.") else (built, written)
        a, b = (np.asarray(getattr(model, name.removeprefix("opt."))) for model in pair)
        assert a.shape == b.shape and np.allclose(a, b, rtol=1e-5, atol=1e-9), name


def test_a_model_mujoco_refuses_is_an_error_at_the_simulation_section(analysed_spec, monkeypatch):
    """MuJoCo's compiler has the last word on the model: its refusal (here a
    second body of a chain body's name) is a SpecError at the simulation
    section, and compile writes the note in the model's place."""
    import fmcc.schemes.function_modes.mujoco.model as model
    analysed = analysed_spec("two_robot_1d")
    real = model.model_spec

    def with_a_second_body(ir, comment=""):
        built = real(ir, comment)
        built.worldbody.add_body(name="slide_robot_A")
        return built
    monkeypatch.setattr(model, "model_spec", with_a_second_body)
    with pytest.raises(SpecError, match="MuJoCo refuses the plant's model: repeated name 'slide_robot_A'") as error:
        model.mjcf(analysed.ir)
    assert error.value.path == ("simulation",)
    files = analysed.loaded.scheme.generate(analysed)
    assert "two_robot_1d.xml" not in files
    assert "repeated name 'slide_robot_A'" in files["two_robot_1d.mujoco-unavailable.txt"]


def test_a_two_sided_springs_tendon_has_the_specs_stiffness_and_damping(analysed_spec):
    """A two-sided spring is a tendon's own spring; MuJoCo 4 keeps its
    stiffness and damping as polynomials, whose first coefficient is the
    spec's (the slow tier's press_lift run found the builder passing a number)."""
    import dataclasses
    ir = analysed_spec("two_robot_1d").ir
    (spring,) = ir.simulation.springs
    two_sided = dataclasses.replace(ir, simulation=dataclasses.replace(
        ir.simulation, springs=(dataclasses.replace(spring, one_sided=False),)))
    model = mujoco.MjModel.from_xml_string(mjcf(two_sided))
    tendon = model.tendon("spring_load")
    k = model.tendon_stiffness[tendon.id]
    assert np.ravel(k)[0] == spring.stiffness and np.ravel(model.tendon_damping[tendon.id])[0] == spring.damping
    assert not model.tendon_limited[tendon.id]


def test_the_actuators_gear_is_the_true_torque_constant(analysed_spec):
    """The controller divides its torque by the nominal K_tn; the plant
    turns the current into torque by the true one (issue 32's identify finds
    it): MuJoCo's motor has it as its gear."""
    import dataclasses
    ir = analysed_spec("two_robot_1d").ir
    assert ir.simulation.plant_torque_constant == tuple(m.torque_constant for m in ir.motors)
    off = dataclasses.replace(ir, simulation=dataclasses.replace(ir.simulation, plant_torque_constant=(2.3, 1.7)))
    model = mujoco.MjModel.from_xml_string(mjcf(off))
    assert [model.actuator(m.name).gear[0] for m in ir.motors] == [2.3, 1.7]


def test_a_point_fixed_in_no_body_is_an_error(analysed_spec):
    ir = analysed_spec("two_robot_1d").ir
    bodies = chain_bodies(ir)
    A, B = expr.Name("A"), expr.Name("B")
    on_a = (A, expr.constant(0.0), expr.constant(0.1))
    found = place(ir, bodies, [on_a], [None], ["point 'on_a'"])
    assert found[0].body == 0 and np.allclose(found[0].p, [0.0, 0.0, 0.1])
    with pytest.raises(SpecError, match="fixed in no body"):
        place(ir, bodies, [(A, B, expr.constant(0.0))], [None], ["point 'between'"])


def _mujoco_run(tmp_path, spec: Path, *settings, frames: Path | None = None) -> dict:
    args = ["simulate", spec, "--plant", "mujoco", "--json"] + (["--frames", frames] if frames else [])
    for setting in settings:
        args += ["--set", setting]
    result = run_in_process(*args)
    assert result.returncode in (0, 1), result.stderr
    return json.loads(result.stdout)


@pytest.mark.slow   # 25 s: a MuJoCo loop of 35,000 samples
def test_two_robot_1d_on_mujoco_passes_every_check_and_renders_its_frames(tmp_path):
    figures = _mujoco_run(tmp_path, SPECS / "two_robot_1d.yaml", frames=tmp_path / "frames")
    assert figures["plant"] == "mujoco"
    # a frame at the role's start and at the end, MuJoCo's offscreen renderer (EGL)
    from PIL import Image
    frames = figures["mujoco"]["frames"]
    assert frames == ["two_robot_1d_mujoco_0_carry.png", "two_robot_1d_mujoco_1_end.png"]
    for name in frames:
        pixels = np.asarray(Image.open(tmp_path / "frames" / name), dtype=float)
        assert pixels.shape == (480, 640, 3) and pixels.std() > 10, name   # not a blank image
    assert figures["harness"]["summary"] == "7 passed, 0 failed", figures["harness"]
    assert all(c["passed"] for c in figures["checks"])
    # the load's tendon limit is MuJoCo's: the grasp force through it is the
    # reference's, 20 N, within the check's 2 N after the first contact
    grasp = next(c for c in figures["checks"] if c["function"] == "grasp")
    assert grasp["worst_error"] < 2.0


@pytest.mark.slow
def test_grasp18_on_mujoco_holds_the_object_with_the_commanded_force(tmp_path):
    figures = _mujoco_run(tmp_path, SPECS / "grasp18.yaml")
    measured = figures["mujoco"]
    assert figures["object_held"]["passed"], figures["object_held"]
    assert measured["samples_dropped"] == 0 and measured["samples_with_a_pad_off"] == 0
    assert measured["largest_slip"] < 0.005
    # MuJoCo's own contact forces add up to the grasp's 13 N reference
    total = sum(measured["mean_normal_force"].values())
    assert total == pytest.approx(13.0, rel=0.1)
    assert all(c["passed"] for c in figures["checks"] if c["kind"] == "force")
    ratios = {s["name"]: s["interference_ratio"] for s in figures["steps"]}
    assert ratios["step1"] < 0.02 and ratios["step4"] < 0.02
    # without the DOB the rigidly coupled modes move with the pitching (step 3)
    undisturbed = _mujoco_run(tmp_path, SPECS / "grasp18.yaml", "observers.disturbance.enabled=false")
    without = {s["name"]: s["interference_ratio"] for s in undisturbed["steps"]}
    assert without["step3"] > 3 * ratios["step3"]
    assert undisturbed["harness"]["failed"]


@pytest.mark.slow
def test_grasp18_on_mujoco_without_a_grasp_force_drops_the_object(tmp_path):
    figures = _mujoco_run(tmp_path, SPECS / "grasp18.yaml", "functions.1.reference=-0.5")
    assert not figures["object_held"]["passed"]
    assert figures["mujoco"]["samples_dropped"] > 0 or figures["mujoco"]["largest_slip"] > 0.01


@pytest.mark.slow
def test_the_panda_pair_on_mujoco_carries_the_box(tmp_path):
    figures = _mujoco_run(tmp_path, SPECS / "panda_pair_carry.yaml")
    assert figures["harness"]["failed"] == [], figures["harness"]
    assert figures["object_held"]["passed"], figures["object_held"]
    box = figures["mujoco"]["final_pose"]["box"]["position"]
    assert box[2] > 0.4869 + 0.05        # lifted (8 cm, less the hold's yield)
    total = sum(figures["mujoco"]["mean_normal_force"].values())
    assert total == pytest.approx(2 * 20.0 / 2, rel=0.15)


def _variant(tmp_path, old: str, new: str) -> Path:
    text = (SPECS / "two_robot_1d.yaml").read_text()
    assert old in text
    path = tmp_path / "variant.yaml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("old, new, keyword", [
    ("    chain: {joints: [{name: slide, type: prismatic, axis: [1, 0, 0], angle: A}]}   # for MuJoCo\n", "",
     "has no chain"),
    ("angle: A}", "angle: sin(A)}", "must be linear in the virtual motors"),
    ("angle: A}", "angle: C}", "unknown name 'C'"),
], ids=["no_chain", "nonlinear_angle", "unknown_name"])
def test_a_spec_mujoco_cannot_model_is_located(tmp_path, old, new, keyword):
    spec = _variant(tmp_path, old, new)
    result = run_in_process("simulate", spec, "--plant", "mujoco")
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and ERROR_LINE.match(lines[0]), result.stderr
    assert keyword in lines[0]
