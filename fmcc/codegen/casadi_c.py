"""CasADi code generation for the configuration-dependent functions.

CasADi's output is used as is, except for two repairs made at the source.
Its functions take ``iw``, ``w`` and ``mem`` whether they use them or not,
which ``-Wextra`` reports as unused parameters: :func:`silence_unused_parameters`
adds ``(void)name;`` for exactly those, so the file compiles clean under
``-std=c99 -Wall -Wextra -Werror -pedantic`` without loosening any flag. And
CasADi writes double constants (``2.``) and calls the double maths (``sin``)
whatever ``casadi_real`` is: :func:`in_build_precision` routes both through
fmcc_real.h (``FMCC_C(2.)``, ``fmcc_sin``), so that the float build has no
double in it (``-Wdouble-promotion`` clean; docs/targets.md).
And optionally one rewrite for gcc's sake, :func:`group_output_stores`.
"""

from __future__ import annotations

import re
import tempfile
import weakref
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from fmcc.codegen.render import shared_runtime

_DEFINITION = re.compile(
    r"^(?P<head>(?:static\s+)?[A-Za-z_][\w \*]*?\b(?P<name>\w+)\((?P<params>[^)]*)\))\s*\{",
    re.MULTILINE)


def silence_unused_parameters(source: str) -> str:
    """Insert ``(void)p;`` into each function body that never uses ``p``."""
    out, pos = [], 0
    for match in _DEFINITION.finditer(source):
        body_start = match.end()
        body_end = source.find("\n}", body_start)
        if body_end < 0:
            continue
        body = source[body_start:body_end]
        unused = []
        for param in match.group("params").split(","):
            param = param.strip()
            if not param or param == "void":
                continue
            name = re.findall(r"\w+", param)[-1]
            if not re.search(rf"\b{re.escape(name)}\b", body):
                unused.append(name)
        out.append(source[pos:body_start])
        if unused:
            out.append("".join(f"\n  (void){name};" for name in unused))
        pos = body_start
    out.append(source[pos:])
    return "".join(out)


#: the maths CasADi's C calls, each mapped by fmcc_real.h to its float or
#: double version (a name not here stays as it is: the test of the float
#: build's object finds it)
MATHS = ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "exp", "log",
         "pow", "sqrt", "fabs", "fmin", "fmax", "floor", "ceil", "fmod", "copysign", "erf")
_MATH_CALL = re.compile(r"(?<![\w.])(" + "|".join(MATHS) + r")(?=\()")
_FLOAT_LITERAL = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
_COMMENT = re.compile(r"/\*.*?\*/", re.DOTALL)


def in_build_precision(source: str) -> str:
    """CasADi's floating constants wrapped in FMCC_C and its maths calls
    renamed fmcc_NAME (fmcc_real.h), outside comments."""
    def rewrite(code: str) -> str:
        return _FLOAT_LITERAL.sub(r"FMCC_C(\1)", _MATH_CALL.sub(r"fmcc_\1", code))
    out, pos = [], 0
    for comment in _COMMENT.finditer(source):
        out.append(rewrite(source[pos:comment.start()]))
        out.append(comment.group(0))
        pos = comment.end()
    out.append(rewrite(source[pos:]))
    return "".join(out)


_STORE = re.compile(r"^  if \(res\[(\d+)\]!=0\) (res\[\1\]\[\d+\]=[^;\n]*;)$")


def group_output_stores(source: str) -> str:
    """Put each run of CasADi's output stores to one result under one test.

    CasADi writes every output entry as ``if (res[i]!=0) res[i][k]=a;``: a
    branch per entry. The dense kinematics of 10 cells has 70,000 of them in
    one function, and gcc spends minutes on that many basic blocks even at
    -O0. A store to ``res[i][k]`` (a double) cannot change the pointer
    ``res[i]``, so testing it once per run is the same program."""
    out, run, index = [], [], None

    def flush():
        if len(run) > 1:
            out.append(f"  if (res[{index}]!=0) {{")
            out.extend("    " + store for store in run)
            out.append("  }")
        elif run:
            out.append(f"  if (res[{index}]!=0) {run[0]}")
        run.clear()
    for line in source.split("\n"):
        match = _STORE.match(line)
        if match and match.group(1) != index:
            flush()
        if match:
            index = match.group(1)
            run.append(match.group(2))
            continue
        flush()
        index = None
        out.append(line)
    flush()
    return "\n".join(out)


@dataclass(frozen=True)
class CasadiCall:
    """What a caller needs to call one generated CasADi function without heap:
    the symbol and the sizes of its work arrays (each at least 1)."""
    symbol: str
    sz_arg: int
    sz_res: int
    sz_iw: int
    sz_w: int
    int_type: str = "int"


#: the rebuilt function (:func:`_as_emitted`) of each function and prefix,
#: while the function lives: the rebuild of a large plant takes a second,
#: and both :func:`emitted_call` and :func:`generate_casadi` need it
_EMITTED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _as_emitted(function: ca.Function, prefix: str) -> ca.Function:
    """``function`` as :func:`generate_casadi` emits it: named ``prefix +
    name`` (exported symbols carry the system's prefix, so that several
    generated controllers link into one program) and rebuilt with
    common-subexpression elimination."""
    by_prefix = _EMITTED.setdefault(function, {})
    if prefix not in by_prefix:
        inputs = function.mx_in() if function.is_a("MXFunction") else function.sx_in()
        by_prefix[prefix] = ca.Function(prefix + function.name(), inputs, function.call(inputs),
                                        function.name_in(), function.name_out(), {"cse": True})
    return by_prefix[prefix]


def _generator(basename: str) -> ca.CodeGenerator:
    # CasADi's own non-static helpers get a per-file prefix, so two generated
    # files never define the same symbol
    return ca.CodeGenerator(f"{basename}.c", {"with_header": True, "casadi_int": "int",
                                              "casadi_real": "FMCC_REAL", "prefix": basename + "_",
                                              "with_export": False})


_WORK = r"if \(sz_arg\) \*sz_arg = (\d+);\s*if \(sz_res\) \*sz_res = (\d+);\s*" \
        r"if \(sz_iw\) \*sz_iw = (\d+);\s*if \(sz_w\) \*sz_w = (\d+);"


def emitted_call(function: ca.Function, prefix: str) -> CasadiCall:
    """Symbol and work sizes of ``function`` as :func:`generate_casadi`
    emits it: what the emitted ``SYMBOL_work`` reports, each at least 1 (C
    has no arrays of size 0). These are the sizes of the C, not of the
    function: CasADi's C for an SX function keeps its work in local
    variables, so it asks for no ``w`` where ``function.sz_w()`` counts
    every work element (grasp18's kinematics: 0 against 88)."""
    emitted = _as_emitted(function, prefix)
    generator = _generator("sizes")
    generator.add(emitted)
    symbol = emitted.name()
    found = re.search(rf"\bint {re.escape(symbol)}_work\([^)]*\) \{{\s*{_WORK}", generator.dump())
    if found is None:   # an fmcc bug, or a CasADi whose C this module does not know
        raise AssertionError(f"CasADi's C for {symbol} has no {symbol}_work with the four sizes")
    return CasadiCall(symbol, *(max(1, int(size)) for size in found.groups()))


def generate_casadi(functions: list[ca.Function], basename: str, prefix: str,
                    preamble: str, group_stores: bool = False) -> dict[str, str]:
    """C source and header of ``functions``, named ``basename.c`` / ``.h``;
    ``group_stores``: with :func:`group_output_stores`.

    Exported symbols are ``prefix + function name``; CasADi's internal ones
    get the same prefix through its ``prefix`` option. A caller's work
    arrays take their sizes from :func:`emitted_call`."""
    with tempfile.TemporaryDirectory() as tmp:
        generator = _generator(basename)
        for function in functions:
            generator.add(_as_emitted(function, prefix))
        generator.generate(tmp + "/")
        c_text = Path(tmp, f"{basename}.c").read_text()
        h_text = Path(tmp, f"{basename}.h").read_text()
    banner = f"/* {preamble} */\n#include \"fmcc_real.h\"\n"
    c_text = in_build_precision(silence_unused_parameters(c_text))
    c_text = banner + (group_output_stores(c_text) if group_stores else c_text)
    h_text = banner + h_text
    return {f"{basename}.c": c_text, f"{basename}.h": h_text, **shared_runtime(["fmcc_real.h"])}
