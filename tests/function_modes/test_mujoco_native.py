"""MuJoCo's plant step in C and campaigns on MuJoCo (issue 30; docs/mujoco.md,
docs/verify.md).

* The C plant compiles clean under the strict flags against the installed
  wheel, and its plan's layout is the ctypes mirror's.
* A wheel without its headers is refused in one line.
* A sample's factors land on the right fields of MuJoCo's model (armature,
  damping, frictionloss, the links' and the object's masses, the contacts'
  and springs' stiffness, in N/m), and a nominal sample leaves the model as
  compiled.
* A campaign on MuJoCo records its plant in the results file's header, and
  ``--replay`` gives a sample's checks and figures again; its jitter and
  its factors reach the MuJoCo run.
"""

from __future__ import annotations

import json
import types

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from conftest import ROOT, run_in_process  # noqa: E402

from fmcc.errors import Refused  # noqa: E402
from fmcc.mujoco_native import mujoco_paths, native_library  # noqa: E402
from fmcc.schemes.function_modes.mujoco.loop import perturb_model  # noqa: E402
from fmcc.schemes.function_modes.mujoco.native import SOURCE, Plan  # noqa: E402

GRASP18 = ROOT / "generated" / "grasp18" / "grasp18.xml"
TWO_ROBOT_MODEL = ROOT / "generated" / "two_robot_1d" / "two_robot_1d.xml"
TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"


def test_the_plant_compiles_clean_and_its_plan_is_the_mirrors(tmp_path):
    import ctypes
    library = ctypes.CDLL(str(native_library(tmp_path, SOURCE)))   # -Wall -Wextra -Werror -pedantic
    assert library.fmcc_mj_plan_size() == ctypes.sizeof(Plan)
    # built once: a second call finds it by its digest
    assert native_library(tmp_path, SOURCE) == next(tmp_path.glob("libfmcc_mujoco_plant_*.so"))


def test_a_wheel_without_its_headers_is_refused_in_one_line(tmp_path, monkeypatch):
    (tmp_path / "mujoco").mkdir()
    fake = types.SimpleNamespace(__file__=str(tmp_path / "mujoco" / "__init__.py"), __version__="4.2.0")
    monkeypatch.setitem(__import__("sys").modules, "mujoco", fake)
    with pytest.raises(Refused) as error:
        mujoco_paths()
    assert "include/ and libmujoco" in str(error.value) and "\n" not in str(error.value)


def _plan_of(model, bodies=(), springs=()) -> dict:
    """A plant plan's motor, body and spring names, from a generated model."""
    motors = [model.joint(model.actuator_trnid[a, 0]).name for a in range(model.nu)]
    return {"M": len(motors), "motors": motors, "bodies": [{"name": b} for b in bodies],
            "springs": list(springs)}


def test_a_samples_factors_land_on_mujocos_model():
    model = mujoco.MjModel.from_xml_path(str(GRASP18))
    before = mujoco.MjModel.from_xml_path(str(GRASP18))
    plan = _plan_of(model, bodies=["object"])
    M = plan["M"]
    inertia, viscous, coulomb = np.linspace(0.8, 1.2, M), np.linspace(0.5, 1.5, M), np.linspace(1.5, 0.5, M)
    torque_constant = np.linspace(0.9, 1.1, M)
    link_f, body_f, stiffness_f, damping_f, force_f = 1.1, 2.0, 0.5, 3.0, 1.3
    perturb_model(model, plan, [*inertia, *viscous, *coulomb, *torque_constant,
                                link_f, body_f, stiffness_f, damping_f, force_f])
    for r, name in enumerate(plan["motors"]):
        dof, body = model.joint(name).dofadr[0], model.joint(name).bodyid[0]
        # actuator r drives motor r (mujoco/model.py): its gear is the torque constant
        assert model.actuator_gear[r, 0] == pytest.approx(before.actuator_gear[r, 0] * torque_constant[r])
        assert model.dof_damping[dof] == pytest.approx(before.dof_damping[dof] * viscous[r])
        assert model.dof_frictionloss[dof] == pytest.approx(before.dof_frictionloss[dof] * coulomb[r])
        assert model.dof_armature[dof] == pytest.approx(before.dof_armature[dof] * inertia[r])
        if name.startswith("rotor_"):   # grasp18's twin drives: the rotor carries the motor's inertia
            assert model.body_inertia[body] == pytest.approx(before.body_inertia[body] * inertia[r])
            assert model.body_mass[body] == before.body_mass[body]
    assert any(n.startswith("rotor_") for n in plan["motors"])
    obj, link = model.body("object").id, model.body("elbow_A").id
    assert model.body_mass[obj] == pytest.approx(2 * before.body_mass[obj])
    assert model.body_inertia[obj] == pytest.approx(2 * before.body_inertia[obj])
    assert model.body_mass[link] == pytest.approx(1.1 * before.body_mass[link])
    assert model.npair == 3
    for k in range(model.npair):
        # MuJoCo's solref is per unit of the object's mass: the stiffness in
        # N/m and the damping in N·s/m are the spec's times their factors
        mass, was = model.body_mass[obj], before.body_mass[obj]
        assert -model.pair_solref[k, 0] * mass == pytest.approx(-before.pair_solref[k, 0] * was * stiffness_f)
        assert -model.pair_solref[k, 1] * mass == pytest.approx(-before.pair_solref[k, 1] * was * damping_f)


def test_a_one_sided_springs_stiffness_is_its_limits():
    model = mujoco.MjModel.from_xml_path(str(TWO_ROBOT_MODEL))
    before = mujoco.MjModel.from_xml_path(str(TWO_ROBOT_MODEL))
    plan = _plan_of(model, springs=[{"tendon": "spring_load", "one_sided": True, "tissue": False}])
    perturb_model(model, plan, [1.0] * (4 * plan["M"]) + [1.0, 1.0, 2.0, 0.5, 1.0])
    tendon = model.tendon("spring_load").id
    assert model.tendon_solref_lim[tendon, 0] == 2 * before.tendon_solref_lim[tendon, 0]
    assert model.tendon_solref_lim[tendon, 1] == 0.5 * before.tendon_solref_lim[tendon, 1]


def test_a_nominal_sample_leaves_the_model_as_compiled():
    model = mujoco.MjModel.from_xml_path(str(GRASP18))
    before = mujoco.MjModel.from_xml_path(str(GRASP18))
    plan = _plan_of(model, bodies=["object"])
    perturb_model(model, plan, [1.0] * (4 * plan["M"] + 4) + [1.7])   # the operator's is the harness's
    for field in ("dof_armature", "dof_damping", "body_mass", "body_inertia", "pair_solref", "dof_invweight0"):
        assert np.array_equal(getattr(model, field), getattr(before, field)), field


def test_a_campaign_on_mujoco_records_its_plant_and_replays_its_samples(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    done = run_in_process("verify", str(TWO_ROBOT), "--plant", "mujoco", "--samples", "2", "--workers", "1",
                          "--json")
    summary = json.loads(done.stdout)
    assert done.returncode == 0, done.stderr
    assert summary["plant"] == "mujoco" and summary["samples"] == 2
    lines = (tmp_path / "two_robot_1d.mujoco.campaign.jsonl").read_text().splitlines()
    header = json.loads(lines[0])
    assert header["plant"] == {"name": "mujoco", "version": mujoco.__version__}
    results = {r["index"]: r for r in map(json.loads, lines[1:])}
    # the harness's checks on MuJoCo: the force check is judged on MuJoCo's truth
    assert "force of grasp tracks its reference" in results[1]["checks"]
    again = run_in_process("verify", str(TWO_ROBOT), "--plant", "mujoco", "--replay", "0:1", "--json")
    replayed = json.loads(again.stdout)
    assert replayed["plant"] == "mujoco" and replayed["harness"]["checks"] == results[1]["checks"]
    assert replayed["harness"]["figures"] == results[1]["figures"]
    # the sample's jitter and factors reach MuJoCo: its figures are not the
    # nominal scenario's, nor fmcc's plant's for the same draw
    assert replayed["draw"]["jitter"] > 0
    nominal = json.loads(run_in_process("simulate", str(TWO_ROBOT), "--plant", "mujoco", "--json").stdout)
    on_fmcc = json.loads(run_in_process("verify", str(TWO_ROBOT), "--replay", "0:1", "--json").stdout)
    worst = "worst error: force of grasp tracks its reference"
    assert replayed["harness"]["figures"][worst] != on_fmcc["harness"]["figures"][worst]
    assert replayed["harness"]["figures"][worst] != nominal["checks"][0]["worst_error"]


def test_a_child_that_cannot_load_its_model_exits_3_in_one_line(tmp_path):
    """Not 1, the harness's "a check failed": a campaign's sample then
    carries an error (verify/campaign.py, parse_output)."""
    import subprocess
    import sys
    from fmcc.schemes.function_modes.mujoco.loop import CHILD_FAILED
    from fmcc.schemes.function_modes.verify.campaign import parse_output
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps({"library": "lib.so", "model": "missing.xml", "plant_library": "plant.so",
                                "drives": False}))
    done = subprocess.run([sys.executable, "-m", "fmcc.schemes.function_modes.mujoco.loop", str(plan),
                           "--sample", "-"], capture_output=True, text=True)
    assert done.returncode == CHILD_FAILED == 3
    assert len(done.stderr.strip().splitlines()) == 1 and "missing.xml" in done.stderr
    assert parse_output(done.stdout, done.returncode)["error"] == "harness exit 3"
