"""The tree's shape (DESIGN.md, "Pipeline" and "Schemes"), checked on the
source: every import statement of the package, at module level or inside a
function, read with ``ast``.

* no module outside a scheme's folder imports that scheme (shared code and
  the command line reach a scheme only through the registry's table,
  fmcc/schemes/__init__.py, which names modules as strings);
* values only flow forward: a scheme's code generator imports neither its
  reference nor its analysis nor the pipeline that composes them.

The same check from a shell: ``python tests/shared/test_layering.py``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "fmcc"
SCHEMES = sorted(p.name for p in (PACKAGE / "schemes").iterdir()
                 if p.is_dir() and (p / "__init__.py").exists())
#: each scheme's code generator, and what it must not import (relative to the scheme)
CODEGEN = {"function_modes": "generate.py", "virtual_arms": "codegen.py"}
FORBIDDEN_IN_CODEGEN = ("reference", "analysis", "pipeline", "simulate", "scheme")


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> list[str]:
    """Absolute names of every module ``path`` imports."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module_name(path).rsplit(".", 0 if path.name == "__init__.py" else 1)[0]
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            names.append(base)
            # ``from fmcc.schemes import virtual_arms`` imports the scheme too
            names += [f"{base}.{alias.name}" for alias in node.names]
    return names


def violations() -> list[str]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        here = module_name(path)
        for name in imports_of(path):
            for scheme in SCHEMES:
                owner = f"fmcc.schemes.{scheme}"
                if (name == owner or name.startswith(owner + ".")) and not \
                        (here == owner or here.startswith(owner + ".")):
                    found.append(f"{path.relative_to(PACKAGE.parent)} imports {name} "
                                 f"from outside the scheme {scheme}")
    for scheme, codegen in CODEGEN.items():
        path = PACKAGE / "schemes" / scheme / codegen
        for name in imports_of(path):
            for part in FORBIDDEN_IN_CODEGEN:
                stage = f"fmcc.schemes.{scheme}.{part}"
                if name == stage or name.startswith(stage + "."):
                    found.append(f"{path.relative_to(PACKAGE.parent)} (codegen) imports {name}")
    return found


def test_no_module_outside_a_scheme_imports_it_and_codegen_looks_only_forward():
    assert violations() == []


def test_the_check_sees_an_import_inside_a_function(tmp_path, monkeypatch):
    """The checker itself: a lazy import of a scheme from shared code is found."""
    fake = tmp_path / "fmcc"
    (fake / "schemes" / "virtual_arms").mkdir(parents=True)
    (fake / "schemes" / "virtual_arms" / "__init__.py").write_text("")
    (fake / "schemes" / "function_modes").mkdir()
    (fake / "schemes" / "function_modes" / "__init__.py").write_text("")
    (fake / "schemes" / "function_modes" / "generate.py").write_text(
        "def f():\n    from .reference import step\n")
    (fake / "schemes" / "virtual_arms" / "codegen.py").write_text("")
    (fake / "cli.py").write_text("def g():\n    from fmcc.schemes import virtual_arms\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", fake)
    found = violations()
    assert any("cli.py imports fmcc.schemes.virtual_arms" in v for v in found)
    assert any("(codegen) imports fmcc.schemes.function_modes.reference" in v for v in found)


if __name__ == "__main__":
    problems = violations()
    print("\n".join(problems) or "layering: ok")
    sys.exit(1 if problems else 0)
