"""The function kinds' laws (fmcc/schemes/function_modes/kinds/): one expression
that prints the C the emitter writes and evaluates what the reference computes.

The laws were written twice before, as a Python lambda and a C format string;
both are frozen here, so that the one expression is held to print the same C
text byte for byte and compute the same value bit for bit. The printed C,
compiled, computes the Python value exactly too (double, no contraction).
"""

from __future__ import annotations

import random
import shutil
import struct
import subprocess
import typing

import pytest

from fmcc.codegen.cfloat import c_number
from fmcc.schemes.function_modes.kinds import KINDS, SIGNALS, command_lines
from fmcc.schemes.function_modes.kinds.law import K_f, K_p, K_v, dx, ref, x
from fmcc.schemes.function_modes.spec import Function

#: the laws as they were written before they were one expression
OLD = {
    "rigid_coupling": (lambda g, x, dx, force, ref, latched: g["K_p"] * (latched - x) - g["K_v"] * dx,
                       "{K_p} * ({latched} - {x}) - {K_v} * {dx}"),
    "spring_coupling": (lambda g, x, dx, force, ref, latched:
                        g["K_p"] * (latched - x) - g["K_v"] * dx + g["K_f"] * force,
                        "{K_p} * ({latched} - {x}) - {K_v} * {dx} + {K_f} * {force}"),
    "position": (lambda g, x, dx, force, ref, latched: g["K_p"] * (ref - x) - g["K_v"] * dx,
                 "{K_p} * ({ref} - {x}) - {K_v} * {dx}"),
    "velocity": (lambda g, x, dx, force, ref, latched: g["K_v"] * (ref - dx),
                 "{K_v} * ({ref} - {dx})"),
    "grasping": (lambda g, x, dx, force, ref, latched: g["K_f"] * (ref + force) - g["K_v"] * dx,
                 "{K_f} * ({ref} + {force}) - {K_v} * {dx}"),
    "force": (lambda g, x, dx, force, ref, latched: g["K_f"] * (ref + force) - g["K_v"] * dx,
              "{K_f} * ({ref} + {force}) - {K_v} * {dx}"),
}
#: (k_x, k_v, k_f) per kind as analysis/stability.py had them
OLD_LINEAR = {
    "position": lambda g: (g["K_p"], g["K_v"], 0.0),
    "rigid_coupling": lambda g: (g["K_p"], g["K_v"], 0.0),
    "spring_coupling": lambda g: (g["K_p"], g["K_v"], g["K_f"]),
    "velocity": lambda g: (0.0, g["K_v"], 0.0),
    "grasping": lambda g: (0.0, g["K_v"], g["K_f"]),
    "force": lambda g: (0.0, g["K_v"], g["K_f"]),
}
#: gains that print in each of c_number's forms (exponent, integral, zero)
SAMPLE_GAINS = [{"K_p": 400.0, "K_v": 40.0, "K_f": 0.02},
                {"K_p": 1.2345678901234567e5, "K_v": 0.0, "K_f": 3e-7},
                {"K_p": 0.1, "K_v": 1e22, "K_f": 1.0}]


def _random_cases(n: int = 300):
    rng = random.Random(26)
    for _ in range(n):
        gains = {name: rng.choice([rng.uniform(0, 1e3), 10 ** rng.uniform(-9, 9), 0.0])
                 for name in ("K_p", "K_v", "K_f")}
        signals = {name: rng.choice([rng.uniform(-1, 1), rng.uniform(-1e6, 1e6), -0.0, 0.0])
                   for name in SIGNALS}
        yield gains, signals


def _used(gains: dict, kind: str) -> dict:
    return {name: gains[name] for name in KINDS[kind].gains()}


def test_every_kind_is_listed_once_with_the_spec_literals():
    union = typing.get_args(Function)[0]
    literals = [typing.get_args(model.model_fields["kind"].annotation)[0] for model in typing.get_args(union)]
    assert list(KINDS) == literals == list(OLD)
    assert all(kind.name == name for name, kind in KINDS.items())


@pytest.mark.parametrize("name", list(OLD))
def test_the_law_prints_the_c_that_the_format_string_printed(name):
    signals = {s: f"{s}[3]" for s in SIGNALS}
    for gains in SAMPLE_GAINS:
        gains = _used(gains, name)
        old = OLD[name][1].format(**{k: c_number(v) for k, v in gains.items()}, **signals)
        assert KINDS[name].c_expression(gains, signals) == old


@pytest.mark.parametrize("name", list(OLD))
def test_the_law_computes_what_the_lambda_computed_bit_for_bit(name):
    for gains, signals in _random_cases():
        new = KINDS[name].command(gains, **signals)
        old = OLD[name][0](gains, **signals)
        assert struct.pack("<d", new) == struct.pack("<d", old)


@pytest.mark.parametrize("name", list(OLD))
def test_the_linear_coefficients_are_the_gains(name):
    for gains in SAMPLE_GAINS:
        gains = _used(gains, name)
        new, old = KINDS[name].linear(gains), OLD_LINEAR[name](gains)
        assert [struct.pack("<d", v) for v in new] == [struct.pack("<d", v) for v in old]


def test_the_signals_and_gains_a_law_reads():
    assert KINDS["velocity"].signals() == ("dx", "ref")
    assert KINDS["spring_coupling"].signals() == ("x", "dx", "force", "latched")
    assert KINDS["spring_coupling"].gains() == {"K_p", "K_v", "K_f"}
    assert KINDS["grasping"].gains() == {"K_f", "K_v"}


def test_the_printer_groups_as_the_tree_does():
    g = {"K_p": 2.0, "K_v": 3.0, "K_f": -1.5}
    s = {name: name for name in SIGNALS}
    assert (x - (dx - ref)).c(g, s) == "x - (dx - ref)"
    assert ((x - dx) - ref).c(g, s) == "x - dx - ref"
    assert (x + (dx + ref)).c(g, s) == "x + (dx + ref)"
    assert (K_p * (K_v * x)).c(g, s) == "2.0 * (3.0 * x)"
    assert (K_p * K_v * x).c(g, s) == "2.0 * 3.0 * x"
    assert (x * K_p + dx).c(g, s) == "x * 2.0 + dx"
    assert (-(x - dx)).c(g, s) == "-(x - dx)"
    assert (-x * K_p).c(g, s) == "-x * 2.0"
    # a negative literal is never put after a unary minus (C's decrement)
    assert (-K_f).c(g, s) == "-(-1.5)"
    assert (-(x - dx)).value(g, {"x": 1.0, "dx": 3.0}) == 2.0


def test_a_product_of_signals_has_no_linear_coefficient():
    with pytest.raises(ValueError, match="not linear"):
        (x * dx).slope("x", {})


def test_the_properties_the_stages_ask():
    assert {n for n, k in KINDS.items() if k.latched} == {"rigid_coupling", "spring_coupling"}
    assert {n for n, k in KINDS.items() if k.force_controlled} == {"grasping", "force"}
    assert {n for n, k in KINDS.items() if k.release_checked} == {"position"}
    assert {n: k.figure for n, k in KINDS.items() if k.figure} == {
        "spring_coupling": "spring", "rigid_coupling": "rigid", "grasping": "grasping"}
    assert KINDS["spring_coupling"].compliance({"K_p": 400.0, "K_f": 0.02}) == 0.02 / 400.0
    assert all(k.compliance({"K_p": 1.0, "K_v": 1.0, "K_f": 1.0}) == 0.0
               for n, k in KINDS.items() if n != "spring_coupling")


class _Tuning:
    def __init__(self, gains):
        self.gains = gains

    def of(self, f):
        return self.gains[f]


class _Function:
    def __init__(self, name, index, kind):
        self.name, self.index, self.kind = name, index, kind


def test_command_lines_name_each_function_and_the_unused_signals():
    functions = [_Function("hold", 0, "velocity"), _Function("grip", 1, "grasping")]
    tuning = _Tuning([{"K_v": 6.0}, {"K_f": 0.5, "K_v": 2.0}])
    lines, unused = command_lines(functions, tuning)
    assert lines == ["u[0] = 6.0 * (ref[0] - dx[0]);  /* hold: velocity */",
                     "u[1] = 0.5 * (ref[1] + force[1]) - 2.0 * dx[1];  /* grip: grasping */"]
    assert unused == ["x", "latched"]


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_the_printed_c_computes_the_python_value_exactly(tmp_path):
    """Every kind's printed C, compiled under the strict flags, against its
    Python value on random inputs: the same bits (%a)."""
    cases = list(_random_cases(60))
    body, expected = [], []
    for name, kind in KINDS.items():
        for i, (gains, signals) in enumerate(cases):
            values = ", ".join(repr(float(signals[s])) for s in SIGNALS)
            body.append(f"    {{ const double v[5] = {{{values}}};\n"
                        f"      const double x = v[0], dx = v[1], force = v[2], ref = v[3], latched = v[4];\n"
                        f"      (void)x; (void)dx; (void)force; (void)ref; (void)latched;\n"
                        f"      printf(\"%a\\n\", {kind.c_expression(gains, {s: s for s in SIGNALS})}); }}")
            expected.append(float(kind.command(gains, **signals)).hex())
    source = tmp_path / "laws.c"
    source.write_text("#include <stdio.h>\nint main(void) {\n" + "\n".join(body) + "\n    return 0;\n}\n")
    binary = tmp_path / "laws"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2",
                    "-ffp-contract=off", str(source), "-o", str(binary)], check=True)
    printed = subprocess.run([str(binary)], check=True, capture_output=True, text=True).stdout.split()
    assert [struct.pack("<d", float.fromhex(v)) for v in printed] == \
        [struct.pack("<d", float.fromhex(v)) for v in expected]
