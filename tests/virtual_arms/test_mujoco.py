"""An independent plant (issue 7, item 3): the generated MuJoCo model of each
virtual-arm figure spec, driven by the generated C controller through the
generated ctypes binding, ends where fmcc's own simulator ends.

fmcc's simulator here is the generated harness (``--csv``), whose RK4 run
equals ``fmcc simulate``'s NumPy run within 1e-9 (tests/virtual_arms/test_virtual_arms.py)
and takes a fraction of a second instead of up to 150 s.
"""

from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pytest

from fmcc.schemes.virtual_arms.reference import step as ref
from fmcc.schemes.virtual_arms.mujoco_compare import compare_spec
from fmcc.schemes.virtual_arms.mujoco.loop import build_library, compare, load_binding

from conftest import ROOT, VARM_SPECS
from virtual_arms.test_virtual_arms import REDUNDANT_TOLERANCE

#: the slow tier (pytest -m slow; CI runs it after the default tier): MuJoCo closed loops of every virtual-arm spec
pytestmark = pytest.mark.slow

FIGURE_SPECS = [p.stem for p in VARM_SPECS if p.stem.startswith(("planar3_fig", "planar5_fig"))]

#: final joint angles of the MuJoCo loop vs fmcc's simulator (rad), and the
#: end points (m). The loop is sampled (τ held over each step, zero-order
#: hold) while fmcc's simulator evaluates τ at every RK4 stage: an O(h)
#: difference along the path. Measured worst: 2.4e-4 rad (Fig. 3(c)) and
#: 2.1e-5 m (Fig. 5(c)); halving h halves it, four MuJoCo substeps per sample
#: leave it unchanged (docs/mujoco.md). About 4× and 24× the worst measured.
Q_TOLERANCE = 1e-3
X_TOLERANCE = 5e-4


@pytest.fixture(scope="module")
def loop(built):
    """spec name → (analysed, comparison of :func:`compare`), the library built once."""
    cache = {}

    def get(name):
        if name not in cache:
            analysed, directory = built(name)
            build_library(directory)
            cache[name] = (analysed, compare(analysed.system, directory))
        return cache[name]
    return get


@pytest.mark.parametrize("name", FIGURE_SPECS)
def test_mujoco_model_has_the_dynamics_of_the_spec(name, built):
    """MuJoCo's inverse dynamics M q̈ + h + g and its sites equal the NumPy
    reference's (Lagrangian, Christoffel symbols) at random states."""
    analysed, directory = built(name)
    system = analysed.system
    model = mujoco.MjModel.from_xml_path(str(directory / f"{name}.xml"))
    assert (model.nq, model.nu, model.opt.timestep) == (system.m, system.m, system.step)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    for _ in range(20):
        theta, dtheta, ddtheta = (rng.uniform(-np.pi, np.pi, system.m), rng.uniform(-2, 2, system.m),
                                  rng.uniform(-5, 5, system.m))
        data.qpos[:], data.qvel[:], data.qacc[:] = theta, dtheta, ddtheta
        mujoco.mj_inverse(model, data)
        M, h, g = ref.dynamics_terms(system, theta, dtheta)
        expected = M @ ddtheta + h + g
        assert np.max(np.abs(data.qfrc_inverse - expected) / (1 + np.abs(expected))) <= 1e-12
        pose = ref.pose(system, theta)
        for arm in system.arms:
            site = data.site(arm.name).xpos
            assert np.max(np.abs(site[:2] - ref.point(pose, arm.link, arm.distance))) <= 1e-12
            assert site[2] == 0.0


@pytest.mark.parametrize("name", FIGURE_SPECS[:1])
def test_binding_calls_the_generated_controller_without_heap(name, built):
    """τ, ṡ and X*(t) through ctypes equal the reference; the library
    references no allocator."""
    analysed, directory = built(name)
    system = analysed.system
    build_library(directory)
    library = directory / f"libfmcc_{name}.so"
    undefined = subprocess.run(["nm", "-u", "-D", str(library)], capture_output=True, text=True,
                               check=True).stdout.split()
    assert not {"malloc", "calloc", "realloc", "free"} & set(undefined)
    binding = load_binding(directory, name)
    assert (binding.M, binding.N) == (system.m, system.n)
    controller = binding.Controller()
    assert controller.s == system.s0
    np.testing.assert_allclose(controller.desired(0.0), ref.desired(system, 0.0).ravel(), rtol=0, atol=1e-15)
    rng = np.random.default_rng(7)
    for _ in range(20):
        theta, dtheta = rng.uniform(-np.pi, np.pi, system.m), rng.uniform(-2, 2, system.m)
        xdes = rng.uniform(-1.5, 1.5, (system.n, 2))
        tau, sdot = controller.control(theta, dtheta, xdes.ravel())
        expected = ref.control(system, theta, dtheta, system.s0, xdes)
        np.testing.assert_allclose(tau, expected.tau, rtol=1e-9, atol=1e-9)
        assert abs(sdot - expected.sdot) <= 1e-9 * (1 + abs(expected.sdot))
    before = controller.s
    controller.step(system.q0, np.ones(system.m), controller.desired(0.0), 0.01)
    assert controller.s != before  # step integrates s (eq. 19)


@pytest.mark.parametrize("name", FIGURE_SPECS)
def test_mujoco_closed_loop_ends_where_fmcc_simulator_ends(name, loop):
    analysed, result = loop(name)
    assert result["q_difference"] <= Q_TOLERANCE, result
    assert result["x_difference"] <= X_TOLERANCE, result
    # at rest on MuJoCo too (the harness' own check, eq. 20)
    assert result["final_speed"] <= analysed.system.settle_speed, result


@pytest.mark.parametrize("name", sorted(REDUNDANT_TOLERANCE))
def test_redundant_cases_reach_their_goals_on_mujoco(name, loop):
    """Eq. 23 on MuJoCo: every end point of 3(a), 3(b), 3(c) and 5(a) within
    the bound of tests/virtual_arms/test_virtual_arms.py."""
    _, result = loop(name)
    assert max(result["end_point_errors"].values()) <= REDUNDANT_TOLERANCE[name], result


def test_fig3a_turns_joint_3_through_minus_pi_on_mujoco(loop):
    """The overlap of links 2 and 3 in Fig. 3(a) happens on MuJoCo too."""
    _, fig3a = loop("planar3_fig3a")
    assert fig3a["final_q"][2] < -np.pi


def test_a_moving_goal_is_tracked_the_same_way_on_mujoco(tmp_path):
    """X*(t) from the generated C (``desired`` through the binding): with Fig.
    3(a)'s arm following an ellipse for 3 s, MuJoCo ends where fmcc's simulator
    ends (measured 5.8e-6 rad, 7.9e-7 m over 5 s; the hand lags 0.19 m behind
    the moving goal on both plants)."""
    text = (ROOT / "specs" / "planar3_fig3a.yaml").read_text()
    text = text.replace("name: planar3_fig3a", "name: moving_goal").replace(
        "desired: [0.0, 1.5]", "desired: [\"0.5*cos(t)\", \"1.0 + 0.3*sin(2*t)\"]").replace(
        "duration: 10.0", "duration: 3.0")
    spec = tmp_path / "moving_goal.yaml"
    spec.write_text(text)
    result = compare_spec(spec)
    assert result["q_difference"] <= Q_TOLERANCE, result
    assert result["x_difference"] <= X_TOLERANCE, result
    t = 3.0
    assert np.allclose(result["fmcc_final_x"], result["final_x"], atol=X_TOLERANCE)
    assert result["end_point_errors"]["hand"] > 0.01  # the goal moved: not a rest point
    goal = np.array([0.5 * np.cos(t), 1.0 + 0.3 * np.sin(2 * t)])
    assert np.isclose(np.linalg.norm(np.array(result["final_x"]) - goal), result["end_point_errors"]["hand"])


def test_simulate_plant_mujoco_json():
    run = subprocess.run([sys.executable, "-m", "fmcc", "simulate", str(ROOT / "specs" / "planar3_fig3b.yaml"),
                          "--plant", "mujoco", "--json"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    import json
    result = json.loads(run.stdout)
    assert result["plant"] == "mujoco" and len(result["final_q"]) == 3
    assert result["q_difference"] <= Q_TOLERANCE


def test_plant_mujoco_refuses_csv_and_plot(tmp_path):
    csv = tmp_path / "t.csv"
    run = subprocess.run([sys.executable, "-m", "fmcc", "simulate", str(ROOT / "specs" / "planar3_fig3a.yaml"),
                          "--plant", "mujoco", "--csv", str(csv)], capture_output=True, text=True)
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1
    assert not csv.exists()
