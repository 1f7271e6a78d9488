"""The generated controller on embedded targets (issue 19, docs/targets.md):
cross-compiled clean for a Cortex-M4F with nothing in double, its figures
per target, and run under emulation — the ARM Linux harness under qemu-arm,
the Cortex-M4F step on QEMU's MPS2 board — agreeing with the x86 build.

The toolchains come from Debian (.ci/run installs them); outside CI a test
whose tool is missing skips (conftest.require_tool)."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from conftest import ROOT, require_tool, run_in_process
from fmcc.build import STRICT_FLAGS
from fmcc.codegen.render import prefix_of
from fmcc.schemes.function_modes.verify.vectors import _line, random_states
from fmcc.targets import TARGETS, compare_outputs, host_driver_output, run_on_board, step_driver

#: double-precision helpers of the ARM EABI run-time (soft-float double)
SOFT_DOUBLE = ("__aeabi_d", "__aeabi_f2d", "__aeabi_d2f", "__adddf3", "__muldf3")
DOUBLE_MATHS = {"sin", "cos", "tan", "atan2", "sqrt", "exp", "log", "pow", "tanh", "fabs"}


def _undefined(directory, target: str, real: str) -> set[str]:
    build = directory / f"target-{target}-{real}"
    objects = [str(p) for p in sorted(build.glob("*.o")) if p.stem != "state_size"]
    out = subprocess.run(["arm-none-eabi-nm", "-u", *objects], capture_output=True, text=True, check=True)
    return {line.split()[-1] for line in out.stdout.splitlines() if line.strip() and ":" not in line}


@pytest.mark.parametrize("name", ["two_robot_1d", "planar3_fig3a"])
def test_the_cortex_m4f_objects_compute_in_float_alone(name, built):
    """``make target TARGET=cortex-m4f``: -Wdouble-promotion -Werror clean,
    and no object calls a soft-float double helper or a double libm
    function; the same objects built in double do (the check sees them)."""
    require_tool("arm-none-eabi-gcc")
    _, directory = built(name)
    for real in ("float", "double"):
        run = subprocess.run(["make", "-s", "-C", str(directory), "target", "TARGET=cortex-m4f",
                              f"REAL={real}"], capture_output=True, text=True)
        assert run.returncode == 0, run.stderr[-3000:]
    single = _undefined(directory, "cortex-m4f", "float")
    assert not {s for s in single if s.startswith(SOFT_DOUBLE)}, single
    assert not single & DOUBLE_MATHS, single
    double = _undefined(directory, "cortex-m4f", "double")
    assert {s for s in double if s.startswith(SOFT_DOUBLE)}, double


@pytest.mark.slow
@pytest.mark.parametrize("name", ["grasp18", "panda_pair_carry", "planar5_fig5a"])
def test_the_cortex_m4f_objects_of_every_flagship_compute_in_float_alone(name, built):
    require_tool("arm-none-eabi-gcc")
    _, directory = built(name)
    run = subprocess.run(["make", "-s", "-C", str(directory), "target", "TARGET=cortex-m4f"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    single = _undefined(directory, "cortex-m4f", "float")
    assert not {s for s in single if s.startswith(SOFT_DOUBLE)} and not single & DOUBLE_MATHS, single


@pytest.mark.slow
@pytest.mark.parametrize("name", ["two_robot_1d", "planar5_fig5a"])
def test_bench_target_reports_sizes_stack_and_instructions(name):
    """``fmcc bench SPEC --target armv7-linux --json``: object sizes that add
    up, a state and a stack of plausible size, and instructions per step
    counted under qemu-arm."""
    require_tool("arm-linux-gnueabihf-gcc")
    require_tool("qemu-arm")
    run = run_in_process("bench", ROOT / "specs" / f"{name}.yaml", "--target", "armv7-linux", "--json")
    assert run.returncode == 0, run.stderr
    figures = json.loads(run.stdout)
    assert figures["target"] == "armv7-linux" and figures["real"] == "double"
    assert figures["text"] == sum(o["text"] for o in figures["objects"].values()) > 1000
    assert 4 <= figures["state_bytes"] < 100_000 and 0 < figures["stack_bytes"] < 100_000
    assert 100 < figures["instructions_per_step"] < 10_000_000
    assert "qemu-arm" in figures["instruction_method"]


@pytest.mark.slow
def test_the_arm_linux_float_harness_agrees_with_the_x86_float_build(built, tmp_path):
    """The float harness built static for armv7-linux, on 200 back-to-back
    states under qemu-arm, against the x86 float build: the same decisions,
    most values to the last bit, the others within the float build's
    tolerance of the double one (docs/hardening.md)."""
    require_tool("arm-linux-gnueabihf-gcc")
    require_tool("qemu-arm")
    analysed, directory = built("two_robot_1d")
    subprocess.run(["make", "-s", "-C", str(directory), "target-armv7-linux-float/harness",
                    "TARGET=armv7-linux", "REAL=float"], check=True, capture_output=True)
    P = prefix_of(analysed.ir.name)
    x86 = tmp_path / "harness_x86_float"
    subprocess.run(["gcc", *STRICT_FLAGS, "-O2", "-DFMCC_REAL=float", "-o", str(x86), "harness.c", "fmcc_modes_harness.c", f"{P}.c",
                    f"{P}_kinematics.c", f"{P}_sim.c", "-lm"], cwd=directory, check=True, capture_output=True)
    lines = "\n".join(_line(*case) for case in random_states(analysed.ir, analysed.tuning, 200, seed=11)) + "\n"
    outputs = [subprocess.run(command + ["--vectors"], input=lines, capture_output=True, text=True,
                              check=True, timeout=600).stdout
               for command in (["qemu-arm", str(directory / "target-armv7-linux-float" / "harness")],
                               [str(x86)])]
    a, b = (np.array([row.split() for row in out.splitlines()], dtype=float) for out in outputs)
    assert a.shape == b.shape and a.shape[0] == 200
    assert np.all(a[:, 0] == b[:, 0]), "status differs"
    identical = np.mean(a == b)
    error = np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a)))
    print(f"ARM float vs x86 float: {identical:.4f} of values bit-identical, largest difference {error:.3g}")
    assert identical > 0.9 and error <= 1e-2


@pytest.mark.slow
def test_the_cortex_m4f_step_runs_on_qemus_board_and_agrees_with_the_x86_float_build(built):
    """grasp18's step, cross-compiled for the Cortex-M4F, runs on QEMU's
    mps2-an386 (semihosting) from 20 back-to-back states: the same status
    and displaced slots as the x86 float build, and currents equal or
    within 1e-4 (the two libm's sinf and cosf differ in the last bits)."""
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    analysed, directory = built("grasp18")
    ir = analysed.ir
    P = prefix_of(ir.name)
    driver = step_driver(ir, P, random_states(ir, analysed.tuning, 20, seed=5))
    board, _ = run_on_board(directory, TARGETS["cortex-m4f"], driver)
    comparison = compare_outputs(board, host_driver_output(directory, P, driver, "float"))
    print(comparison)
    assert comparison["states"] == 20 and comparison["decisions_differ"] == 0
    assert comparison["currents_bit_identical"] > 0.8 * comparison["currents"]
    assert comparison["largest_relative_difference"] < 1e-4


@pytest.mark.parametrize("target", ["`touch pwned`", "$(touch pwned)", "'; touch pwned; '",
                                    "$(shell touch pwned)", ""],
                         ids=["backticks", "dollar_paren", "quotes", "make_shell", "empty"])
@pytest.mark.parametrize("rule", ["target", "target-test"])
def test_a_hostile_target_is_printed_and_nothing_runs(target, rule, built):
    """``make target TARGET='`touch pwned`'`` (issue 27): the unknown-target
    message went through the shell's echo, which ran the command. Now make
    prints it itself and no rule sees it, not even under -k -j: exit
    non-zero, the name printed as given, no file created."""
    _, directory = built("two_robot_1d")
    run = subprocess.run(["make", "-s", "-k", "-j2", "-C", str(directory), rule, f"TARGET={target}"],
                         capture_output=True, text=True)
    assert run.returncode != 0
    assert f"unknown TARGET '{target}'" in run.stderr, run.stderr[-2000:]
    assert not (directory / "pwned").exists()


def test_a_hostile_real_is_printed_and_nothing_runs(built):
    """REAL reaches the compiler's command line as TARGET's directory name
    does: anything but float or double is refused the same way."""
    _, directory = built("two_robot_1d")
    run = subprocess.run(["make", "-s", "-C", str(directory), "target", "TARGET=cortex-m7",
                          "REAL=`touch pwned`"], capture_output=True, text=True)
    assert run.returncode != 0 and "unknown REAL '`touch pwned`'" in run.stderr, run.stderr[-2000:]
    assert not (directory / "pwned").exists()
