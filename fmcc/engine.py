"""``fmcc simulate``'s C engine: the spec compiled into a cache, its harness
built once, run to write a trajectory file (:mod:`fmcc.trajectory`).

**Where.** ``$FMCC_CACHE_DIR``, else ``$XDG_CACHE_HOME/fmcc``, else
``~/.cache/fmcc``; ``rm -r`` it to clear it (docs/hardening.md, "The
simulate cache"). An entry is a generated directory with its built harness,
its figure plan (``fmcc.figures.json``: the data the figures are measured
with, :mod:`fmcc.plan_json`) and its manifest (``fmcc.manifest.json``),
named by the spec file's name and its key.

**The key** (:func:`fmcc.codegen.fingerprint.entry_key`) is made of what is
cheap to know without loading the spec, so that a warm run neither
validates the YAML nor analyses (about a second): the spec's bytes (read
once a process, :func:`fmcc.spec.yamlload.spec_bytes`), the ``--set``
overrides, where the spec is (its folder, resolved: relative ``urdf:``
paths start there), what ``package://`` resolution reads (the ROS search
paths, the data packages beside fmcc on ``sys.path``, the directory each
package the spec names resolves to), fmcc (its version and every file of
its package, Python included), the Python libraries that shape the output,
and the compiler (its resolved path, ``gcc -v``) with its flags and the
environment gcc and make read.

**What an entry records and what is checked.** The manifest holds the key,
fmcc's version, the SHA-256 of every file of the entry (the harness that is
executed, the figure plan that is loaded, the sources a MuJoCo build
compiles) and the files the spec resolved (URDFs: absolute resolved path
and SHA-256). All of it is checked before anything of the entry is run or
loaded: the entry and each file must be this user's, not writable by group
or others, regular files (no link, no directory, no FIFO), the harness
executable, every digest equal, every resolved source unchanged. A damaged
or stale entry is removed and built again (it heals); one that belongs to
another user, or a cache that others may write, is not used: the run builds
in a private temporary directory, with one warning line.

**Building.** An entry is built while an ``fcntl.flock`` on
``.NAME.lock`` in the cache is held, so that two runs of one spec build it
once (the second waits, then finds it), in a private staging directory
renamed into place in one step. Staging left by a killed run is removed by
the next run once it is an hour old. A spec that is not a regular file (a
FIFO, ``<(...)``) has no place that its name stands for, and is built for
this run only.

**check's reports** (:func:`cached_report`) and **compile's files**
(:func:`cached_files`) live beside the entries, one JSON file each, keyed as
an entry is (but for the toolchain), a report with the working directory,
the spec's path as given and check's options, and checked the same way
before they are read (docs/hardening.md, "check's reports in the cache").
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import functools
import hashlib
import importlib
import json
import os
import re
import shutil
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from fmcc import __version__
from fmcc.build import STRICT_FLAGS, make, strict_flags
from fmcc.codegen.fingerprint import entry_key, file_digest
from fmcc.errors import BuildError, EngineError, SpecError
from fmcc.plan_json import Codec, PlanDecodeError
from fmcc.progress import progress_bar
from fmcc.spec.yamlload import SpecBytes, spec_bytes
from fmcc.trajectory import Trajectory, read_trajectory

#: the C compiler and optimisation of cached harnesses
CC = "gcc"
OPTIMISATION = ("-O2",)
#: an entry's figure plan, and its manifest (written last: an entry without
#: it is not one)
FIGURES = "fmcc.figures.json"
MANIFEST = "fmcc.manifest.json"
#: the manifest's format
ENTRY_FORMAT = 1
#: the largest manifest or figure plan read into memory to be checked (B)
MAX_KEPT_BYTES = 256 << 20
#: staging older than this (s) belongs to a run that died
STALE_STAGING_S = 3600.0
#: the figure plans an entry may hold: a scheme's name → the module that
#: measures its runs (``run_of``) and lists its plan's types
#: (``FIGURE_TYPES``). A table of string imports that lead down, like the
#: registry's (fmcc.schemes): an entry's data selects a row, never names code
PLANS = {
    "function_modes": "fmcc.schemes.function_modes.engines.c",
    "virtual_arms": "fmcc.schemes.virtual_arms.engines.c",
}
#: the Python libraries whose versions shape an entry (the IR, the C CasADi
#: writes, the rendering, check's analysis): part of the key
LIBRARIES = ("casadi", "sympy", "numpy", "scipy", "jinja2", "pydantic", "yaml")
#: the environment gcc and make read besides their arguments: part of the key
BUILD_ENVIRONMENT = ("MAKEFLAGS", "MAKEFILES", "GCC_EXEC_PREFIX", "COMPILER_PATH", "CPATH",
                     "C_INCLUDE_PATH", "LIBRARY_PATH")


@dataclass(frozen=True)
class FigurePlan:
    """What measures a trajectory of an entry's harness: ``scheme`` names
    the row of :data:`PLANS` whose ``run_of(plan, recorded)`` returns the
    :class:`fmcc.scheme.SimulationRun`; ``plan`` is its data; ``samples``
    the rows the run writes (for the progress bar)."""
    scheme: str
    plan: Any
    samples: int
    description: str
    #: (absolute resolved path, SHA-256) of each file besides the spec the
    #: entry was compiled from (URDFs): a changed one makes the entry stale
    sources: tuple[tuple[str, str], ...] = ()

    def fresh(self) -> bool:
        return unchanged(self.sources)

    def run(self, recorded: Trajectory):
        return _plan_module(self.scheme).run_of(self.plan, recorded)


def unchanged(sources) -> bool:
    """Whether every (path, SHA-256) of ``sources`` still holds."""
    return all(file_digest(path) == digest for path, digest in sources)


def _plan_module(scheme: str):
    return importlib.import_module(PLANS[scheme])


@functools.cache
def _codec(scheme: str) -> Codec:
    """The JSON codec of a scheme's figure plans: :class:`FigurePlan` and
    the types its module allows (``FIGURE_TYPES``), nothing else."""
    return Codec((FigurePlan, *_plan_module(scheme).FIGURE_TYPES))


def cache_root() -> Path:
    if os.environ.get("FMCC_CACHE_DIR"):
        return Path(os.environ["FMCC_CACHE_DIR"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "fmcc"
    return Path.home() / ".cache" / "fmcc"


# ------------------------------------------------------------------ the key

@functools.cache
def toolchain() -> str:
    """The compiler and make as this run finds them, with the flags and the
    environment they read: what a harness is built with (cached for the
    process: one ``gcc -v``, a few milliseconds)."""
    parts = [" ".join((CC, *STRICT_FLAGS, *OPTIMISATION))]
    for tool in (CC, "make"):
        found = shutil.which(tool)
        if found is None:
            parts.append(f"{tool}: not found")
            continue
        real = os.path.realpath(found)
        status = os.stat(real)
        parts.append(f"{tool}: {real} {status.st_size} {status.st_mtime_ns}")
    try:
        # the version, the target and how it was configured
        parts.append(subprocess.run([CC, "-v"], capture_output=True, text=True, timeout=30).stderr)
    except (OSError, subprocess.SubprocessError) as error:
        parts.append(f"{CC} -v: {error}")
    parts += [f"{name}={os.environ[name]}" for name in BUILD_ENVIRONMENT if name in os.environ]
    return "\n".join(parts)


def _libraries() -> list[tuple[str, str]]:
    """Each library of :data:`LIBRARIES` as found (its package's file, size
    and time: an upgrade replaces it), without importing it or reading its
    metadata (a tenth of a second)."""
    import importlib.util
    found = []
    for name in LIBRARIES:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.origin:
            found.append((f"library {name}", "missing"))
            continue
        status = os.stat(spec.origin)
        found.append((f"library {name}", f"{spec.origin} {status.st_size} {status.st_mtime_ns}"))
    return found


#: a package a spec (or an override) names: ``package://NAME/``
_PACKAGE = re.compile(rb"package://([^/\s\"'#]+)")


def _package_places(name: str) -> list[Path]:
    """Where package ``name`` may be, in the order
    :func:`fmcc.robots.packages.search_path` tries them (the engine may not
    import the URDF reader: they are one layer; tests/shared/test_cache_trust.py
    checks that the two agree)."""
    places = []
    for entry in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        places.append(Path(entry) if Path(entry).name == name else Path(entry) / name)
    places += [Path(prefix) / "share" / name
               for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep))]
    places += [Path(entry) / "cmeel.prefix" / "share" / name for entry in sys.path if entry]
    return places + [Path(sys.prefix) / "share" / name]


def resolution(spec: SpecBytes, overrides=()) -> list[tuple[str, str]]:
    """What decides which files the spec's references name, found without
    loading it: the spec's folder (resolved: relative paths start there),
    the ROS search paths, the data packages beside fmcc, the directory each
    package the spec or an override names resolves to, and the working
    directory when a ``file://`` reference may be relative to it."""
    text = spec.data + b"\n".join(o.encode() for o in overrides)
    folder = os.path.dirname(os.path.abspath(spec.path))
    # a pipe's folder is its name's: /dev/fd resolves to one of this process
    found = [("folder", os.path.realpath(folder) if spec.regular else folder)]
    found += [(name, os.environ.get(name, "")) for name in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH")]
    found.append(("data packages", os.pathsep.join(
        os.path.realpath(entry) for entry in sys.path if entry and os.path.isdir(os.path.join(entry, "cmeel.prefix")))))
    for name in sorted(set(_PACKAGE.findall(text))):
        places = _package_places(name.decode(errors="replace"))
        first = next((place for place in places if place.is_dir()), None)
        found.append((f"package {name.decode(errors='replace')}",
                      os.path.realpath(first) if first else "not found"))
    if b"file://" in text:
        found.append(("working directory", os.getcwd()))
    return found + _libraries()


def cache_key(spec_path: str | Path, overrides=()) -> str:
    """The key of the cache entry of a spec file with its overrides (module
    docstring); :class:`SpecError` when the file cannot be read."""
    spec = spec_bytes(spec_path)
    return entry_key(spec.data, overrides, toolchain(), resolution(spec, overrides))


def entry_path(spec_path: str | Path, overrides=()) -> Path:
    """Where the cache entry of a spec file with its overrides is."""
    return cache_root() / _entry_name(spec_bytes(spec_path), cache_key(spec_path, overrides))


# --------------------------------------------------------- checking an entry

class _Damaged(Exception):
    """An entry that cannot be trusted and may be removed: built again."""


class _NotUsed(Exception):
    """A cache or an entry that is not this run's to use or remove: the run
    builds in a private directory and says why in one warning line."""


def _private(path: Path, status: os.stat_result, what: str) -> None:
    """Refuse, as ssh does a ``~/.ssh`` others can change, what another
    user owns or the group or others may write (``what`` says which)."""
    if status.st_uid != os.geteuid():
        raise _NotUsed(f"{what} {path} not used: it belongs to uid {status.st_uid}, not to you "
                       f"(uid {os.geteuid()})")
    if status.st_mode & 0o022:
        raise _NotUsed(f"{what} {path} not used: its group or others may write it (chmod go-w {path})")


def _file_digest(path: Path, *, keep: bool = False) -> tuple[str, bytes | None, int]:
    """(SHA-256, the bytes if ``keep``, the mode) of an entry's file, read
    through no link, as a regular file of this user that only they may
    write (of at most MAX_KEPT_BYTES if kept); _Damaged otherwise."""
    try:
        # O_NONBLOCK: a FIFO planted in an entry must not hang the run
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as error:
        raise _Damaged(f"{path.name}: {error.strerror}") from None
    status = os.fstat(fd)
    if not stat.S_ISREG(status.st_mode):
        os.close(fd)
        raise _Damaged(f"{path.name} is not a regular file")
    with open(fd, "rb") as file:
        if status.st_uid != os.geteuid() or status.st_mode & 0o022:
            raise _Damaged(f"{path.name} is another's or writable by others")
        if keep and status.st_size > MAX_KEPT_BYTES:
            raise _Damaged(f"{path.name} is too large")
        digest, kept = hashlib.sha256(), []
        try:
            while chunk := file.read(1 << 20):
                digest.update(chunk)
                if keep:
                    kept.append(chunk)
        except OSError as error:
            raise _Damaged(f"{path.name}: {error.strerror}") from None
    return digest.hexdigest(), b"".join(kept) if keep else None, status.st_mode


_HEX = re.compile(r"[0-9a-f]{64}")


def _manifest(data: bytes, key: str) -> dict:
    """The manifest's data, checked for its form, the key and the version."""
    try:
        manifest = json.loads(data.decode("utf-8"))
    except (ValueError, RecursionError):
        raise _Damaged("the manifest is not JSON") from None
    if not isinstance(manifest, dict) or manifest.get("fmcc_cache_entry") != ENTRY_FORMAT:
        raise _Damaged("the manifest is not one")
    if manifest.get("key") != key or manifest.get("fmcc") != __version__:
        raise _Damaged("the manifest is of another key or fmcc")
    files, sources = manifest.get("files"), manifest.get("sources")
    if (manifest.get("scheme") not in PLANS or not isinstance(files, dict)
            or not {"harness", FIGURES} <= set(files)
            or not all(isinstance(name, str) and name not in ("", ".", "..", MANIFEST) and "/" not in name
                       and isinstance(digest, str) and _HEX.fullmatch(digest) for name, digest in files.items())
            or not _sources_form(sources)):
        raise _Damaged("the manifest is malformed")
    return manifest


def _sources_form(sources) -> bool:
    """Whether ``sources`` has the form an entry records its resolved files
    in: a list of [path, SHA-256] string pairs."""
    return isinstance(sources, list) and all(
        isinstance(s, list) and len(s) == 2 and all(isinstance(x, str) for x in s) for s in sources)


def _checked_entry(entry: Path, key: str) -> tuple[Path, FigurePlan] | None:
    """The harness and figure plan of the entry at ``entry``, every file of
    it checked (module docstring) before anything is run or loaded; None
    when there is none, _Damaged or _NotUsed otherwise."""
    try:
        status = os.lstat(entry)
    except FileNotFoundError:
        return None
    except OSError as error:
        raise _NotUsed(f"the cache entry {entry} not used: {error.strerror}") from None
    if not stat.S_ISDIR(status.st_mode):
        raise _Damaged("not a directory")
    _private(entry, status, "the cache entry")
    manifest = _manifest(_file_digest(entry / MANIFEST, keep=True)[1], key)
    figures = None
    for name, digest in manifest["files"].items():
        found, data, mode = _file_digest(entry / name, keep=name == FIGURES)
        if found != digest:
            raise _Damaged(f"{name} is not the file built")
        if name == "harness" and not mode & stat.S_IXUSR:
            raise _Damaged("the harness is not executable")
        figures = data if name == FIGURES else figures
    sources = tuple(tuple(source) for source in manifest["sources"])
    if not unchanged(sources):
        raise _Damaged("a file the spec names changed")
    try:
        plan = _codec(manifest["scheme"]).loads(figures)
    except PlanDecodeError as error:
        raise _Damaged(str(error)) from None
    if not isinstance(plan, FigurePlan) or plan.scheme != manifest["scheme"] or plan.sources != sources:
        raise _Damaged("the figure plan is not the manifest's")
    return entry / "harness", plan


def cached_entry(spec_path: str | Path, overrides=()) -> tuple[Path, FigurePlan] | None:
    """The harness and figure plan of a built, intact entry, or None (a
    miss, or an entry that :func:`cached_harness` will heal, or not use)."""
    try:
        spec = spec_bytes(spec_path)
        if not spec.regular:
            return None
        key = cache_key(spec_path, overrides)
        return _checked_entry(cache_root() / _entry_name(spec, key), key)
    except (SpecError, _Damaged, _NotUsed, OSError):
        return None


def _entry_name(spec: SpecBytes, key: str) -> str:
    return f"{Path(spec.path).stem[:64]}-{key[:24]}"


# --------------------------------------------------------- building an entry

def _remove_stale_staging(root: Path) -> None:
    now = time.time()
    for stale in root.glob(".staging-*"):
        try:
            if now - stale.lstat().st_mtime > STALE_STAGING_S:
                shutil.rmtree(stale, ignore_errors=True)
        except OSError:
            pass


def _build(directory: Path, key: str, generated: dict[str, str], plan: FigurePlan) -> FigurePlan:
    """Write and build an entry in ``directory``, its manifest last; the
    figure plan as it reads back (so that a cold run measures with what a
    warm one will)."""
    for name, text in generated.items():
        (directory / name).write_text(text, encoding="utf-8")
    make(directory, "harness", {"CC": CC, "CFLAGS": strict_flags(OPTIMISATION)},
         hint="the C engine needs make and gcc; or --engine reference")
    figures = _codec(plan.scheme).dumps(plan)
    (directory / FIGURES).write_bytes(figures)
    files = {}
    for path in sorted(directory.iterdir()):
        # only the owner writes an entry, whatever the umask (it is checked)
        os.chmod(path, stat.S_IMODE(path.lstat().st_mode) & ~0o022)
        files[path.name] = _file_digest(path)[0]
    manifest = {"fmcc_cache_entry": ENTRY_FORMAT, "fmcc": __version__, "key": key, "scheme": plan.scheme,
                "files": files, "sources": [list(source) for source in plan.sources]}
    (directory / MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    os.chmod(directory / MANIFEST, 0o644)
    return _codec(plan.scheme).loads(figures)


def _build_private(compile_entry, key: str) -> tuple[Path, FigurePlan]:
    """An entry for this run only, in a private temporary directory."""
    try:
        scratch = tempfile.mkdtemp(prefix="fmcc-run-")
        atexit.register(shutil.rmtree, scratch, ignore_errors=True)
        generated, plan = compile_entry()
        return Path(scratch) / "harness", _build(Path(scratch), key, generated, plan)
    except OSError as error:
        raise EngineError(f"cannot build the harness in a temporary directory: {error.strerror}") from None


def _once(function):
    """``function`` called at most once, its result kept: a build that
    fails in the cache and is made again in private analyses once."""
    return functools.cache(function)


def _build_entry(entry: Path, key: str, compile_entry) -> tuple[Path, FigurePlan]:
    """Build the entry at ``entry`` (absent: the caller holds its lock) in
    staging renamed into place."""
    root = entry.parent
    _remove_stale_staging(root)
    generated, plan = compile_entry()
    staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=root))
    try:
        try:
            built = _build(staging, key, generated, plan)
        except BuildError:
            # kept, so that the directory the error names can be looked at;
            # a later run removes it once it is STALE_STAGING_S old
            staging = None
            raise
        os.rename(staging, entry)
        staging = None
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
    return entry / "harness", built


def _remove(entry: Path) -> None:
    """Remove a damaged entry: renamed aside in one step (the name is free
    at once), then deleted (what cannot be is staging for a later run)."""
    try:
        if not stat.S_ISDIR(os.lstat(entry).st_mode):
            os.unlink(entry)
            return
        aside = Path(tempfile.mkdtemp(prefix=".staging-removed-", dir=entry.parent))
        os.rename(entry, aside / "entry")
    except FileNotFoundError:
        return
    except OSError as error:
        raise _NotUsed(f"the cache entry {entry} not used: it is damaged and cannot be removed "
                       f"({error.strerror})") from None
    shutil.rmtree(aside, ignore_errors=True)


@contextlib.contextmanager
def _locked(root: Path, name: str):
    """Hold the exclusive ``flock`` of the entry ``name`` (waiting for a
    run that builds it). The lock file stays: removing it would let a
    third run lock a new file while the second holds the old one."""
    path = root / f".{name}.lock"
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
    except OSError as error:
        raise _NotUsed(f"the cache {root} not used: cannot open its lock {path.name} ({error.strerror})") from None
    try:
        status = os.fstat(fd)
        if not stat.S_ISREG(status.st_mode) or status.st_uid != os.geteuid():
            raise _NotUsed(f"the cache {root} not used: its lock {path.name} is not this user's file")
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _cache_folder() -> Path:
    """The cache's folder, made private if it is new; _NotUsed when it is
    not this user's alone."""
    root = cache_root()
    try:
        if not root.exists():
            root.parent.mkdir(parents=True, exist_ok=True)
            with contextlib.suppress(FileExistsError):
                root.mkdir(mode=0o700)
        status = root.stat()
    except OSError as error:
        raise _NotUsed(f"the cache {root} not used: {error.strerror} (set FMCC_CACHE_DIR)") from None
    if not stat.S_ISDIR(status.st_mode):
        raise _NotUsed(f"the cache {root} not used: it is not a directory")
    _private(root, status, "the cache")
    return root


def cached_harness(spec_path: str | Path, overrides,
                   compile_entry: Callable[[], tuple[dict[str, str], FigurePlan]]) -> tuple[Path, FigurePlan]:
    """The built harness of a spec and its figure plan, from the cache
    (checked, healed: module docstring); ``compile_entry`` (analysis and
    codegen, seconds to a minute: the generated files and the plan) is
    called only when the entry must be built."""
    spec = spec_bytes(spec_path)
    key = cache_key(spec_path, overrides)
    compile_entry = _once(compile_entry)
    if not spec.regular:
        # a pipe's name (/dev/fd/63) stands for nothing: this run only
        return _build_private(compile_entry, key)
    try:
        entry = _cache_folder() / _entry_name(spec, key)
        with contextlib.suppress(_Damaged):
            found = _checked_entry(entry, key)
            if found:
                return found
        with _locked(entry.parent, entry.name):
            try:
                found = _checked_entry(entry, key)
                if found:
                    return found
            except _Damaged:
                _remove(entry)
            return _build_entry(entry, key, compile_entry)
    except OSError as error:
        # the cache cannot be written (full, read-only): this run goes on
        refused = _NotUsed(f"the cache {cache_root()} not used: {error.strerror}")
    except _NotUsed as error:
        refused = error
    print(f"warning: {refused}; built for this run only", file=sys.stderr)
    return _build_private(compile_entry, key)


def recorded_run(spec_path: str | Path, overrides,
                 compile_entry: Callable[[], tuple[dict[str, str], FigurePlan]]) -> tuple[FigurePlan, Trajectory]:
    """The figure plan and the trajectory of the spec's generated C, from
    the cache (built on a miss)."""
    harness, plan = cached_harness(spec_path, overrides, compile_entry)
    recorded, _ = run_trajectory(harness, plan.samples, plan.description)
    return plan, recorded


def run_cached(spec_path: str | Path, overrides=(),
               compile_entry: Callable[[], tuple[dict[str, str], FigurePlan]] | None = None,
               before_run: Callable[[FigurePlan], None] | None = None):
    """The :class:`~fmcc.scheme.SimulationRun` of the spec's generated C:
    None on a miss when ``compile_entry`` is None (the caller then loads the
    spec and calls again with it). On a hit, ``before_run(plan)`` may refuse
    the run (its scheme lacks what the command asks) before it starts."""
    if compile_entry is None:
        found = cached_entry(spec_path, overrides)
        if found is None:
            return None
        harness, plan = found
        if before_run is not None:
            before_run(plan)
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
            try:
                process = subprocess.Popen([str(harness), "--trajectory", str(path)], stdout=stdout,
                                           stderr=stderr)
            except OSError as error:   # removed by a run that healed the entry meanwhile
                raise EngineError(f"cannot run the generated harness {harness}: {error.strerror}") from None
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


# ------------------------------------------- check's reports, compile's files

#: a kept JSON entry's kinds: (its file's prefix, the format tag, the
#: format, the payload's key), for check's report and compile's files
JSON_ENTRIES = {"report": ("check", "fmcc_check_report", 1, "report"),
                "files": ("compile", "fmcc_compiled_files", 1, "files")}


def _json_entry_path(root: Path, spec: SpecBytes, key: str, kind: str) -> Path:
    return root / f"{JSON_ENTRIES[kind][0]}-{_entry_name(spec, key)}.json"


def _payload_form(kind: str, payload) -> bool:
    """Whether a kept payload has its kind's form: a report is a dict, the
    files a dict of names (no path in them) to texts."""
    if not isinstance(payload, dict):
        return False
    return kind == "report" or all(
        isinstance(name, str) and name not in ("", ".", "..") and "/" not in name and "\\" not in name
        and isinstance(text, str) for name, text in payload.items())


def _checked_json(path: Path, key: str, kind: str) -> tuple[str, dict] | None:
    """(the scheme's name, the payload) of the JSON entry at ``path``,
    checked as an entry's files are (this user's regular file that only
    they may write, the key, fmcc's version, the files the spec resolved
    unchanged); None when there is none, _Damaged otherwise."""
    _, tag, form, field = JSON_ENTRIES[kind]
    try:
        os.lstat(path)
    except FileNotFoundError:
        return None
    _, data, _ = _file_digest(path, keep=True)
    try:
        entry = json.loads(data.decode("utf-8"))
    except (ValueError, RecursionError):
        raise _Damaged(f"the {kind} entry is not JSON") from None
    if (not isinstance(entry, dict) or entry.get(tag) != form
            or entry.get("key") != key or entry.get("fmcc") != __version__
            or entry.get("scheme") not in PLANS or not _payload_form(kind, entry.get(field))
            or not _sources_form(entry.get("sources"))):
        raise _Damaged(f"the {kind} entry is not one of this key")
    if not unchanged(entry["sources"]):
        raise _Damaged("a file the spec names changed")
    return entry["scheme"], entry[field]


def source_digests(sources) -> list[list[str]]:
    """(absolute path, links kept, and SHA-256) of each file a spec names,
    taken when the spec is loaded: a report is kept under these, and only
    while they still hold when it is written (a URDF edited during the
    analysis leaves no entry; a link repointed later is a changed file)."""
    return [[os.path.abspath(s), file_digest(s)] for s in sources]


def _write_json(path: Path, key: str, kind: str, scheme: str, payload: dict, sources: list[list[str]]) -> None:
    """Write a JSON entry in one step (a reader sees the whole file or
    none; two writers of one key write the same bytes); nothing where a
    file the spec names changed since it was read."""
    if not unchanged(sources):
        return
    _, tag, form, field = JSON_ENTRIES[kind]
    entry = {tag: form, "fmcc": __version__, "key": key, "scheme": scheme, "sources": sources, field: payload}
    fd, staging = tempfile.mkstemp(prefix=f".staging-{kind}-", dir=path.parent)
    try:
        with open(fd, "w", encoding="utf-8") as file:
            json.dump(entry, file)   # in the payload's own order: a report's text lists keys in it
        os.chmod(staging, 0o644)
        os.replace(staging, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(staging)
        raise


def _cached_json(kind: str, spec_path: str | Path, overrides, shaped_by: str,
                 compute: Callable[[], tuple[str, dict, list]], fresh: bool = False) -> tuple[str, dict]:
    """(the scheme's name, the payload) from the cache when an entry of its
    key is there and intact, else from ``compute`` (the scheme's name, the
    payload, and the :func:`source_digests` of the files the spec resolved,
    taken as it loaded), then kept. The key is the simulate entry's but for
    the toolchain, with ``shaped_by``: what else the payload depends on.
    Nothing is kept of a spec that fails (``compute`` raises), of a payload
    JSON cannot hold, nor when the cache cannot be used: then the payload
    is computed, and no warning is printed. ``fresh`` computes it whatever
    the cache holds, and keeps it."""
    path = None
    with contextlib.suppress(SpecError):    # the analysis says what is wrong with the file, located
        spec = spec_bytes(spec_path)
        # the simulate entry's key less the toolchain, which shapes a harness,
        # not a report or the sources (and costs a gcc -v)
        base = entry_key(spec.data, overrides, "check: no toolchain", resolution(spec, overrides))
        key = hashlib.sha256(f"{base}\0{shaped_by}".encode()).hexdigest()
        if spec.regular:
            try:
                path = _json_entry_path(_cache_folder(), spec, key, kind)
                with contextlib.suppress(_Damaged):
                    found = None if fresh else _checked_json(path, key, kind)
                    if found is not None:
                        return found
            except (OSError, _NotUsed):
                path = None
    scheme, payload, sources = compute()
    if path is not None:
        # TypeError, ValueError: a value JSON cannot hold (the payload is then not kept)
        with contextlib.suppress(OSError, _Damaged, TypeError, ValueError):
            _write_json(path, key, kind, scheme, payload, sources)
    return scheme, payload


def cached_report(spec_path: str | Path, overrides, shaped_by: str,
                  compute: Callable[[], tuple[str, dict, list]]) -> tuple[str, dict]:
    """(the scheme's name, ``fmcc check``'s report) of a spec, from the
    cache when an entry of its key is there and intact, else from
    ``compute`` (the analysis), then kept (:func:`_cached_json`). The key
    is the simulate entry's less the toolchain (:func:`cache_key`: the
    spec's bytes, the overrides, what its references resolve to, fmcc's
    files and the libraries), with the working directory (a URDF's place
    below it is printed relative to it) and ``shaped_by``: the spec's path
    as given, which its located lines print, and the options."""
    return _cached_json("report", spec_path, overrides, f"check\0{os.getcwd()}\0{shaped_by}", compute)


def cached_files(spec_path: str | Path, overrides, compute: Callable[[], tuple[str, dict, list]],
                 fresh: bool = False) -> dict[str, str]:
    """``fmcc compile``'s generated directory (name → text) of a spec, from
    the cache when an entry of its key is there and intact, else from
    ``compute`` (the analysis and the generation), then kept: a second
    compile of an unchanged spec into another directory is a copy. The
    files depend on the spec and what it resolves, not on where it is run
    (compile_files leaves the spec's path out), so the key is the report's
    without the working directory."""
    return _cached_json("files", spec_path, overrides, "compile", compute, fresh)[1]
