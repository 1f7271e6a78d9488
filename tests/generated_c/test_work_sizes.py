"""The work arrays a generated caller declares for a CasADi function are the
sizes the emitted function itself reports (its ``SYMBOL_work``), at least 1
(C has no arrays of size 0): never the sizes of the function before CasADi's
code generation, which counts work that the emitted C keeps in local
variables (fmcc.codegen.casadi_c.emitted_call)."""

from __future__ import annotations

import re

import casadi as ca
import pytest

from fmcc.codegen.casadi_c import emitted_call, generate_casadi
from fmcc.scheme import compile_files

from conftest import SPEC_NAMES

#: what CasADi's ``SYMBOL_work`` writes
_WORK = re.compile(r"int (?P<symbol>\w+)_work\([^)]*\) \{\s*"
                   r"if \(sz_arg\) \*sz_arg = (\d+);\s*if \(sz_res\) \*sz_res = (\d+);\s*"
                   r"if \(sz_iw\) \*sz_iw = (\d+);\s*if \(sz_w\) \*sz_w = (\d+);")
#: a caller's four work arrays, then the call they serve
_CALLER = re.compile(r"\*arg\[(\d+)\];\s*[\w ]+\*res\[(\d+)\];\s*[\w ]+ iw\[(\d+)\];\s*[\w ]+ w\[(\d+)\];"
                     r"(?:(?!\*arg\[).)*?\b(?P<symbol>\w+)\(arg, res, iw, w, 0\)", re.DOTALL)


def _reported(files: dict[str, str]) -> dict[str, tuple[int, ...]]:
    return {m["symbol"]: tuple(int(m[k]) for k in (2, 3, 4, 5))
            for text in files.values() for m in _WORK.finditer(text)}


@pytest.mark.parametrize("name", SPEC_NAMES)
def test_every_caller_declares_the_sizes_the_emitted_function_reports(name, analysed_spec):
    files = compile_files(analysed_spec(name))
    reported = _reported(files)
    assert reported, "no CasADi function in the generated files"
    callers = [(m["symbol"], tuple(int(m[k]) for k in (1, 2, 3, 4)))
               for file, text in files.items() if file.endswith(".c")
               for m in _CALLER.finditer(text) if m["symbol"] in reported]
    assert callers, "no caller of a CasADi function found"
    for symbol, declared in callers:
        needed = tuple(max(1, size) for size in reported[symbol])
        assert declared == needed, f"{symbol}: declares {declared}, its C reports {reported[symbol]}"


def test_the_emitted_sizes_are_those_of_the_c_not_of_the_function():
    """An SX function's C keeps its work in locals: CasADi's sz_w counts
    them, the emitted code asks for none."""
    x = ca.SX.sym("x", 3)
    function = ca.Function("f", [x], [ca.sin(x) * ca.cos(x[0]) + x[1] * x[2], ca.dot(x, x)], ["x"], ["y", "n"])
    assert function.sz_w() > 1
    call = emitted_call(function, "fmcc_t_")
    reported = _reported(generate_casadi([function], "fmcc_t_kinematics", "fmcc_t_", "test"))
    assert call.symbol == "fmcc_t_f" and reported["fmcc_t_f"][3] == 0
    assert (call.sz_arg, call.sz_res, call.sz_iw, call.sz_w) == tuple(max(1, s) for s in reported["fmcc_t_f"])
    assert call.sz_w == 1 < function.sz_w()
