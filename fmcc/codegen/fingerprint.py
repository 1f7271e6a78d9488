"""The one content digest of fmcc: what a generated directory (``fmcc.hash``)
and a cache entry of ``fmcc simulate`` (:mod:`fmcc.engine`) were made from.

One policy, two keys, one walk of the package (:func:`package_digest`):

* ``fmcc.hash`` (:func:`fingerprint`, DESIGN.md's generated directory): the
  SHA-256 of the fmcc version, the validated spec (the pydantic models
  after ``--set`` overrides, as canonical JSON: comments, formatting and key
  order of the YAML do not count), the bytes of every file the spec names
  (the URDFs of its arms; by content, not by where they are) and every file
  of the package that is not Python: the templates and the runtime files
  that are rendered or copied into the directory (``.jinja``, ``.c``,
  ``.h``, ``.mk``, the linker script). Python is left out on purpose: the
  committed ``generated/`` carries its ``fmcc.hash``, which would otherwise
  change with every edit of fmcc's Python. So a change to fmcc's Python
  code that changes the output without a version bump is not seen here:
  ``fmcc compile --force`` rebuilds regardless. Below the fingerprint,
  ``fmcc.hash`` lists every generated file with the SHA-256 of its bytes,
  so that a deleted or edited file makes the directory out of date, and so
  that the writer knows which files in the directory are fmcc's
  (:mod:`fmcc.codegen.write` keeps the others).
* a cache entry (:func:`entry_key`): the SHA-256 of the spec file's bytes,
  the ``--set`` overrides, where the spec's references lead (the spec's
  resolved folder, the ``package://`` search paths and what they find: the
  caller's ``resolution``), every file of the package, Python included (an
  entry is never looked at by a person, and a stale one would silently give
  old figures), and the toolchain (the compiler as found, its version and
  flags). All of it is known without loading the spec, so that a warm run
  reads neither the YAML's models nor the URDFs: the files the spec
  resolved are recorded in the entry's manifest (absolute resolved path and
  :func:`file_digest`) and checked before the entry is used
  (:mod:`fmcc.engine`).
"""

from __future__ import annotations

import hashlib
import itertools
from importlib.resources import files
from pathlib import Path

from fmcc import __version__
from fmcc.codegen.render import template_root

HASH_FILE = "fmcc.hash"


def file_digest(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, or "missing" when it cannot be read."""
    try:
        return _sha256(Path(path).read_bytes())
    except OSError:
        return "missing"


def fingerprint(spec, sources=()) -> str:
    """The head of ``fmcc.hash`` for the validated spec model ``spec`` and
    the files it names, ``sources`` (:meth:`fmcc.scheme.Scheme.sources`):
    what the directory is compiled from (:func:`hash_file` adds the files)."""
    digest = hashlib.sha256()
    digest.update(f"fmcc {__version__}\n".encode())
    # by each value's own model (the arms list holds arm instances as well as arms)
    digest.update(spec.model_dump_json(serialize_as_any=True).encode())
    # by content alone: where a file is (a package:// URDF under this
    # machine's site-packages, a checkout's folder) must not change the hash
    for source_digest in sorted(file_digest(s) for s in sources):
        digest.update(f"\0source {source_digest}".encode())
    digest.update(package_digest(python=False))
    return (f"# what this directory was generated from, and the files generated; fmcc compile\n"
            f"# skips it while both match (--force rebuilds)\n"
            f"fmcc {__version__}\nsha256 {digest.hexdigest()}\n")


def hash_file(stamp: str, files: dict[str, str]) -> str:
    """The whole ``fmcc.hash``: the :func:`fingerprint` ``stamp`` and a line
    ``file SHA256 NAME`` for each generated file, by name."""
    return stamp + "".join(f"file {_sha256(text.encode('utf-8'))} {name}\n"
                           for name, text in sorted(files.items()) if name != HASH_FILE)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _listing(directory: Path) -> tuple[str, dict[str, str]] | None:
    """(the fingerprint part, name → SHA-256) of ``directory``'s ``fmcc.hash``,
    or None when it has none or it has no file list (an older fmcc's)."""
    try:
        lines = (directory / HASH_FILE).read_text(encoding="utf-8").splitlines(keepends=True)
    except (OSError, UnicodeDecodeError):
        return None
    head = list(itertools.takewhile(lambda line: not line.startswith("file "), lines))
    listed = {}
    for line in lines[len(head):]:
        parts = line.rstrip("\n").split(" ", 2)
        if not line.startswith("file ") or len(parts) != 3:
            return None
        listed[parts[2]] = parts[1]
    return ("".join(head), listed) if listed else None


def listed_files(directory: str | Path) -> set[str] | None:
    """The names ``directory``'s ``fmcc.hash`` lists as generated (None: no list)."""
    listing = _listing(Path(directory))
    return None if listing is None else set(listing[1])


def _package_paths(*, python: bool) -> dict[str, Path]:
    """Name → file of every file a digest covers: the package's, and the
    templates as ``templates/...`` (inside the package in a wheel, beside
    it in a checkout: the same names either way)."""
    root = Path(str(files("fmcc")))
    found = {path.relative_to(root).as_posix(): path for path in root.rglob("*")
             if path.is_file() and "__pycache__" not in path.parts and (python or path.suffix != ".py")}
    templates = template_root()
    if root not in templates.parents:
        found.update({"templates/" + path.relative_to(templates).as_posix(): path
                      for path in templates.rglob("*") if path.is_file()})
    return found


def package_files(*, python: bool) -> list[str]:
    """The package's files a digest covers (module docstring), as paths
    inside the package, sorted; ``python``: with the Python sources
    (``.py``), else without them. Byte code is never among them."""
    return sorted(_package_paths(python=python))


def package_digest(*, python: bool) -> bytes:
    """The SHA-256 of :func:`package_files`: each file's path, a newline and
    its bytes, by path."""
    paths = _package_paths(python=python)
    digest = hashlib.sha256()
    for name in sorted(paths):
        digest.update(name.encode() + b"\n" + paths[name].read_bytes())
    return digest.digest()


def entry_key(spec_bytes: bytes, overrides, toolchain: str, resolution=()) -> str:
    """The key of a cache entry (module docstring): the spec file's bytes,
    its ``--set`` overrides, the package with its Python, ``toolchain``
    (the compiler and its flags) and ``resolution``, (name, value) pairs of
    what decides which files the spec's references name."""
    digest = hashlib.sha256()
    digest.update(spec_bytes)
    for override in overrides:
        digest.update(b"\0set " + override.encode())
    for name, value in resolution:
        digest.update(f"\0resolution {name}\0{value}".encode())
    digest.update(f"\0fmcc {__version__}\n".encode())
    digest.update(package_digest(python=True))
    digest.update(b"\0toolchain " + toolchain.encode())
    return digest.hexdigest()


def up_to_date(directory: str | Path, expected: str) -> bool:
    """Whether ``directory`` holds a compile with the fingerprint ``expected``
    whose every generated file is still there with the bytes written."""
    directory = Path(directory)
    listing = _listing(directory)
    if listing is None or listing[0] != expected:
        return False
    for name, digest in listing[1].items():
        path = directory / name
        try:
            if path.is_symlink() or _sha256(path.read_bytes()) != digest:
                return False
        except OSError:
            return False
    return True
