"""The whitelisted expression parser."""

import casadi as ca
import pytest
import sympy as sp

from fmcc.errors import SpecError
from fmcc.spec import expr

NAMES = {"x_A", "x_B", "q1"}


def sym(text):
    node = expr.parse(text, NAMES, ("f",))
    return expr.to_sympy(node, {n: sp.Symbol(n) for n in NAMES})


def test_precedence_and_associativity():
    x = sp.Symbol("x_A")
    assert sym("-x_A^2") == -x ** 2
    assert sym("2^3^2") == 512          # right-associative
    assert sym("x_A - x_B - q1") == x - sp.Symbol("x_B") - sp.Symbol("q1")
    assert sym("(x_A + x_B)/2") == (x + sp.Symbol("x_B")) / 2
    assert sym("1e-3*x_A") == x / 1000  # decimal literals stay exact
    assert sym("0.1") == sp.Rational(1, 10)


def test_casadi_backend_matches_sympy():
    node = expr.parse("atan2(q1, 2) + sqrt(x_A^2 + 1)*cos(q1) - min(x_B, 0.5)", NAMES, ())
    env = {n: ca.SX.sym(n) for n in sorted(NAMES)}
    f = ca.Function("f", [env[n] for n in sorted(NAMES)], [expr.to_casadi(node, env)])
    value = float(f(0.3, 0.7, 0.2))   # sorted: q1, x_A, x_B
    exact = sym("atan2(q1, 2) + sqrt(x_A^2 + 1)*cos(q1) - min(x_B, 0.5)")
    assert value == pytest.approx(float(exact.subs({"q1": 0.3, "x_A": 0.7, "x_B": 0.2})), rel=1e-14)


@pytest.mark.parametrize("text, column, words", [
    ('__import__("os")', 11, "unexpected character"),
    ("x_A.real", 3, "unexpected character"),
    ("lambda: 1", 6, "unexpected character"),
    ("x_C + 1", 0, "unknown name 'x_C'"),
    ("foo(x_A)", 0, "not an allowed function"),
    ("x_A +", 5, "expected a number"),
    ("sin", 0, "needs arguments"),
    ("atan2(x_A)", 0, "takes 2 argument"),
    ("2 x_A", 2, "unexpected 'x_A'"),
    ("((x_A)", 6, "expected ')'"),
    ("x_A ** 2", 4, "the power is '^'"),          # Python's power: point at '^'
    ("x_A * *2", 6, "expected a number"),         # two '*' apart: not a power
])
def test_rejects_with_column(text, column, words):
    with pytest.raises(SpecError) as info:
        expr.parse(text, NAMES, ("functions", 0, "mode"))
    assert words in info.value.message
    assert info.value.column_offset == column
    assert info.value.path == ("functions", 0, "mode")


def test_depth_and_length_limits():
    with pytest.raises(SpecError, match="nesting deeper"):
        expr.parse("(" * 60 + "x_A" + ")" * 60, NAMES, ())
    with pytest.raises(SpecError, match="at most 2000 characters; this one has 2401"):
        expr.parse("x_A+" * 600 + "1", NAMES, ())


def test_numbers_from_yaml():
    assert expr.parse(2.5, NAMES, ()) == expr.Number("2.5")
    with pytest.raises(SpecError):
        expr.parse(True, NAMES, ())
