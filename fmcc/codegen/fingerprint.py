"""Rebuild avoidance: the fingerprint of what a generated directory was
compiled from, kept in it as ``fmcc.hash``.

The fingerprint is the SHA-256 of the fmcc version, the validated spec (the
pydantic models after ``--set`` overrides, as canonical JSON: comments,
formatting and key order of the YAML do not count) and every template and
runtime C file of the package. A
change to fmcc's Python code that changes the output without a version bump
is not seen: ``fmcc compile --force`` rebuilds regardless.
"""

from __future__ import annotations

import hashlib
from importlib.resources import files
from pathlib import Path

from fmcc import __version__

HASH_FILE = "fmcc.hash"


def fingerprint(spec) -> str:
    """The text of ``fmcc.hash`` for the validated spec model ``spec``."""
    digest = hashlib.sha256()
    digest.update(f"fmcc {__version__}\n".encode())
    # by each value's own model (the arms list holds arm instances as well as arms)
    digest.update(spec.model_dump_json(serialize_as_any=True).encode())
    for name, data in _sources(files("fmcc")):
        digest.update(name.encode() + b"\n" + data)
    return (f"# what this directory was generated from; fmcc compile skips it while this\n"
            f"# matches (--force rebuilds)\nfmcc {__version__}\nsha256 {digest.hexdigest()}\n")


def _sources(folder, prefix: str = "") -> list[tuple[str, bytes]]:
    """(path, bytes) of every template and C file under ``folder``, sorted."""
    found = []
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.is_dir() and entry.name != "__pycache__":
            found.extend(_sources(entry, f"{prefix}{entry.name}/"))
        elif entry.name.endswith(_SOURCE_SUFFIXES):
            found.append((prefix + entry.name, entry.read_bytes()))
    return found


_SOURCE_SUFFIXES = (".jinja", ".c", ".h")


def up_to_date(directory: str | Path, expected: str) -> bool:
    """Whether ``directory`` holds a compile with the fingerprint ``expected``."""
    try:
        return (Path(directory) / HASH_FILE).read_text(encoding="utf-8") == expected
    except (OSError, UnicodeDecodeError):
        return False
