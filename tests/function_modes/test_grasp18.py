"""The paper's 18-DOF system (Sections IV–V): check, closed loop, the DOB's
role in keeping the modes apart, and agreement of the C harness with the
reference."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from fmcc.schemes.function_modes.engines.c import c_trajectory
from fmcc.schemes.function_modes.scheme import analyse
from fmcc.schemes.function_modes.engines.measure import measure

from conftest import ROOT, run_in_process

SPEC = ROOT / "specs" / "grasp18.yaml"

#: Table I: function → priority, per step
TABLE_I = {
    "step1": {"grasp_compliant": 1, "d_mode2": 2, "d_mode3": 3, "yawing": 4, "pitching": 5,
              "up_down": 6, "theta_mode3": 7, "theta_mode2": 8, "rolling": 9},
    "step2": {"grasp": 1, "d_mode2": 2, "d_mode3": 3, "yawing": 4, "pitching": 5,
              "up_down": 6, "theta_mode3": 7, "theta_mode2": 8, "rolling": 9},
    "step3": {"grasp": 1, "d_mode2": 2, "d_mode3": 3, "yawing": 4, "pitching_compliant": 5,
              "up_down": 6, "theta_mode3": 7, "theta_mode2": 8, "rolling": 9},
    "step4": {"grasp": 1, "d_mode2": 2, "d_mode3": 3, "yawing": 4, "pitching": 5,
              "up_down_compliant": 6, "theta_mode3": 7, "theta_mode2": 8, "rolling": 9},
}
KINDS = {"grasp_compliant": "spring_coupling", "grasp": "grasping", "pitching_compliant":
         "spring_coupling", "up_down_compliant": "spring_coupling"}


@pytest.fixture(scope="module")
def report(analysed_spec):
    """``check --json`` of the worker's analysis (the contract tests run the
    command itself), through JSON as the command prints it."""
    analysed = analysed_spec("grasp18")
    return json.loads(json.dumps(analysed.loaded.scheme.check_report(analysed)))


def test_check_has_four_full_rank_steps_with_table_I(report):
    assert report["M"] == 18 and report["N"] == 18
    assert [r["name"] for r in report["roles"]] == ["step1", "step2", "step3", "step4"]
    for role in report["roles"]:
        assert role["rank"] == 18 and role["rank_ok"]
        assert role["sigma_min"] > 0.1
        assert 0 < role["workspace"]["worst_sigma_min"] <= role["sigma_min"]
        assert role["workspace"]["ok"] and role["workspace"]["threshold"] == 0.01
        priorities = {f["name"]: f["priority"] for f in role["functions"]}
        expected = dict(TABLE_I[role["name"]])
        expected.update({f"sum{j}_{arm}": 10 + 3 * a + j - 1
                         for a, arm in enumerate("ABC") for j in (1, 2, 3)})
        assert priorities == expected
        for f in role["functions"]:
            assert f["kind"] == KINDS.get(f["name"], "velocity" if f["name"].startswith("sum")
                                           else "rigid_coupling")


def test_transformations_are_those_of_the_paper(analysed_spec):
    """vTr: H2 pairs reordered by vSr (eqs. 25–28); aTv: identity on the sum
    motors (eq. 22); fTa rows of T_d, T_θ, T_z (eqs. 18–20)."""
    ir = analysed_spec("grasp18").ir
    vTr = np.array(ir.vTr.tolist(), dtype=float)
    block = np.zeros((6, 6))
    for j in range(3):   # rows s1, s2, s3, q1, q2, q3 over R1, L1, R2, L2, R3, L3
        block[j, 2 * j:2 * j + 2] = [1, 1]
        block[3 + j, 2 * j:2 * j + 2] = [1, -1]
    assert np.array_equal(vTr, np.kron(np.eye(3), block))
    fTa = {f.name: np.array([float(c) for c in f.mode]) for f in ir.functions}
    a = {n: i for i, n in enumerate(ir.a_names)}
    row = lambda **c: np.array([c.get(n, 0.0) for n in ir.a_names])
    assert np.array_equal(fTa["grasp"], row(d_A=1, d_B=1, d_C=1))
    assert np.array_equal(fTa["d_mode2"], row(d_A=1, d_B=-1))
    assert np.array_equal(fTa["theta_mode3"], row(theta_A=1, theta_C=-1))
    assert np.array_equal(fTa["yawing"], row(z_A=-1, z_B=-1, z_C=2))
    assert np.array_equal(fTa["sum2_B"], row(s2_B=1))
    assert a["s1_A"] == 0 and a["d_A"] == 3   # arm order: sums, then d, θ, z (eq. 22)


def test_limits_displace_physically_sensible_functions(report):
    single = {e["exceptions"][0]: e["displaced"][0] for e in report["fallbacks"]
              if len(e["exceptions"]) == 1 and e["role"] == "step2"}
    assert single["yaw_q1_A"] == "rolling"          # yaw moves θ: the rolling mode gives way
    assert single["shoulder_q2_B"] == "up_down"      # pitch joints move z
    assert single["speed_R2_C"] == "sum2_C"          # a motor's speed: its sum motor's velocity
    assert all(e["rank_ok"] for e in report["fallbacks"])
    assert len(report["fallbacks"]) == 4 * (27 + 27 * 26 // 2)


def _c_figures(overrides=()):
    analysed = analyse(SPEC, list(overrides))
    trajectory = c_trajectory(analysed.loaded, lambda: analysed)
    return measure(analysed.ir, trajectory)


@pytest.fixture(scope="module")
def runs():
    """The four steps in closed loop, run by the generated C, with the DOB and without."""
    return _c_figures(), _c_figures(["observers.disturbance.enabled=false"])


@pytest.mark.slow   # two compiles of the 18-DOF system (analysis and gcc): a minute each
def test_modes_stay_independent_with_the_dob_and_not_without(runs):
    with_dob, without_dob = runs
    for step, other in zip(with_dob["steps"], without_dob["steps"]):
        if step["interference_ratio"] is None:
            continue
        assert step["interference_ratio"] <= 0.02, step
        assert other["interference_ratio"] > 3 * step["interference_ratio"], (step, other)


@pytest.mark.slow   # two compiles of the 18-DOF system (analysis and gcc): a minute each
def test_grasp_holds_and_switches_are_bumpless(runs):
    figures, _ = runs
    (check,) = figures["checks"]
    # the estimate within 2 N (docs/grasp18.md), the plant's true grasp within
    # the spec's 6 N: the 15 rad/s observer lags the push (issue 28)
    assert check["passed"] and check["estimate_worst_error"] <= 2.0 and check["plant_worst_error"] <= 6.0
    for step in figures["steps"][2:]:
        assert step["grasp_force_error"] < 0.2
    latched = [s for s in figures["switches"] if s["latched_only"]]
    assert len(latched) == 2
    assert all(s["current_jump"] < 0.1 * figures["largest_other_current_jump"] for s in latched)
    assert figures["bad_steps"] == 0


def test_check_reports_where_the_fallback_answer_changes(report):
    # (at numerics.fallback_tolerance 1e-2, shoulder_q2_A in step2 listed a
    # 'rolling' alternative in the thin band about q1 = 0; at 0.1 that
    # substitution is too poorly conditioned to pass: docs/design-choices.md)
    (entry,) = [e for e in report["fallbacks"]
                if e["role"] == "step3" and e["exceptions"] == ["forearm_q3_B"]]
    assert entry["displaced"] == ["up_down"]
    assert {tuple(a["displaced"]) for a in entry["alternatives"]} >= {("theta_mode2",), ("rolling",)}
    assert all(len(a["q_v"]) == 18 for a in entry["alternatives"])


def test_step_at_the_singular_set_stays_finite_and_says_so(built):
    """With both links of arm A aligned (q3 = q2) aTv is singular: the C step
    must return a status and finite, bounded currents, as the reference does."""
    from fmcc.schemes.function_modes.constants import STATUS_BITS
    from fmcc.schemes.function_modes.verify.vectors import _line, random_states
    analysed, directory = built("grasp18")
    ir = analysed.ir
    vTr = np.array(ir.vTr.tolist(), dtype=float)
    q2, q3 = ir.v_names.index("q2_A"), ir.v_names.index("q3_A")
    cases = []
    for state, q, ref in random_states(ir, analysed.tuning, 50, seed=3):
        q_v = vTr @ q
        q_v[q3] = q_v[q2]
        cases.append((state, np.linalg.solve(vTr, q_v), ref))
    lines = "".join(_line(*case) + "\n" for case in cases)
    result = subprocess.run([str(directory / "harness"), "--vectors"], input=lines,
                            capture_output=True, text=True, check=True)
    singular = STATUS_BITS["SINGULAR"] | STATUS_BITS["FORCE_SINGULAR"]
    limits = np.array([m.current_limit for m in ir.motors])
    for line in result.stdout.splitlines():
        fields = line.split()
        status, current = int(fields[0]), np.array(fields[1:1 + ir.M], dtype=float)
        assert status & singular, status
        assert np.all(np.isfinite(current)) and np.all(np.abs(current) <= limits)


@pytest.mark.slow   # a minute each: the default tier stays well under 10 minutes
def test_limits_that_admit_the_singular_set_are_flagged():
    """Widen the forearm's range so that q3 = q2 can be reached: the sampled
    σ_min falls below the threshold and check fails (exit 1)."""
    result = run_in_process("check", SPEC, "--json", "--set", "limits.2.upper=1.5")
    assert result.returncode == 1
    roles = json.loads(result.stdout)["roles"]
    assert all(not r["workspace"]["ok"] and r["workspace"]["worst_sigma_min"] < 0.01 for r in roles)


def test_check_reports_the_singular_set(report):
    """det J_i = 0 where the links align (q3 = q2) or the reach vanishes."""
    blocks = report["singular_set"]
    assert [b["coordinates"] for b in blocks] == [[f"d_{a}", f"theta_{a}", f"z_{a}"] for a in "ABC"]
    for arm, block in zip("ABC", blocks):
        assert set(block["factors"]) == {f"sin(q2_{arm} - q3_{arm})", f"cos(q2_{arm}) + cos(q3_{arm})"}


def test_a_determinant_is_simplified_across_its_factors():
    """Each factor simplified alone would keep (1 − sin x)(1 + sin x)/cos² x,
    two singular factors of what is 1 (the review of the factor-by-factor
    simplification); the product is simplified as a whole after."""
    import sympy as sp
    from fmcc.schemes.function_modes.analysis.singular import _simplified_by_factor
    x, y = sp.symbols("x y")
    assert _simplified_by_factor((1 - sp.sin(x)) * (1 + sp.sin(x)) / sp.cos(x) ** 2) == 1
    assert _simplified_by_factor(sp.sin(x) ** 2 * sp.cos(y) + sp.cos(x) ** 2 * sp.cos(y)) == sp.cos(y)


#: with the limits widened out of the way
LIMITS_OFF = ("limits.0.lower=-10", "limits.0.upper=10", "limits.1.lower=-10", "limits.1.upper=10",
              "limits.2.lower=-10", "limits.2.upper=10", "limits.3.lower=-1000", "limits.3.upper=1000")


@pytest.mark.slow   # a minute each: the default tier stays well under 10 minutes
def test_closed_loop_into_the_singular_set_stays_finite_and_says_so(tmp_path):
    """Issue 4: with the limits off, ``harness --singular`` moves the step-1
    references to a configuration on the singular set of fTr. The closed loop
    gets within 1e-3 of it (σ_min of fTr against 0.30 at the nominal pose);
    all the way, and there, the currents stay finite and within their
    limits, and the step flags what happens."""
    from fmcc.schemes.function_modes.analysis.rank import evaluate_kinematics
    from fmcc.codegen.write import write_directory
    from fmcc.schemes.function_modes.pipeline import generate_files
    from fmcc.schemes.function_modes.constants import STATUS_BITS
    from fmcc.build import build
    analysed = analyse(SPEC, LIMITS_OFF)
    directory = tmp_path / "generated"
    write_directory(generate_files(analysed), directory)
    build(directory)
    csv = tmp_path / "singular.csv"
    run = subprocess.run([str(directory / "harness"), "--singular", str(csv)],
                         capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip().endswith("2 passed, 0 failed"), run.stdout
    ir = analysed.ir
    data = np.loadtxt(csv, delimiter=",")
    status, q_r, current = data[:, 1].astype(int), data[:, 2:2 + ir.M], data[:, 2 + ir.M:]
    limits = np.array([m.current_limit for m in ir.motors])
    assert np.all(np.isfinite(current)) and np.all(np.abs(current) <= limits + 1e-12)
    rows = list(ir.roles[0].functions)

    def sigma(q):
        T_F = evaluate_kinematics(analysed.derived, q)["T_F"].reshape(len(ir.functions), ir.M)
        return np.linalg.svd(T_F[rows], compute_uv=False)[-1]
    sigmas = np.array([sigma(q) for q in q_r[::5]])
    closest = int(np.argmin(sigmas)) * 5
    assert sigma(q_r[0]) > 0.1 and sigmas.min() < 1e-3, sigmas.min()
    flags = STATUS_BITS["SINGULAR"] | STATUS_BITS["FORCE_SINGULAR"] | STATUS_BITS["SATURATED"]
    assert status[closest] & flags, status[closest]
