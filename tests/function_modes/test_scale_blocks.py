"""Issue 6 follow-up: the fallback table of independent blocks
(fmcc/schemes/function_modes/analysis/independent.py) derives a set of limits in different blocks
from its per-block subsets; the answers equal the full computation's."""

from __future__ import annotations

import numpy as np
import pytest

from fmcc.schemes.function_modes.fallback.search import run_fallback
from fmcc.schemes.function_modes.analysis.independent import combine, role_blocks, row_blocks
from fmcc.schemes.function_modes.analysis.rank import evaluate_kinematics
from fmcc.schemes.function_modes.analysis.table import fallback_table
from fmcc.codegen.casadi_c import group_output_stores
from fmcc.schemes.function_modes.fallback.linalg import substitution_passes
from fmcc.schemes.function_modes.scheme import analyse
from fmcc.schemes.function_modes.bench.scale import write_scaled_spec



@pytest.fixture(scope="module")
def two_cells(tmp_path_factory):
    return analyse(write_scaled_spec(2, tmp_path_factory.mktemp("x2") / "x2.yaml")).derived


def _nominal_rows(derived, role):
    ir = derived.ir
    T_F = evaluate_kinematics(derived, ir.nominal_q_r)["T_F"].reshape(len(ir.functions), ir.M)
    return T_F[list(role.functions), :]


def _answer_at(derived, role, limits, q_v):
    """The full M×M procedure for ``limits`` at ``q_v``: the displaced
    names, or () where some limit finds no room."""
    ir = derived.ir
    kin = evaluate_kinematics(derived, np.linalg.solve(np.array(ir.vTr.tolist(), dtype=float), q_v))
    T_F = kin["T_F"].reshape(len(ir.functions), ir.M)
    T_L = kin["T_L"].reshape(len(ir.limits), ir.M)
    functions = list(role.functions)
    result = run_fallback(list(T_F[functions, :]), [T_L[i] for i in limits], limits,
                          lambda rows, slot: substitution_passes(np.array(rows), slot, ir.fallback_tolerance))
    return tuple(ir.functions[functions[s.slot]].name for s in result.substitutions) if result.ok else ()


def test_two_cells_are_two_blocks_of_three_limits(two_cells):
    blocks = row_blocks(two_cells)
    role = two_cells.ir.roles[0]
    of_limit = role_blocks(two_cells, role, blocks, _nominal_rows(two_cells, role))
    assert of_limit is not None
    assert len(set(blocks[2])) == 2 and len(set(blocks[3])) == 2
    assert of_limit[:3] == [of_limit[0]] * 3 and of_limit[3:] == [of_limit[3]] * 3
    assert of_limit[0] != of_limit[3]


@pytest.mark.parametrize("spec", ["grasp18", "two_robot_1d"])
def test_one_block_specs_are_not_decomposed(spec, analysed_spec):
    derived = analysed_spec(spec).derived
    blocks = row_blocks(derived)
    assert all(role_blocks(derived, role, blocks, _nominal_rows(derived, role)) is None
               for role in derived.ir.roles)


def test_derived_sets_equal_the_full_computation(two_cells):
    derived = two_cells
    ir = derived.ir
    role = ir.roles[0]
    index = {l.name: l.index for l in ir.limits}
    full = fallback_table(derived, decompose=False)
    fast = fallback_table(derived)
    assert [e.exceptions for e in fast] == [e.exceptions for e in full]
    crossing = 0
    for a, b in zip(fast, full):
        assert (a.role, a.displaced, a.rank_ok, a.exact, a.failed) == \
            (b.role, b.displaced, b.rank_ok, b.exact, b.failed)
        limits = tuple(index[n] for n in a.exceptions)
        if len(limits) == 2 and limits[0] < 3 <= limits[1]:
            crossing += 1
            # the full computation's answers elsewhere are the unions of the
            # single answers there, and the derived ones hold where stated
            for names, q_v in b.alternatives:
                singles = [_answer_at(derived, role, (i,), q_v) for i in limits]
                assert names == (() if () in singles else sum(singles, ()))
            for names, q_v in a.alternatives:
                assert _answer_at(derived, role, limits, np.array(q_v)) == names
        else:
            assert a.alternatives == b.alternatives
    assert crossing == 9


def test_combine_takes_one_answer_per_block_at_merged_configurations():
    of_limit, coordinates, nominal = [10, 20], [10, 10, 20, 20], (0.0, 0.0, 0.0, 0.0)
    parts = {(0,): (((0, "a"),), (), ((("b",), (1.0, 2.0, 9.0, 9.0)),)),
             (1,): (((1, "c"),), (), (((), (9.0, 9.0, 3.0, 4.0)),))}
    substitutions, failed, alternatives = combine(parts, (0, 1), nominal, coordinates, of_limit)
    assert substitutions == ((0, "a"), (1, "c")) and failed == ()
    assert alternatives == (((), (0.0, 0.0, 3.0, 4.0)), (("b", "c"), (1.0, 2.0, 0.0, 0.0)))
    parts[(1,)] = ((), (1,), ())
    substitutions, failed, alternatives = combine(parts, (0, 1), nominal, coordinates, of_limit)
    assert substitutions == ((0, "a"),) and failed == (1,)
    assert alternatives == (((), (1.0, 2.0, 0.0, 0.0)),)


def test_output_stores_are_grouped_per_run_of_one_result():
    source = "\n".join(["  a1=sin(a0);",
                        "  if (res[1]!=0) res[1][0]=a1;",
                        "  if (res[1]!=0) res[1][1]=a1;",
                        "  if (res[2]!=0) res[2][0]=a0;",
                        "  a2=(a1*a1);",
                        "  if (res[1]!=0) res[1][2]=a2;"])
    assert group_output_stores(source).split("\n") == [
        "  a1=sin(a0);",
        "  if (res[1]!=0) {", "    res[1][0]=a1;", "    res[1][1]=a1;", "  }",
        "  if (res[2]!=0) res[2][0]=a0;",
        "  a2=(a1*a1);",
        "  if (res[1]!=0) res[1][2]=a2;"]
