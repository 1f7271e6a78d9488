"""Issue 6: the structured step (eq. 7), its rank-one fallback and fmcc bench.

Correctness only: no assertion on a time."""

from __future__ import annotations

import json
from fractions import Fraction

import numpy as np
import pytest

from fmcc.cli import main
from fmcc.schemes.function_modes.derive.structure import exact_inverse
from fmcc.schemes.function_modes.scheme import analyse
from fmcc.bench import deepest_stack
from fmcc.schemes.function_modes.bench.scale import scaled_spec, write_scaled_spec
from fmcc.schemes.function_modes.verify.vectors import compare

from conftest import ROOT


def test_grasp18_has_the_structure_of_eq_7(analysed_spec):
    derived = analysed_spec("grasp18").derived
    s = derived.structure
    assert s is not None
    assert sorted(len(b.rows) for b in s.blocks) == [1] * 9 + [3] * 3
    ir = derived.ir
    fTa = [[Fraction(str(v)) for v in row] for row in ir.fTa_all.tolist()]
    for role, inverse in zip(ir.roles, s.role_inverses):
        C = [fTa[f] for f in role.functions]
        # exact: C⁻¹ C = I in rationals, not to rounding
        for i, row in enumerate(inverse):
            product = [sum((v * C[j][k] for j, v in row), Fraction(0)) for k in range(ir.M)]
            assert product == [Fraction(int(i == k)) for k in range(ir.M)]


def test_exact_inverse_refuses_a_singular_matrix():
    assert exact_inverse([[Fraction(1), Fraction(2)], [Fraction(2), Fraction(4)]]) is None
    assert exact_inverse([[Fraction(2), Fraction(0)], [Fraction(0), Fraction(4)]]) == \
        (((0, Fraction(1, 2)),), ((1, Fraction(1, 4)),))


@pytest.mark.parametrize("name", ["grasp18", "two_robot_1d"])
def test_structured_step_agrees_with_the_dense_reference_with_limits_active(name, built):
    """Another seed than test_generated_c's: the structured C step, its
    Sherman–Morrison updates and the denominator screen against the NumPy
    reference (dense eliminations, the compile-time table's pivot test)."""
    analysed, directory = built(name)
    result = compare(directory, analysed.ir, analysed.tuning, count=600, seed=11)
    assert result.max_relative_error <= 1e-9, result
    assert result.status_mismatches == 0, result
    assert result.displacement_mismatches == 0, result


def test_deepest_stack_follows_the_worst_call_path():
    graph = ('node: { title: "a" label: "a\\nf.c:1:1\\n100 bytes (static)" }\n'
             'node: { title: "b" label: "b\\nf.c:2:1\\n10 bytes (static)" }\n'
             'node: { title: "c" label: "c\\nf.c:3:1\\n50 bytes (static)" }\n'
             'edge: { sourcename: "a" targetname: "b" label: "" }\n'
             'edge: { sourcename: "a" targetname: "c" label: "" }\n'
             'edge: { sourcename: "b" targetname: "c" label: "" }\n')
    assert deepest_stack([graph], "a") == 160


def test_bench_json_has_the_design_keys(capsys):
    assert main(["bench", str(ROOT / "specs" / "two_robot_1d.yaml"), "--json", "--steps", "3000"]) == 0
    figures = json.loads(capsys.readouterr().out)
    for key in ("step_ns_median", "step_ns_p999", "step_pl_ns_median", "dense_lu_ns_median",
                "numpy_ns_median", "compile_s", "gcc_s", "code_bytes", "state_bytes", "stack_bytes"):
        assert isinstance(figures[key], (int, float)) and figures[key] > 0, key
    assert figures["steps"] == 3000 and figures["pl_steps"] > 0
    # the noise loop is calibrated to the step's median (not folded away by gcc)
    assert 0.5 * figures["step_ns_median"] <= figures["noise_ns_median"] <= 2 * figures["step_ns_median"]
    assert figures["noise_ns_p999"] >= figures["noise_ns_median"]


def test_scaled_spec_copies_the_cell(tmp_path):
    spec = scaled_spec(2)
    assert len(spec["arms"]) == 6 and len(spec["functions"]) == 36
    assert sorted(spec["roles"][0]["functions"].values()) == list(range(1, 37))
    analysed = analyse(write_scaled_spec(2, tmp_path / "x2.yaml"))
    assert analysed.ir.M == 36 and analysed.derived.structure is not None
    assert all(r.rank_ok for r in analysed.ranks)
    assert np.all([e.rank_ok for e in analysed.fallbacks])


def test_substitution_test_is_the_rank_one_denominator_test():
    """The compile-time test on the trial matrix T and the run-time form on
    the matrix B before the substitution, |d| > tol |l| |B⁻¹ e_s| with the
    Sherman–Morrison denominator d = l · B⁻¹ e_s, give the same answers,
    on well-conditioned, nearly singular and exactly singular trials."""
    from fmcc.schemes.function_modes.fallback.linalg import substitution_passes
    rng = np.random.default_rng(3)
    answers = set()
    for case in range(300):
        B = rng.normal(size=(6, 6))
        s = int(rng.integers(6))
        others = np.delete(B, s, axis=0)
        # a row in the others' span, tilted out of it by a chosen sine
        inside = rng.normal(size=5) @ others
        normal = np.linalg.solve(B, np.eye(6)[s])
        normal /= np.linalg.norm(normal)
        sine = [0.0, 1e-6, 5e-4, 2e-3, 0.3][case % 5]
        l = inside / np.linalg.norm(inside) * np.sqrt(1 - sine ** 2) + sine * normal
        T = B.copy()
        T[s] = l
        c = np.linalg.solve(B, np.eye(6)[s])
        d = l @ c
        rank_one = abs(d) > 1e-3 * np.linalg.norm(l) * np.linalg.norm(c)
        assert substitution_passes(T, s, 1e-3) == rank_one, (case, sine)
        answers.add(rank_one)
    assert answers == {True, False}


def test_first_substitution_answers_as_the_trial_by_trial_test():
    """All candidates at once from B⁻¹ (the compile-time table's and the
    reference's form) chooses the slot that testing each trial matrix alone
    chooses: on well-conditioned B, on B with two equal rows (singular, yet
    replacing one of them restores the rank) and on B with a nearly
    dependent row (beyond the condition limit: each trial is solved)."""
    from fmcc.schemes.function_modes.fallback.search import first_acceptable
    from fmcc.schemes.function_modes.fallback.linalg import first_substitution, substitution_passes
    rng = np.random.default_rng(5)
    chosen = set()
    for case in range(300):
        n = 6
        B = rng.normal(size=(n, n))
        kind = case % 3
        if kind == 1:
            B[4] = B[2]
        elif kind == 2:
            B[4] = B[2] + 1e-10 * rng.normal(size=n)
        # a row mostly within the span of a few rows: some slots pass, some fail
        row = rng.normal(size=3) @ B[rng.choice(n, 3, replace=False)] + 1e-3 * rng.normal(size=n)
        candidates = [s for s in range(n - 1, -1, -1) if rng.random() > 0.2]
        tolerance = [1e-2, 1e-3][case % 2]

        def passes(s):
            trial = B.copy()
            trial[s] = row
            return substitution_passes(trial, s, tolerance)
        expected = first_acceptable(candidates, passes)
        assert first_substitution(B, row, candidates, tolerance) == expected, case
        chosen.add((kind, expected is None))
    # every kind of B, with a slot found and with none
    assert chosen == {(k, none) for k in range(3) for none in (False, True)}


def test_a_spec_without_the_structure_keeps_the_dense_path(tmp_path):
    """The general path: with no structure (as for a spec whose aTv has a
    non-square block) the generated step is the dense one, compiles clean
    and agrees with the reference, limits and all."""
    import dataclasses

    from fmcc.build import build
    from fmcc.codegen.write import write_directory
    from fmcc.schemes.function_modes.emit.generate import generate
    from fmcc.schemes.function_modes.pipeline import plan_harness

    analysed = analyse(ROOT / "specs" / "two_robot_1d.yaml")
    dense = dataclasses.replace(analysed, derived=dataclasses.replace(
        analysed.derived, structure=None, step_kinematics=None))
    files = generate(dense, plan_harness(dense))
    source = files["fmcc_two_robot_1d.c"]
    assert "step_structured" not in source and "step_dense" in source
    write_directory(files, tmp_path / "generated")
    build(tmp_path / "generated")
    result = compare(tmp_path / "generated", analysed.ir, analysed.tuning, count=300, seed=5)
    assert result.max_relative_error <= 1e-9, result
    assert result.status_mismatches == 0 and result.displacement_mismatches == 0, result
