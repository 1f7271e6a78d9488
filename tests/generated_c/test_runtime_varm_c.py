"""The virtual-arm harness runtime on its own (fmcc/runtime:
fmcc_varm_harness.h/.c; docs/virtual-arms.md; fmcc_cholesky.h is tested with the
other headers, test_runtime_c.py): each file compiles clean alone
under the strict flags and -Wdouble-promotion, with gcc and clang, in double
and float, and the unit tests in tests/generated_c/runtime/varm/ pass (each
prints ``N passed, N failed`` last and exits non-zero on a failure).

The harness runtime is built for the test's own harness_config.h (two
joints, one arm, a PD controller) in place of a generated one."""

from __future__ import annotations

import subprocess
from importlib.resources import files
from pathlib import Path

import pytest

from fmcc.build import STRICT_FLAGS
from conftest import ROOT, require_tool

RUNTIME = Path(str(files("fmcc") / "runtime"))
UNIT_TESTS = ROOT / "tests" / "generated_c" / "runtime" / "varm"
#: each unit test and the runtime sources it links beside it
TESTS = {"test_varm_harness": ("fmcc_varm_harness.c",)}
COMPILERS = ("gcc", "clang")
REALS = ("double", "float")


def _compile(cc: str, real: str, arguments: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([cc, *STRICT_FLAGS, "-O2", "-Wdouble-promotion", f"-DFMCC_REAL={real}",
                           "-I", str(UNIT_TESTS), "-I", str(RUNTIME), *arguments], capture_output=True, text=True)


def test_every_unit_test_is_run():
    assert sorted(p.stem for p in UNIT_TESTS.glob("test_*.c")) == sorted(TESTS)


@pytest.mark.parametrize("real", REALS)
@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("name", ["fmcc_varm_harness.h", "fmcc_varm_harness.c"])
def test_runtime_file_compiles_alone(name, cc, real, tmp_path):
    """Self-contained and warning-free: the file as a translation unit of its
    own, and a header included by an otherwise empty one (clang flags an
    unused static inline function only in the main file, so a header as a
    unit of its own is gcc's)."""
    require_tool(cc)
    sources = [RUNTIME / name]
    if name.endswith(".h"):
        unit = tmp_path / "unit.c"
        unit.write_text(f'#include "{name}"\ntypedef int translation_unit_not_empty;\n')
        sources = [unit] + (sources if cc == "gcc" else [])
    for source in sources:
        result = _compile(cc, real, ["-x", "c", "-c", str(source), "-o", "/dev/null"])
        assert result.returncode == 0 and result.stderr == "", (source.name, result.stderr)


@pytest.mark.parametrize("real", REALS)
@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("test", sorted(TESTS))
def test_runtime_unit_test_passes(test, cc, real, tmp_path):
    require_tool(cc)
    binary = tmp_path / test
    sources = [UNIT_TESTS / f"{test}.c", *(RUNTIME / source for source in TESTS[test])]
    built = _compile(cc, real, [*map(str, sources), "-o", str(binary), "-lm"])
    assert built.returncode == 0 and built.stderr == "", built.stderr
    # the harness's run writes its files into the working directory
    run = subprocess.run([str(binary)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    last = run.stdout.rstrip().splitlines()[-1].split()
    assert run.returncode == 0 and last[1:] == ["passed,", "0", "failed"] and int(last[0]) > 0, run.stdout
