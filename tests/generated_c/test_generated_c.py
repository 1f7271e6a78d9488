"""The generated C: strict compilation, no heap, its harness, back-to-back
agreement with the NumPy reference, determinism and the committed golden
files."""

from __future__ import annotations

import difflib
import shutil
import subprocess

import pytest

from fmcc.codegen.render import prefix_of
from fmcc.codegen.write import write_directory
from fmcc.scheme import compile_files
from fmcc.build import STRICT_FLAGS, run_harness
from fmcc.schemes.function_modes.verify.vectors import compare

# the function scheme's back-to-back comparison (fmcc/schemes/function_modes/verify/vectors.py) runs
# on FUNCTION_SPEC_NAMES; the virtual-arm scheme has its own in
# tests/virtual_arms/test_virtual_arms.py
from conftest import FUNCTION_SPEC_NAMES, ROOT, SPEC_NAMES, fresh_files, require_tool, slow_if_heavy


@pytest.mark.parametrize("name", slow_if_heavy(SPEC_NAMES))
def test_every_c_file_compiles_clean_under_strict_flags(name, built):
    _, directory = built(name)
    sources = sorted(directory.glob("*.c"))
    assert len(sources) >= 4, "controller, kinematics, plant and harness expected"
    for source in sources:
        result = subprocess.run(["gcc", *STRICT_FLAGS, "-c", str(source), "-o", "/dev/null"],
                                capture_output=True, text=True, cwd=directory)
        assert result.returncode == 0, f"{source.name}:\n{result.stderr}"
        assert result.stderr == "", f"{source.name} warns:\n{result.stderr}"


@pytest.mark.parametrize("name", slow_if_heavy(SPEC_NAMES))
def test_no_object_references_the_heap(name, built, tmp_path):
    _, directory = built(name)
    # the controller's own sources (the harness runtime beside them may keep
    # its scenario's state in static storage: it is not the controller)
    for source in sorted(directory.glob(f"{prefix_of(name)}*.c")):
        obj = tmp_path / (source.stem + ".o")
        subprocess.run(["gcc", *STRICT_FLAGS, "-O2", "-c", str(source), "-o", str(obj)],
                       check=True, cwd=directory)
        symbols = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True,
                                 check=True).stdout.split()
        heap = {"malloc", "calloc", "realloc", "free"} & set(symbols)
        assert not heap, f"{obj.name} references {heap}"
        # no mutable globals: no object in a writable data section (.data.rel.ro,
        # where position-independent code puts const pointer tables, is read-only)
        table = subprocess.run(["objdump", "-t", str(obj)], capture_output=True, text=True,
                               check=True).stdout.splitlines()
        writable = [line for line in table if " O " in line
                    and line.split()[-3] in (".data", ".bss", ".data.rel", ".data.rel.local")]
        assert not writable, f"{obj.name} has mutable globals: {writable}"


@pytest.mark.parametrize("name", slow_if_heavy(SPEC_NAMES))
def test_harness_passes_in_closed_loop(name, built):
    """``make test``: the scenario's checks, then every limit driven into its
    bound (issue 4) — each engaged, held within its tolerance, displacing
    what the compile-time table names."""
    analysed, directory = built(name)
    run = run_harness(directory)
    assert run.returncode == 0, run.stdout
    assert run.failed == 0 and run.passed >= 3, run.stdout
    assert run.stdout.rstrip().splitlines()[-1] == f"{run.passed} passed, 0 failed"
    if name not in FUNCTION_SPEC_NAMES:
        return
    from fmcc.schemes.function_modes.pipeline import plan_harness
    # a limit the drive planner finds no drive for (a velocity limit halting a
    # position function: plan/drives.py, docs/design-choices.md) is judged in
    # the scenario alone, where every limit is watched
    driven = {drive.limit for drive in plan_harness(analysed).drives}
    for limit in analysed.ir.limits:
        line = (f"PASS limit {limit.name} driven into its bound: engaged in " if limit.index in driven
                else f"PASS limit {limit.name} held: ")
        assert line in run.stdout, limit.name


@pytest.mark.parametrize("name", slow_if_heavy(FUNCTION_SPEC_NAMES))
def test_c_step_agrees_with_reference_on_random_states(name, built):
    analysed, directory = built(name)
    result = compare(directory, analysed.ir, analysed.tuning, count=1000, seed=7)
    assert result.cases == 1000
    assert result.max_relative_error <= 1e-9, result
    assert result.status_mismatches == 0, result
    assert result.displacement_mismatches == 0, result


def test_back_to_back_comparison_detects_a_wrong_constant(built, tmp_path):
    """The comparison is not vacuous: a 1e-7 change of the DOB gain shows."""
    analysed, directory = built("two_robot_1d")
    broken = tmp_path / "broken"
    shutil.copytree(directory, broken)
    source = broken / "fmcc_two_robot_1d.c"
    text = source.read_text()
    line = next(l for l in text.splitlines() if l.startswith("#define G_DIS "))
    source.write_text(text.replace(line, line.replace("G_DIS ", "G_DIS 1.0000001 * ")))
    subprocess.run(["make", "-s", "-C", str(broken), "harness"], check=True, capture_output=True)
    result = compare(broken, analysed.ir, analysed.tuning, count=200, seed=7)
    assert result.max_relative_error > 1e-9


@pytest.mark.parametrize("name", slow_if_heavy(SPEC_NAMES))
def test_two_compiles_give_identical_bytes(name, tmp_path, analysed_spec):
    """Two analyses and compiles of one spec (the worker's own, and a fresh
    one) write the same bytes."""
    spec = ROOT / "specs" / f"{name}.yaml"
    first, second = tmp_path / "a", tmp_path / "b"
    write_directory(compile_files(analysed_spec(name)), first)
    write_directory(fresh_files(spec), second)
    names = sorted(p.name for p in first.iterdir())
    assert names == sorted(p.name for p in second.iterdir())
    for file in names:
        assert (first / file).read_bytes() == (second / file).read_bytes(), file


@pytest.mark.parametrize("name", SPEC_NAMES)
def test_committed_generated_directory_is_a_fresh_compile(name, tmp_path, update_golden, analysed_spec):
    """generated/NAME equals a fresh compile (of this run's analysis);
    ``pytest --update-golden`` rewrites it."""
    golden = ROOT / "generated" / name
    files = compile_files(analysed_spec(name))
    if update_golden:
        write_directory(files, golden)
        return
    assert golden.is_dir(), f"{golden} missing: run pytest --update-golden"
    committed = {p.name: p.read_text() for p in golden.iterdir() if p.is_file()}
    assert sorted(committed) == sorted(files), "file list differs"
    for file, text in files.items():
        if committed[file] != text:
            diff = "".join(difflib.unified_diff(committed[file].splitlines(True),
                                                text.splitlines(True), f"committed/{file}",
                                                f"fresh/{file}", n=2))
            pytest.fail(f"{file} differs from a fresh compile (pytest --update-golden):\n{diff[:4000]}")


def test_cmake_builds_the_generated_directory(built, tmp_path):
    require_tool("cmake")
    _, directory = built("two_robot_1d")
    build_dir = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(directory), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
                    "-DCMAKE_C_FLAGS=" + " ".join(STRICT_FLAGS)], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build_dir)], check=True, capture_output=True)
    run = subprocess.run([str(build_dir / "fmcc_two_robot_1d_harness")], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.rstrip().endswith(" passed, 0 failed"), run.stdout


def _spec_without_limits(tmp_path):
    """two_robot_1d with no performance limits (and so none engaged)."""
    import yaml
    spec = yaml.safe_load((ROOT / "specs" / "two_robot_1d.yaml").read_text())
    del spec["limits"]
    spec["simulation"].pop("engaged_limits", None)
    path = tmp_path / "no_limits.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_a_spec_without_limits_compiles_clean_and_agrees_with_the_reference(cc, tmp_path):
    """No limit, so no fallback: the tables and helpers only the fallback
    uses are left out, the strict build (bench variant too) has no unused
    definition, and the step agrees with the reference, structured and
    dense."""
    import dataclasses

    from fmcc.build import build
    from fmcc.schemes.function_modes.emit.generate import generate
    from fmcc.schemes.function_modes.pipeline import plan_harness
    from fmcc.schemes.function_modes.scheme import analyse

    require_tool(cc)
    analysed = analyse(_spec_without_limits(tmp_path))
    assert not analysed.ir.limits and analysed.derived.structure is not None
    dense = dataclasses.replace(analysed, derived=dataclasses.replace(
        analysed.derived, structure=None, step_kinematics=None))
    for label, variant in (("structured", analysed), ("dense", dense)):
        directory = tmp_path / label
        write_directory(generate(variant, plan_harness(variant)), directory)
        build(directory, cc=cc, extra_flags=("-O2", "-DFMCC_DENSE_VARIANT"))
        run = run_harness(directory)
        assert run.returncode == 0 and run.passed > 0 and run.failed == 0, run.stdout[-2000:]
        result = compare(directory, analysed.ir, analysed.tuning, count=200, seed=7)
        assert result.max_relative_error <= 1e-9, (label, result)
        assert result.status_mismatches == 0 and result.displacement_mismatches == 0, (label, result)


def test_the_controller_refuses_fast_math(built, tmp_path):
    """The non-finite checks rely on IEEE arithmetic: a -ffast-math build of
    the controller stops at an #error that says why."""
    _, directory = built("two_robot_1d")
    for flag in ("-ffast-math", "-ffinite-math-only"):
        result = subprocess.run(["gcc", "-std=c99", "-O2", flag, "-c", "fmcc_two_robot_1d.c",
                                 "-o", str(tmp_path / "c.o")], cwd=directory, capture_output=True, text=True)
        assert result.returncode != 0 and "without -ffast-math" in result.stderr, (flag, result.stderr)
