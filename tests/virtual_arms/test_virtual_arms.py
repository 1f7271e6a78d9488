"""The virtual-arm scheme (second paper): the generated C run in closed loop
against its properties and the NumPy reference.

Trajectories come from the generated harness (``--csv``), which integrates
the generated dynamics with RK4 at the spec's step; the NumPy reference
(fmcc/schemes/virtual_arms/reference/step.py) integrates the same way and is compared with it.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from fmcc.schemes.virtual_arms.reference import step as ref
from fmcc.schemes.virtual_arms.analysis.cases import classify, stacked_jacobian
from fmcc.schemes.virtual_arms.pipeline import H_TOLERANCE
from fmcc.schemes.virtual_arms.reference.simulate import end_points, rk4_step, initial_state

from conftest import ROOT, VARM_SPECS

VARM_NAMES = [p.stem for p in VARM_SPECS]


def trajectory(built, name, tmp_path):
    """(analysed, columns t | θ | θ̇ | s | H) of the harness' closed-loop run."""
    analysed, directory = built(name)
    csv = tmp_path / f"{name}.csv"
    run = subprocess.run([str(directory / "harness"), "--csv", str(csv)], capture_output=True, text=True)
    assert run.stdout.rstrip().endswith("passed, 0 failed"), run.stdout
    return analysed, np.loadtxt(csv, delimiter=",", skiprows=1)


@pytest.mark.parametrize("name", VARM_NAMES)
def test_H_is_non_increasing_along_the_trajectory(name, built, tmp_path):
    """Eq. 20: dH/dt = −θ̇ᵀBθ̇ − nα|δ| ≤ 0. Tolerance: H_TOLERANCE·max(1, H(0))
    per recorded sample, for RK4's truncation and rounding."""
    analysed, table = trajectory(built, name, tmp_path)
    H = table[:, -1]
    assert analysed.system.desired_constant
    assert np.max(np.diff(H)) <= H_TOLERANCE * max(1.0, abs(H[0]))
    assert H[-1] < 0.5 * H[0], "the energy must actually fall"


#: the redundant figure specs and the largest end-point error |X* − X(t_f)| (m)
#: each must reach (measured with the harness: 2.7e-6, 4.8e-7, 1.1e-8, < 1e-9;
#: docs/virtual-arms.md)
REDUNDANT_TOLERANCE = {"planar3_fig3a": 1e-4, "planar3_fig3b": 1e-5, "planar3_fig3c": 1e-6,
                       "planar5_fig5a": 1e-6}


@pytest.mark.parametrize("name", sorted(REDUNDANT_TOLERANCE))
def test_redundant_case_every_end_point_converges(name, built, tmp_path):
    """Eq. 23: in the redundant case every virtual end point reaches its goal —
    with Q1 (3a), with Q2 and Q3 once λ has decayed (3b, 3c: eqs. 17–19), and
    with a virtual arm on joint 3 beside the hand (5a)."""
    analysed, table = trajectory(built, name, tmp_path)
    system = analysed.system
    assert [c.case for c in analysed.cases] == ["redundant", "redundant"]
    final = end_points(system, table[-1, 1:1 + system.m])
    errors = np.linalg.norm(final - ref.desired(system, 0.0), axis=1)
    assert np.max(errors) < REDUNDANT_TOLERANCE[name], errors


def weighted_error(system, theta) -> float:
    """E of eq. 13 at t = 0."""
    x, _ = stacked_jacobian(system, theta)
    weights = np.concatenate([a.W for a in system.arms])
    e = ref.desired(system, 0.0).ravel() - x
    return 0.5 * float(e @ (weights * e))


@pytest.mark.parametrize("name", ["planar5_fig5b", "planar5_fig5c"])
def test_over_constrained_case_settles_at_the_weighted_least_squares_point(name, built, tmp_path):
    """Eq. 24 at the final point of the run: with dX_v = X_v(t_f) − X_v(0) and
    dX_v* = X_v* − X_v(0), the part of dX_v that (J_vᵀW)⁺(J_vᵀW) keeps equals
    that of dX_v* (the rest is the free z term); and the weighted error E is a
    local minimum there (no small joint motion lowers it)."""
    analysed, table = trajectory(built, name, tmp_path)
    system = analysed.system
    assert analysed.cases[1].case == "over-constrained"
    theta = table[-1, 1:1 + system.m]
    x, J = stacked_jacobian(system, theta)
    x0, _ = stacked_jacobian(system, np.array(system.q0))
    W = np.diag(np.concatenate([a.W for a in system.arms]))
    JtW = J.T @ W
    keep = np.linalg.pinv(JtW) @ JtW
    dX, dX_star = x - x0, ref.desired(system, 0.0).ravel() - x0
    assert np.linalg.norm(keep @ (dX - dX_star)) <= 1e-4 * np.linalg.norm(keep @ dX_star)
    E = weighted_error(system, theta)
    rng = np.random.default_rng(3)
    for _ in range(50):
        v = rng.normal(size=system.m)
        v *= 1e-3 / np.linalg.norm(v)
        assert weighted_error(system, theta + v) >= E - 1e-9 * E
    errors = np.linalg.norm((ref.desired(system, 0.0).ravel() - x).reshape(-1, 2), axis=1)
    assert np.max(errors) > 0.05, "over-constrained: not every goal can be met"


def test_fig3a_rotates_the_third_joint_far_and_fig3b_3c_do_not(built, tmp_path):
    """Section 4.1: with Q1 the third joint turns through −π (links 2 and 3
    overlap); Q2 and Q3 keep it clear."""
    travel = {}
    for name in ("planar3_fig3a", "planar3_fig3b", "planar3_fig3c"):
        _, table = trajectory(built, name, tmp_path)
        theta3 = table[:, 3]
        travel[name] = (theta3.min(), theta3.max())
    assert travel["planar3_fig3a"][0] < -np.pi
    for name in ("planar3_fig3b", "planar3_fig3c"):
        assert -np.pi < travel[name][0] and travel[name][1] < np.pi, (name, travel[name])


@pytest.mark.parametrize("name", VARM_NAMES)
def test_generated_c_agrees_with_the_reference_on_random_states(name, built):
    """τ, ṡ, θ̈ and H of the generated C against the NumPy reference, 200 states."""
    analysed, directory = built(name)
    system = analysed.system
    rng = np.random.default_rng(11)
    rows, lines = [], []
    for _ in range(200):
        theta = rng.uniform(-np.pi, np.pi, system.m)
        dtheta = rng.uniform(-2, 2, system.m)
        s = rng.uniform(-2, 2)
        xdes = rng.uniform(-1.5, 1.5, (system.n, 2))
        rows.append((theta, dtheta, s, xdes))
        lines.append(" ".join(repr(float(v)) for v in (*theta, *dtheta, s, *xdes.ravel())))
    run = subprocess.run([str(directory / "harness"), "--eval"], input="\n".join(lines) + "\n",
                         capture_output=True, text=True, check=True)
    out = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    assert out.shape == (200, 2 * system.m + 2)
    worst = 0.0
    for (theta, dtheta, s, xdes), row in zip(rows, out):
        c = ref.control(system, theta, dtheta, s, xdes)
        M, h, g = ref.dynamics_terms(system, theta, dtheta)
        ddtheta = np.linalg.solve(M, c.tau - h - g)
        H = ref.energy(system, theta, dtheta, s, xdes)
        expected = np.concatenate([c.tau, [c.sdot], ddtheta, [H]])
        worst = max(worst, float(np.max(np.abs(row - expected) / (1 + np.abs(expected)))))
    assert worst <= 1e-9, worst


def test_harness_trajectory_follows_the_reference_integration(built, tmp_path):
    """The first recorded samples of the C run equal the NumPy RK4 run."""
    analysed, table = trajectory(built, "planar3_fig3b", tmp_path)
    system = analysed.system
    state = initial_state(system)
    steps = system.record_every * 5
    for k in range(steps):
        state = rk4_step(system, k * system.step, state, system.step)
    assert np.max(np.abs(table[5, 1:-1] - state)) < 1e-9


def test_singular_case_names_the_arm_in_conflict(built):
    """An arm on joint 1 (the fixed base) can never move: singular, and named."""
    analysed, _ = built("planar5_fig5a")
    system = analysed.system
    import dataclasses
    base = dataclasses.replace(system.arms[0], name="base", link=0, distance=0.0)
    broken = dataclasses.replace(system, arms=(base, system.arms[1]))
    report = classify(broken, system.q0, "initial")
    assert report.case == "singular"
    assert [a for a, _ in report.conflicts] == ["base"]


def test_over_constrained_case_is_reported_with_its_arms(built):
    analysed, _ = built("planar5_fig5b")
    initial, desired = analysed.cases
    assert initial.case == desired.case == "over-constrained"
    assert initial.rank == 5 and initial.rows == 20
    assert "hand" in [a for a, _ in initial.conflicts]


def run_cli(*args):
    import json
    import sys
    run = subprocess.run([sys.executable, "-m", "fmcc", *args], capture_output=True, text=True)
    return run.returncode, (json.loads(run.stdout) if "--json" in args and run.returncode == 0 else run.stdout), run.stderr


def test_check_json_gives_the_case_per_configuration():
    code, report, _ = run_cli("check", "specs/planar5_fig5b.yaml", "--json")
    assert code == 0
    cases = {c["configuration"]: c["case"] for c in report["configurations"]}
    assert cases == {"initial": "over-constrained", "desired": "over-constrained"}
    code, report, _ = run_cli("check", "specs/planar3_fig3a.yaml", "--json")
    assert {c["case"] for c in report["configurations"]} == {"redundant"}


def test_check_names_the_arm_on_the_base_as_singular(tmp_path):
    spec = tmp_path / "base.yaml"
    text = (ROOT / "specs" / "planar5_fig5a.yaml").read_text()
    spec.write_text(text.replace("attach: {joint: 3}", "attach: {joint: 1}"))
    code, out, err = run_cli("check", str(spec))
    assert code == 0, err
    assert "-> singular" in out and "virtual arm 'joint3' is in conflict" in out


def test_simulate_json_and_plot(tmp_path):
    """The whole run of the generated C from the command line (the run's cache)."""
    plot = tmp_path / "run.png"
    code, figures, err = run_cli("simulate", "specs/planar3_fig3a.yaml",
                                 "--json", "--plot", str(plot), "--csv", str(tmp_path / "run.csv"))
    assert code == 0, err
    assert len(figures["final_q"]) == 3 and len(figures["final_x"]) == 2
    assert figures["H_nonincreasing"] is True
    assert plot.stat().st_size > 10_000
    table = np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=1)
    assert table.shape[1] == 1 + 3 + 3 + 2


def compile_and_build(spec_text: str, tmp_path, name: str):
    """Write a spec, compile it, build its harness: (analysed, directory)."""
    from fmcc.codegen.write import write_directory
    from fmcc.schemes.virtual_arms.pipeline import generate_files
    from fmcc.schemes.virtual_arms.scheme import analyse
    from fmcc.build import build
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(spec_text)
    analysed = analyse(spec)
    directory = tmp_path / name
    write_directory(generate_files(analysed), directory)
    build(directory)
    return analysed, directory


def test_expression_potential_equals_the_built_in_joint_displacement(tmp_path):
    """kind: expression with ½|θ(0) − θ|² written out gives Q2's torques,
    in the reference and in the generated C."""
    text = (ROOT / "specs" / "planar3_fig3b.yaml").read_text()
    q0 = [2.967146, -2.792473, -1.091282]
    written = " + ".join(f"0.5*(q{k + 1} - ({v}))^2" for k, v in enumerate(q0))
    text = text.replace("name: planar3_fig3b", "name: by_expression").replace(
        "  kind: joint_displacement", f"  kind: expression\n  expression: \"{written}\"")
    analysed, directory = compile_and_build(text, tmp_path, "by_expression")
    from fmcc.schemes.virtual_arms.scheme import analyse
    built_in = analyse(ROOT / "specs" / "planar3_fig3b.yaml").system
    system = analysed.system
    rng = np.random.default_rng(2)
    lines, expected = [], []
    for _ in range(20):
        theta, dtheta, s = rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3), rng.uniform(-1, 1)
        xdes = rng.uniform(-1, 1, (1, 2))
        a = ref.control(system, theta, dtheta, s, xdes)
        b = ref.control(built_in, theta, dtheta, s, xdes)
        assert np.allclose(a.tau, b.tau, rtol=1e-12, atol=1e-12) and np.isclose(a.sdot, b.sdot, rtol=1e-12)
        lines.append(" ".join(repr(float(v)) for v in (*theta, *dtheta, s, *xdes.ravel())))
        expected.append(b.tau)
    run = subprocess.run([str(directory / "harness"), "--eval"], input="\n".join(lines) + "\n",
                         capture_output=True, text=True, check=True)
    out = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    assert np.max(np.abs(out[:, :3] - np.array(expected)) / (1 + np.abs(expected))) <= 1e-9


def test_a_desired_trajectory_is_followed_the_same_way_in_c_and_the_reference(tmp_path):
    """X*(t) written as expressions of t: the harness (no H check: eq. 20 needs a
    constant X*) and the NumPy RK4 agree along the first recorded samples."""
    text = (ROOT / "specs" / "planar3_fig3a.yaml").read_text()
    text = text.replace("name: planar3_fig3a", "name: moving_goal").replace(
        "desired: [0.0, 1.5]", "desired: [\"0.5*cos(t)\", \"1.0 + 0.3*sin(2*t)\"]").replace(
        "duration: 10.0", "duration: 0.5")
    analysed, directory = compile_and_build(text, tmp_path, "moving_goal")
    system = analysed.system
    assert not system.desired_constant
    csv = tmp_path / "moving.csv"
    run = subprocess.run([str(directory / "harness"), "--csv", str(csv)], capture_output=True, text=True)
    assert run.returncode == 0 and "H (eq. 11)" not in run.stdout, run.stdout
    assert run.stdout.rstrip().endswith("2 passed, 0 failed")
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    state = initial_state(system)
    for k in range(system.record_every * 10):
        state = rk4_step(system, k * system.step, state, system.step)
    assert np.isclose(table[10, 0], 10 * system.record_every * system.step)
    assert np.max(np.abs(table[10, 1:-1] - state)) < 1e-9
    assert np.allclose(ref.desired(system, 0.7), [[0.5 * np.cos(0.7), 1.0 + 0.3 * np.sin(1.4)]])


def test_cmake_builds_a_virtual_arm_directory(built, tmp_path):
    import shutil
    from fmcc.build import STRICT_FLAGS
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed")
    _, directory = built("planar3_fig3a")
    build_dir = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(directory), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
                    "-DCMAKE_C_FLAGS=" + " ".join(STRICT_FLAGS)], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build_dir)], check=True, capture_output=True)
    run = subprocess.run([str(build_dir / "fmcc_planar3_fig3a_harness")], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.rstrip().endswith("4 passed, 0 failed"), run.stdout


@pytest.mark.parametrize("name", ["planar3_fig3c", "planar5_fig5a"])
def test_manipulability_ceiling_bounds_the_manipulability(name, tmp_path):
    """Q̄ of a maximised Q3 (H = V + E + nλ(Q̄ − Q)) lies above Q at every θ,
    by at least ε, and within a factor 5 of the largest Q sampled (not vacuous)."""
    from fmcc.schemes.virtual_arms.scheme import analyse
    from fmcc.schemes.virtual_arms.resolve.resolve import manipulability_ceiling
    text = (ROOT / "specs" / f"{name}.yaml").read_text()
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(text.replace("  kind: none", "  kind: manipulability"))
    system = analyse(spec).system
    pot = system.potential
    assert pot.sign == -1
    assert pot.ceiling == manipulability_ceiling(system.links, system.arms[pot.arm]) + 2 * pot.epsilon
    rng = np.random.default_rng(5)
    largest = max(ref.potential(system, rng.uniform(-np.pi, np.pi, system.m))[0] for _ in range(2000))
    assert largest <= pot.ceiling - pot.epsilon
    assert pot.ceiling < 5 * largest


def test_only_the_manipulability_can_be_maximised(tmp_path):
    """H needs an upper bound of a maximised Q: another kind is one located line, exit 2."""
    text = (ROOT / "specs" / "planar3_fig3b.yaml").read_text()
    spec = tmp_path / "broken.yaml"
    spec.write_text(text.replace("  kind: joint_displacement", "  kind: joint_displacement\n  maximise: true"))
    code, out, err = run_cli("check", str(spec))
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "potential.maximise: only the manipulability" in lines[0], err
    assert lines[0].startswith(f"{spec}:"), err
