"""``fmcc simulate``'s C engine: the spec compiled into a cache, its harness
built once, run to write a trajectory file (:mod:`fmcc.trajectory`).

The cache is ``$FMCC_CACHE_DIR``, else ``$XDG_CACHE_HOME/fmcc``, else
``~/.cache/fmcc``. An entry is a generated directory with its built harness
and what the figures need (``fmcc.figures``: the scheme's figure plan,
pickled), named by the spec file and a key (the one digest module,
:func:`fmcc.codegen.fingerprint.entry_key`): the spec file's bytes, the
``--set`` overrides, every file of the installed fmcc package (its version,
Python sources, templates and runtime C: a change to fmcc that changes the
output gets a new entry, even without a version bump) and the compiler and
flags. So an override gets its own entry, and a warm run reads neither the
YAML nor the IR's exact matrices: it runs the harness and measures its
trajectory, in about a second. The files the spec names (URDFs) are not in
the key: the entry keeps their digests, and a changed one makes it stale.

An entry is built in a private staging directory and renamed into place in
one step, so that concurrent runs never see half an entry: the first rename
wins, a later one finds the entry there and drops its own copy. Staging left
by a killed run is removed by the next run once it is an hour old.
"""

from __future__ import annotations

import atexit
import importlib
import os
import pickle
import shutil
import stat
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from fmcc.build import STRICT_FLAGS, make, strict_flags
from fmcc.codegen.fingerprint import entry_key, file_digest
from fmcc.errors import BuildError, EngineError
from fmcc.progress import progress_bar
from fmcc.trajectory import Trajectory, read_trajectory

#: the C compiler and optimisation of cached harnesses
CC = "gcc"
OPTIMISATION = ("-O2",)
#: the figure plan of an entry, written last: an entry without it is not one
FIGURES = "fmcc.figures"
#: staging older than this (s) belongs to a run that died
STALE_STAGING_S = 3600.0


@dataclass(frozen=True)
class FigurePlan:
    """What measures a trajectory of an entry's harness: ``measure`` names a
    function ``module:name`` called as ``measure(plan, recorded)`` and
    returning the :class:`fmcc.scheme.SimulationRun`; ``plan`` is its data;
    ``samples`` the rows the run writes (for the progress bar)."""
    measure: str
    plan: Any
    samples: int
    description: str
    #: (path, SHA-256) of each file besides the spec the entry was compiled
    #: from (URDFs): a changed one makes the entry stale
    sources: tuple[tuple[str, str], ...] = ()

    def fresh(self) -> bool:
        return all(file_digest(path) == digest for path, digest in self.sources)

    def run(self, recorded: Trajectory):
        module, name = self.measure.split(":")
        return getattr(importlib.import_module(module), name)(self.plan, recorded)


def cache_root() -> Path:
    if os.environ.get("FMCC_CACHE_DIR"):
        return Path(os.environ["FMCC_CACHE_DIR"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "fmcc"
    return Path.home() / ".cache" / "fmcc"


def _spec_bytes(spec_path: str | Path) -> bytes:
    """The spec file's bytes, for its key: a regular file of at most the
    loader's size (OSError otherwise, which is a miss: the loader then
    reports the file, ``/dev/zero`` included)."""
    from fmcc.spec.yamlload import MAX_FILE_BYTES
    # O_NONBLOCK: opening a FIFO must not wait for a writer
    with open(os.open(spec_path, os.O_RDONLY | os.O_NONBLOCK), "rb") as file:
        if not stat.S_ISREG(os.fstat(file.fileno()).st_mode):
            raise OSError(f"{spec_path} is not a regular file")
        data = file.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise OSError(f"{spec_path} is larger than a spec may be")
    return data


def cache_key(spec_path: str | Path, overrides=()) -> str:
    """The key of the cache entry of a spec file with its overrides."""
    return entry_key(_spec_bytes(spec_path), overrides, " ".join((CC, *STRICT_FLAGS, *OPTIMISATION)))


def entry_path(spec_path: str | Path, overrides=()) -> Path:
    return cache_root() / f"{Path(spec_path).stem[:64]}-{cache_key(spec_path, overrides)[:24]}"


def _entry(entry: Path) -> tuple[Path, FigurePlan] | None:
    try:
        plan = pickle.loads((entry / FIGURES).read_bytes())
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
        return None
    return (entry / "harness", plan) if isinstance(plan, FigurePlan) else None


def cached_entry(spec_path: str | Path, overrides=()) -> tuple[Path, FigurePlan] | None:
    """The harness and figure plan of a built entry, or None (a miss, or an
    entry a changed URDF made stale)."""
    try:
        found = _entry(entry_path(spec_path, overrides))
    except OSError:
        return None
    return found if found and found[1].fresh() else None


def _remove_stale_staging(root: Path) -> None:
    now = time.time()
    for stale in root.glob(".staging-*"):
        try:
            if now - stale.stat().st_mtime > STALE_STAGING_S:
                shutil.rmtree(stale, ignore_errors=True)
        except OSError:
            pass


def cached_harness(spec_path: str | Path, overrides,
                   compile_entry: Callable[[], tuple[dict[str, str], FigurePlan]]) -> tuple[Path, FigurePlan]:
    """The built harness of a spec and its figure plan, from the cache;
    ``compile_entry`` (analysis and codegen, seconds to a minute: the
    generated files and the plan) is called only on a miss."""
    try:
        entry = entry_path(spec_path, overrides)
    except OSError:
        # not a regular file (a pipe, <(...)): no key, built for this run only
        scratch = tempfile.mkdtemp(prefix="fmcc-run-")
        atexit.register(shutil.rmtree, scratch, ignore_errors=True)
        entry = Path(scratch) / "entry"
    found = _entry(entry)
    if found and found[1].fresh():
        return found
    if found:
        # a URDF it was compiled from changed: build it again
        shutil.rmtree(entry, ignore_errors=True)
    generated, plan = compile_entry()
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
        try:
            make(staging, "harness", {"CC": CC, "CFLAGS": strict_flags(OPTIMISATION)},
                 hint="the C engine needs make and gcc; or --engine reference")
        except BuildError:
            # kept, so that the directory the error names can be looked at;
            # a later run removes it once it is STALE_STAGING_S old
            staging = None
            raise
        (staging / FIGURES).write_bytes(pickle.dumps(plan))
        try:
            os.rename(staging, entry)
        except OSError:
            # another run renamed its entry first (ENOTEMPTY, EEXIST): take that one
            if _entry(entry) is None:
                raise
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
    return entry / "harness", plan


def recorded_run(spec_path: str | Path, overrides,
                 compile_entry: Callable[[], tuple[dict[str, str], FigurePlan]]) -> tuple[FigurePlan, Trajectory]:
    """The figure plan and the trajectory of the spec's generated C, from
    the cache (built on a miss)."""
    harness, plan = cached_harness(spec_path, overrides, compile_entry)
    recorded, _ = run_trajectory(harness, plan.samples, plan.description)
    return plan, recorded


def run_cached(spec_path: str | Path, overrides=(),
               compile_entry: Callable[[], tuple[dict[str, str], FigurePlan]] | None = None):
    """The :class:`~fmcc.scheme.SimulationRun` of the spec's generated C:
    None on a miss when ``compile_entry`` is None (the caller then loads the
    spec and calls again with it)."""
    if compile_entry is None:
        found = cached_entry(spec_path, overrides)
        if found is None:
            return None
        harness, plan = found
        recorded, _ = run_trajectory(harness, plan.samples, plan.description)
    else:
        plan, recorded = recorded_run(spec_path, overrides, compile_entry)
    return plan.run(recorded)


def run_trajectory(harness: Path, samples: int, description: str,
                   timeout: float = 3600) -> tuple[Trajectory, str]:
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
                if bar.disable:   # no terminal: nothing to draw, no polling
                    try:
                        process.wait(timeout=timeout)
                    except subprocess.TimeoutExpired:
                        raise EngineError(f"the generated harness {harness} ran longer than {timeout} s") from None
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
