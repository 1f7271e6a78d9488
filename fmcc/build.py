"""The one runner of ``make`` and the C toolchain, with one error policy.

Every build of a generated directory goes through :func:`make` (a target of
the directory's own Makefile) or, for a tool the Makefile does not wrap (a
cross-compiler's link of a step driver, binutils' ``size``), through
:func:`run_tool`. Both raise :class:`~fmcc.errors.BuildError` and nothing
else: a tool that is not installed, a build that fails, a build that runs
past its timeout. Its message is one located line,

    DIR: make TARGET failed: <the first compiler error line>

which the command line prints with exit 2 (the machine or fmcc, not the
spec: see fmcc/errors.py); the tool's whole output stays on the error
(``output``) for ``--debug`` and for tests.
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

from fmcc.errors import BuildError

#: the flags every generated ``.c`` must compile clean under
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
#: how long one build may take (s): grasp18's harness at -O2 takes about 20 s,
#: a 180-motor random spec's a few minutes
BUILD_TIMEOUT_S = 1800.0

#: a compiler's or linker's diagnostic (gcc, clang, ld): ``FILE:LINE:COL: error: …``,
#: ``cc1: error: …``, ``ld: cannot find …``
_DIAGNOSTIC = re.compile(r"(?:\berror\b|\bfatal\b|undefined reference|cannot find|not found|No such file)",
                         re.IGNORECASE)
#: make's own summary lines, which repeat that a recipe failed and say nothing of why
_MAKE_SUMMARY = re.compile(r"^g?make(?:\[\d+\])?: \*\*\* ")


@dataclass(frozen=True)
class HarnessRun:
    returncode: int
    stdout: str
    passed: int
    failed: int


def first_error_line(output: str) -> str:
    """The line of a build's output that says why it failed: the first
    compiler diagnostic, else the first line that is not make's own
    summary, else make's summary itself (a recipe that failed silently,
    ``CC=false``)."""
    lines = [line.strip() for line in output.splitlines() if line.strip()]
    for line in lines:
        if _DIAGNOSTIC.search(line) and not _MAKE_SUMMARY.match(line):
            return line
    for line in lines:
        if not _MAKE_SUMMARY.match(line):
            return line
    return lines[0] if lines else "no output"


def run_tool(command: Sequence[str], directory: str | Path, *, what: str | None = None,
             timeout: float = BUILD_TIMEOUT_S, cwd: str | Path | None = None, hint: str = "") -> str:
    """Run one build command for ``directory`` (in ``cwd``, default the
    directory itself); its standard output. ``what`` names it in the error
    (default: the command's first word); ``hint``, what the user may do
    instead, ends the error's line."""
    what = what or Path(command[0]).name
    ending = f" ({hint})" if hint else ""
    try:
        done = subprocess.run([str(part) for part in command], cwd=cwd if cwd is not None else directory,
                              capture_output=True, text=True, timeout=timeout)
    except FileNotFoundError:
        raise BuildError(directory, what, f"{command[0]} is not installed (not on PATH){ending}") from None
    except subprocess.TimeoutExpired as expired:
        raise BuildError(directory, what, f"still running after {timeout:g} s{ending}",
                         _text(expired.stdout) + _text(expired.stderr)) from None
    if done.returncode != 0:
        output = done.stderr + done.stdout
        raise BuildError(directory, what, first_error_line(output) + ending, output)
    return done.stdout


def make(directory: str | Path, target: str, variables: Mapping[str, str] | None = None, *,
         options: Sequence[str] = (), timeout: float = BUILD_TIMEOUT_S, hint: str = "") -> str:
    """``make -s -C DIRECTORY [OPTIONS] TARGET NAME=VALUE…``; its standard
    output (what a target prints: ``size``'s table, a variable)."""
    command = ["make", "-s", "-C", str(directory), *options, target,
               *(f"{name}={value}" for name, value in (variables or {}).items())]
    # cwd stays the caller's: -C is make's own, and DIR may be relative
    return run_tool(command, directory, what=f"make {target}", timeout=timeout, cwd=".", hint=hint)


def strict_flags(extra_flags: Sequence[str] = ("-O2",)) -> str:
    """CFLAGS of a build: the strict flags and ``extra_flags``."""
    return " ".join((*STRICT_FLAGS, *extra_flags))


def build(directory: str | Path, cc: str = "gcc", extra_flags: tuple[str, ...] = ("-O2",)) -> Path:
    """Compile the harness (controller, CasADi files, plant) into ``harness``."""
    make(directory, "harness", {"CC": cc, "CFLAGS": strict_flags(extra_flags)})
    return Path(directory) / "harness"


def run_harness(directory: str | Path, *args: str, timeout: float = 300) -> HarnessRun:
    """Run the harness; parse its closing ``N passed, N failed`` line."""
    result = subprocess.run([str(Path(directory) / "harness"), *args], capture_output=True,
                            text=True, timeout=timeout)
    passed = failed = -1
    for line in result.stdout.splitlines():
        parts = line.replace(",", "").split()
        if len(parts) == 4 and parts[1] == "passed" and parts[3] == "failed":
            passed, failed = int(parts[0]), int(parts[2])
    return HarnessRun(result.returncode, result.stdout, passed, failed)


def _text(output) -> str:
    if output is None:
        return ""
    return output.decode(errors="replace") if isinstance(output, bytes) else output
