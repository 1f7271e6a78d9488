"""Build a generated directory with the strict flags and run its harness."""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path

#: The flags every generated ``.c`` must compile clean under.
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


@dataclass(frozen=True)
class HarnessRun:
    returncode: int
    stdout: str
    passed: int
    failed: int


def build(directory: str | Path, cc: str = "gcc", extra_flags: tuple[str, ...] = ("-O2",)) -> Path:
    """Compile the harness (controller, CasADi files, plant) into ``harness``."""
    directory = Path(directory)
    flags = " ".join(STRICT_FLAGS + tuple(extra_flags))
    subprocess.run(["make", "-s", "-C", str(directory), "harness", f"CC={cc}", f"CFLAGS={flags}"],
                   check=True, capture_output=True, text=True)
    return directory / "harness"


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
