"""Writing a generated directory all or nothing.

Files go into a temporary directory beside the target, which then replaces
the target by renames; an error before that leaves an earlier output as it
was, and never leaves a partial directory.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path


def write_directory(files: dict[str, str], target: str | Path) -> None:
    target = Path(target)
    parent = target.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=parent))
    try:
        for name, text in files.items():
            if "/" in name or name.startswith("."):
                raise ValueError(f"refusing to write {name!r} outside the output directory")
            (staging / name).write_text(text, encoding="utf-8", newline="\n")
        old = None
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old.", dir=parent))
            os.rename(target, old / "previous")
        os.rename(staging, target)
        if old is not None:
            shutil.rmtree(old)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
