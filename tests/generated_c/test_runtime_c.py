"""The C runtime on its own (fmcc/runtime, docs/runtime.md): every header
compiles clean alone under the strict flags with gcc and clang, in double and
float, and its unit tests in tests/generated_c/runtime/ compile and pass in
both precisions (each prints ``N passed, N failed`` and exits non-zero on a
failure). The harness runtimes (fmcc_modes_harness.c) are compiled and run
by every example's ``make test`` (tests/generated_c/test_generated_c.py)."""

from __future__ import annotations

import subprocess
from importlib.resources import files
from pathlib import Path

import pytest

from fmcc.build import STRICT_FLAGS
from conftest import ROOT, require_tool

RUNTIME = Path(str(files("fmcc") / "runtime"))
#: headers that are not self-contained units: a harness runtime's interface
#: reads its spec's generated harness_config.h (the virtual-arm one is tested
#: with a config of its own, test_runtime_varm_c.py); the function-mode
#: controller's step and its variants read the sizes, names and tables a
#: generated fmcc_NAME.c defines before including them, and call the
#: functions it prints from data after (their coverage: every example's
#: strict build and back-to-back test, and the four variants of
#: test_generated_c.py and test_bench.py); fmcc_real.h is every other
#: header's scalar type, tested through them
NOT_ALONE = {"fmcc_modes_harness.h", "fmcc_varm_harness.h", "fmcc_real.h", "fmcc_modes_controller.h",
             "fmcc_modes_structured.h", "fmcc_modes_limits.h", "fmcc_modes_structured_limits.h"}
HEADERS = sorted(p.name for p in RUNTIME.glob("*.h") if p.name not in NOT_ALONE)
UNIT_TESTS = sorted(p.stem for p in (ROOT / "tests" / "generated_c" / "runtime").glob("test_*.c"))


def test_every_runtime_header_has_a_unit_test():
    tested = {name.removeprefix("test_") for name in UNIT_TESTS}
    assert {h.removeprefix("fmcc_").removesuffix(".h") for h in HEADERS} == tested


@pytest.mark.parametrize("cc", ["gcc", "clang"])
@pytest.mark.parametrize("header", HEADERS)
def test_runtime_header_compiles_alone(header, cc, tmp_path):
    """Self-contained and warning-free: the header as a translation unit of
    its own, and included by an otherwise empty one (clang flags an unused
    static inline function only in the main file, so that one is gcc's)."""
    require_tool(cc)
    unit = tmp_path / "unit.c"
    unit.write_text(f'#include "{header}"\ntypedef int translation_unit_not_empty;\n')
    sources = [unit] + ([RUNTIME / header] if cc == "gcc" else [])
    for source in sources:
        for real in ("double", "float"):
            result = subprocess.run([cc, *STRICT_FLAGS, "-O2", "-Wdouble-promotion", f"-DFMCC_REAL={real}",
                                     "-D_POSIX_C_SOURCE=199309L",  # fmcc_bench.h: clock_gettime
                                     "-I", str(RUNTIME),
                                     "-x", "c", "-c", str(source), "-o", "/dev/null"],
                                    capture_output=True, text=True)
            assert result.returncode == 0 and result.stderr == "", (source.name, real, result.stderr)


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("cc", ["gcc", "clang"])
@pytest.mark.parametrize("test", UNIT_TESTS)
def test_runtime_unit_test_passes(test, cc, real, tmp_path):
    require_tool(cc)
    binary = tmp_path / test
    subprocess.run([cc, *STRICT_FLAGS, "-O2", f"-DFMCC_REAL={real}", "-I", str(RUNTIME), "-o", str(binary),
                    str(ROOT / "tests" / "generated_c" / "runtime" / f"{test}.c"), "-lm"], check=True,
                   capture_output=True, text=True)
    run = subprocess.run([str(binary)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    last = run.stdout.rstrip().splitlines()[-1].split()
    assert run.returncode == 0 and last[1:] == ["passed,", "0", "failed"] and int(last[0]) > 0, run.stdout
