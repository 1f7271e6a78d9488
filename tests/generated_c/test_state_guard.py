"""The step guards its state and its sensors (issue 13, item 12).

* A state the caller corrupted (a role out of range, a limit side of
  INT_MIN, a non-finite filter) is repaired before use and the step says so
  with STATE_RESET; under UndefinedBehaviorSanitizer no value reaches UB.
* With ``max_speed`` on the motors, a finite outlier (q_r + 1e8) is rejected
  as IMPLAUSIBLE_INPUT with zero current, and the next true sample is taken;
  the NumPy reference makes the same decisions on the same samples.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from fmcc.build import STRICT_FLAGS
from fmcc.codegen.write import write_directory
from fmcc.scheme import compile_files
from fmcc.schemes import load
from fmcc.schemes.function_modes.constants import STATUS_BITS
from fmcc.schemes.function_modes.reference.step import ReferenceController

from conftest import ROOT, require_tool

SPEC = ROOT / "specs" / "two_robot_1d.yaml"
#: m/s: the 1-D robots' motors, faster than the harness ever moves them
MAX_SPEED = 2.0
SANITIZE = ("-O0", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all")

DRIVER = r"""
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include "fmcc_two_robot_1d.h"

/* one step at q = (a, b); prints status and currents */
static void run(fmcc_two_robot_1d_state *s, double a, double b)
{
    fmcc_two_robot_1d_input in;
    fmcc_two_robot_1d_output out;
    fmcc_two_robot_1d_default_input(&in);
    in.q_r[0] = a;
    in.q_r[1] = b;
    fmcc_two_robot_1d_step(s, &in, &out);
    printf("%d %.17g %.17g role=%d side=%d\n", out.status, (double)out.current[0],
           (double)out.current[1], s->role, s->limit_active[0]);
}

int main(void)
{
    fmcc_two_robot_1d_state s;
    int k;
    fmcc_two_robot_1d_init(&s, 0);
    for (k = 0; k < 5; ++k) {
        run(&s, 0.05, 0.15);
    }
    s.role = 7;                 /* corrupted by the caller */
    run(&s, 0.05, 0.15);
    s.limit_active[0] = INT_MIN;
    run(&s, 0.05, 0.15);
    s.z_v[1] = NAN;
    run(&s, 0.05, 0.15);
    s.fallback_tolerance = -1;
    run(&s, 0.05, 0.15);
    run(&s, 0.05 + 1e8, 0.15);  /* one outlier */
    run(&s, 0.05, 0.15);        /* the true position again */
    run(&s, 0.0501, 0.15);
    return 0;
}
"""


def _spec_with_max_speed(tmp_path: Path, max_speed: float | None) -> Path:
    text = SPEC.read_text()
    if max_speed is not None:
        text = text.replace("current_limit: 25.0}", f"current_limit: 25.0, max_speed: {max_speed}}}")
        assert text.count("max_speed") == 2
    path = tmp_path / "two_robot_1d.yaml"
    path.write_text(text)
    return path


def _driver_lines(tmp_path: Path, spec: Path, cc: str, flags: tuple[str, ...]) -> list[list[str]]:
    loaded = load(spec)
    directory = tmp_path / "out"
    write_directory(compile_files(loaded.scheme.analyse(loaded)), directory)
    (directory / "driver.c").write_text(DRIVER)
    binary = directory / "driver"
    subprocess.run([cc, *STRICT_FLAGS, *flags, "-I", str(directory), str(directory / "driver.c"),
                    str(directory / "fmcc_two_robot_1d.c"),
                    str(directory / "fmcc_two_robot_1d_kinematics.c"), "-lm", "-o", str(binary)],
                   check=True, capture_output=True, text=True)
    run = subprocess.run([str(binary)], capture_output=True, text=True, timeout=60,
                         env={"UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1", "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0 and "runtime error" not in run.stderr, run.stderr
    return [line.split() for line in run.stdout.splitlines()]


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_a_corrupted_state_is_repaired_and_reported_without_undefined_behaviour(cc, tmp_path):
    require_tool(cc)
    lines = _driver_lines(tmp_path, _spec_with_max_speed(tmp_path, None), cc, SANITIZE)
    reset = STATUS_BITS["STATE_RESET"]
    assert all(int(line[0]) & reset == 0 for line in lines[:5])
    # role 7, limit side INT_MIN, z_v NaN, fallback tolerance -1: each repaired
    for line in lines[5:9]:
        assert int(line[0]) & reset, line
        assert line[3] == "role=0" and line[4] in ("side=0", "side=1", "side=-1")
        assert all(np.isfinite(float(v)) for v in line[1:3])
    # the repaired state steps on clean
    assert int(lines[-1][0]) & reset == 0


def test_a_finite_outlier_is_rejected_when_the_motors_state_their_speed(tmp_path):
    require_tool("gcc")
    lines = _driver_lines(tmp_path, _spec_with_max_speed(tmp_path, MAX_SPEED), "gcc", ("-O2",))
    implausible = STATUS_BITS["IMPLAUSIBLE_INPUT"]
    outlier, after = lines[9], lines[10:]
    assert int(outlier[0]) & implausible and float(outlier[1]) == float(outlier[2]) == 0
    assert all(int(line[0]) & implausible == 0 for line in after)
    assert all(int(line[0]) & implausible == 0 for line in lines[:9])
    # without max_speed the same outlier is taken (the check is the spec's choice)
    plain = _driver_lines(tmp_path / "plain", _spec_with_max_speed(tmp_path, None), "gcc", ("-O2",))
    assert int(plain[9][0]) & implausible == 0


def test_the_reference_rejects_the_same_samples(tmp_path):
    """The NumPy step decides as the C step: the outlier, and the moves the
    allowance takes after a run of rejected samples."""
    loaded = load(_spec_with_max_speed(tmp_path, MAX_SPEED))
    analysed = loaded.scheme.analyse(loaded)
    controller = ReferenceController(analysed.ir, analysed.tuning)
    state = controller.initial_state()
    ref = np.array([f.reference for f in analysed.ir.functions])
    jump = MAX_SPEED * analysed.ir.sample_time
    implausible = STATUS_BITS["IMPLAUSIBLE_INPUT"]
    q = np.array([0.05, 0.15])
    for _ in range(3):
        assert controller.step(state, q, ref).status & implausible == 0
    assert controller.step(state, q + [1e8, 0], ref).status & implausible
    # two samples since the last accepted one: up to two samples' travel is plausible
    assert controller.step(state, q + [1.9 * jump, 0], ref).status & implausible == 0
    assert controller.step(state, q + [1.9 * jump + 1.1 * jump, 0], ref).status & implausible
