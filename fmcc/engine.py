"""``fmcc simulate``'s C engine: the spec compiled into a cache, its harness
built once, run to write a trajectory file (:mod:`fmcc.trajectory`).

The cache is ``$FMCC_CACHE_DIR``, else ``$XDG_CACHE_HOME/fmcc``, else
``~/.cache/fmcc``. An entry is a generated directory with its built harness,
named by the spec and a key: the SHA-256 of the spec's fingerprint (fmcc's
version, the validated spec after ``--set``, every template and runtime file:
:mod:`fmcc.codegen.fingerprint`), of fmcc's Python sources (a development
change that alters the output gets its own entry) and of the compiler and
flags. So a ``--set`` that changes the generated code gets its own entry, and
a warm run needs no analysis: the key comes from the validated spec alone.

An entry is built in a private staging directory and renamed into place in
one step, so that concurrent runs never see half an entry: the first rename
wins, a later one finds the entry there and drops its own copy. Staging left
by a killed run is removed by the next run once it is an hour old.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from importlib.resources import files
from pathlib import Path
from typing import Callable

from fmcc.build import STRICT_FLAGS
from fmcc.codegen.fingerprint import fingerprint
from fmcc.progress import progress_bar
from fmcc.trajectory import TrajectoryFile, read_trajectory

#: the C compiler and optimisation of cached harnesses
CC = "gcc"
OPTIMISATION = ("-O2",)
#: a file an entry holds once its harness is built (the last thing written)
BUILT = "fmcc.built"
#: staging older than this (s) belongs to a run that died
STALE_STAGING_S = 3600.0


class EngineError(RuntimeError):
    """The harness could not be built or run (not a spec error)."""


def cache_root() -> Path:
    if os.environ.get("FMCC_CACHE_DIR"):
        return Path(os.environ["FMCC_CACHE_DIR"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "fmcc"
    return Path.home() / ".cache" / "fmcc"


def _python_sources() -> bytes:
    digest = hashlib.sha256()
    root = files("fmcc")
    for path in sorted(Path(str(root)).rglob("*.py")):
        digest.update(str(path.relative_to(Path(str(root)))).encode() + b"\n" + path.read_bytes())
    return digest.digest()


def cache_key(spec) -> str:
    """The key of the cache entry of a validated spec (see the module docstring)."""
    digest = hashlib.sha256()
    digest.update(fingerprint(spec).encode())
    digest.update(_python_sources())
    digest.update(" ".join((CC, *STRICT_FLAGS, *OPTIMISATION)).encode())
    return digest.hexdigest()


def entry_path(spec) -> Path:
    return cache_root() / f"{spec.name}-{cache_key(spec)[:24]}"


def _remove_stale_staging(root: Path) -> None:
    now = time.time()
    for stale in root.glob(".staging-*"):
        try:
            if now - stale.stat().st_mtime > STALE_STAGING_S:
                shutil.rmtree(stale, ignore_errors=True)
        except OSError:
            pass


def cached_harness(loaded, compile_files: Callable[[], dict[str, str]]) -> tuple[Path, bool]:
    """The built harness of ``loaded``'s spec and whether it was in the cache
    already; ``compile_files`` (analysis and codegen, seconds to a minute) is
    called only on a miss."""
    entry = entry_path(loaded.spec)
    if (entry / BUILT).is_file():
        return entry / "harness", True
    generated = compile_files()
    root = entry.parent
    try:
        root.mkdir(parents=True, exist_ok=True)
        _remove_stale_staging(root)
        staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=root))
    except OSError as error:
        raise EngineError(f"cannot use the cache {root}: {error.strerror} (set FMCC_CACHE_DIR)") from None
    try:
        for name, text in generated.items():
            (staging / name).write_text(text, encoding="utf-8")
        flags = " ".join(STRICT_FLAGS + OPTIMISATION)
        make = subprocess.run(["make", "-s", "-C", str(staging), "harness", f"CC={CC}", f"CFLAGS={flags}"],
                              capture_output=True, text=True)
        if make.returncode != 0:
            raise EngineError(f"building the generated harness failed:\n{make.stderr[-4000:]}")
        (staging / BUILT).write_text("built\n", encoding="utf-8")
        try:
            os.rename(staging, entry)
        except OSError:
            # another run renamed its entry first (ENOTEMPTY, EEXIST): take that one
            if not (entry / BUILT).is_file():
                raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return entry / "harness", False


def run_trajectory(harness: Path, samples: int, description: str,
                   timeout: float = 3600) -> tuple[TrajectoryFile, str]:
    """Run ``harness --trajectory`` into a temporary file; the trajectory and
    the harness's own report (its checks: exit 1 when one fails, which the
    figures measured in Python report as well). ``samples``, the rows the
    run will write, drives the progress bar from the file's growing size."""
    with tempfile.TemporaryDirectory(prefix="fmcc-run-") as scratch:
        path = Path(scratch) / "trajectory"
        out_path, err_path = Path(scratch) / "stdout", Path(scratch) / "stderr"
        bar = progress_bar(samples, description)
        start, layout = time.monotonic(), None
        with open(out_path, "w") as stdout, open(err_path, "w") as stderr:
            process = subprocess.Popen([str(harness), "--trajectory", str(path)], stdout=stdout,
                                       stderr=stderr)
            try:
                while process.poll() is None:
                    if time.monotonic() - start > timeout:
                        process.kill()
                        raise EngineError(f"the generated harness {harness} ran longer than {timeout} s")
                    layout = layout or _layout(path)
                    if layout:
                        rows = (path.stat().st_size - layout[0]) // layout[1]
                        bar.update(max(0, rows - bar.n))
                    time.sleep(0.05)
            finally:
                if process.poll() is None:
                    process.kill()
                    process.wait()
                bar.close()
        if process.returncode not in (0, 1) or not path.is_file():
            raise EngineError(f"the generated harness {harness} ended with exit {process.returncode}:\n"
                              f"{err_path.read_text()[-2000:]}")
        return read_trajectory(path), out_path.read_text()


def _layout(path: Path) -> tuple[int, int] | None:
    """(header bytes, bytes per row) once the header is written, for the
    progress bar only."""
    try:
        with open(path, "rb") as file:
            head = file.read(1 << 20)
    except OSError:
        return None
    marker = head.find(b"\ndata\n")
    for line in head[:max(marker, 0)].split(b"\n"):
        if line.startswith(b"columns "):
            return marker + 6, 8 * int(line.split()[1])
    return None
