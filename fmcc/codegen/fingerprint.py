"""Rebuild avoidance: the fingerprint of what a generated directory was
compiled from, kept in it as ``fmcc.hash``.

The fingerprint is the SHA-256 of the fmcc version, the validated spec (the
pydantic models after ``--set`` overrides, as canonical JSON: comments,
formatting and key order of the YAML do not count) and the templates. A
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
    templates = files("fmcc.templates")
    for template in sorted(t.name for t in templates.iterdir() if t.name.endswith(".jinja")):
        digest.update(template.encode() + b"\n" + templates.joinpath(template).read_bytes())
    return (f"# what this directory was generated from; fmcc compile skips it while this\n"
            f"# matches (--force rebuilds)\nfmcc {__version__}\nsha256 {digest.hexdigest()}\n")


def up_to_date(directory: str | Path, expected: str) -> bool:
    """Whether ``directory`` holds a compile with the fingerprint ``expected``."""
    try:
        return (Path(directory) / HASH_FILE).read_text(encoding="utf-8") == expected
    except (OSError, UnicodeDecodeError):
        return False
