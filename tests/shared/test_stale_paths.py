"""Every path of a file of the tree that the docs, comments and tests name
(Python, C and template files under fmcc/, the pages under docs/) exists: a moved file leaves no pointer
behind (issue 26 found ten)."""

from __future__ import annotations

import re

from conftest import ROOT

_PATH = re.compile(r"(?<![\w/.-])((?:fmcc|docs|tests)/[\w./-]*\w\.(?:py|h|c|jinja|md|mk|ld))(?![\w/])")
_SCANNED = ("README.md", "docs", "fmcc", "tests")


def _texts():
    for top in _SCANNED:
        root = ROOT / top
        for path in [root] if root.is_file() else sorted(root.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts and path.suffix in (
                    ".md", ".py", ".h", ".c", ".jinja", ".mk"):
                yield path, path.read_text(encoding="utf-8", errors="replace")


def test_every_named_path_exists():
    missing = sorted({f"{path.relative_to(ROOT)}: {name}" for path, text in _texts()
                      for name in _PATH.findall(text) if not (ROOT / name).exists()})
    assert not missing, "\n".join(missing)
