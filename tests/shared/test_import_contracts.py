"""The tree's import rules (DESIGN.md, "Pipeline" and "Schemes"), checked by
import-linter on the contracts of pyproject.toml's ``[tool.importlinter]``:
the command line above the schemes above the shared stages above the
helpers, the two schemes independent, no scheme importing the registry
that names it, each code generator importing neither its reference nor its
analysis nor its pipeline, and no cycle between the modules of any package.
grimp, import-linter's graph, reads every import statement, those inside
functions too.

import-linter's ``acyclic_siblings`` contract sees a cycle between sibling
modules or packages; a module-level cycle through a package's
``__init__`` it does not, so the strongly connected components of grimp's
module graph are checked here as well.

The same check from a shell: ``lint-imports``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import grimp

ROOT = Path(__file__).resolve().parents[2]


def lint_imports(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``lint-imports`` through this interpreter (the venv's import-linter),
    on the package as installed: cwd's pyproject.toml names the contracts."""
    return subprocess.run([sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; "
                           "sys.exit(lint_imports_command())", "--no-cache", *args],
                          cwd=cwd, capture_output=True, text=True, timeout=300)


def test_every_import_contract_is_kept():
    result = lint_imports()
    assert result.returncode == 0, result.stdout + result.stderr
    assert " 0 broken." in result.stdout.split("Contracts:")[-1].split("\n")[0], result.stdout


def cycles(graph: grimp.ImportGraph) -> list[list[str]]:
    """Every strongly connected component of more than one module (Tarjan's
    algorithm, iterative), each sorted, in sorted order."""
    modules = sorted(graph.modules)
    successors = {m: sorted(graph.find_modules_directly_imported_by(m)) for m in modules}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for root in modules:
        if root in index:
            continue
        work = [(root, iter(successors[root]))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(successors[child])))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return sorted(found)


def test_no_import_cycle_between_any_modules_of_fmcc():
    assert cycles(grimp.build_graph("fmcc", cache_dir=None)) == []


def _package(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_checks_see_imports_inside_functions_and_fail(tmp_path, monkeypatch):
    """The checks themselves: on a tiny package with fmcc's contracts' shape,
    a lazy import of a scheme from shared code breaks the layers, a code
    generator's lazy import of its reference breaks its contract, and two
    modules importing each other inside functions are a cycle."""
    _package(tmp_path, {
        "toy/__init__.py": "",
        "toy/cli.py": "",
        "toy/spec.py": "def load():\n    from toy.schemes.alpha import scheme\n",
        "toy/schemes/__init__.py": "",
        "toy/schemes/alpha/__init__.py": "",
        "toy/schemes/alpha/scheme.py": "",
        "toy/schemes/alpha/generate.py": "def generate():\n    from toy.schemes.alpha import reference\n",
        "toy/schemes/alpha/reference.py": "",
        "toy/schemes/alpha/plot.py": "def plot():\n    from toy.schemes.alpha import simulate\n",
        "toy/schemes/alpha/simulate.py": "def run():\n    from toy.schemes.alpha import plot\n",
        "toy/schemes/beta/__init__.py": "from toy.schemes.alpha import scheme\n",
        "pyproject.toml": """
[tool.importlinter]
root_package = "toy"

[[tool.importlinter.contracts]]
name = "layers"
type = "layers"
containers = ["toy"]
layers = ["cli", "schemes", "spec"]

[[tool.importlinter.contracts]]
name = "independent schemes"
type = "independence"
modules = ["toy.schemes.alpha", "toy.schemes.beta"]

[[tool.importlinter.contracts]]
name = "forward codegen"
type = "forbidden"
source_modules = ["toy.schemes.alpha.generate"]
forbidden_modules = ["toy.schemes.alpha.reference"]

[[tool.importlinter.contracts]]
name = "acyclic"
type = "acyclic_siblings"
ancestors = ["toy"]
"""})
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    result = lint_imports(cwd=tmp_path)
    assert result.returncode == 1, result.stdout + result.stderr
    report = result.stdout
    assert "Contracts: 0 kept, 4 broken." in report, report
    assert "toy.spec -> toy.schemes.alpha.scheme" in report
    assert "toy.schemes.beta is not allowed to import toy.schemes.alpha" in report
    assert "toy.schemes.alpha.generate -> toy.schemes.alpha.reference" in report
    assert cycles(grimp.build_graph("toy", cache_dir=None)) == [
        ["toy.schemes.alpha.plot", "toy.schemes.alpha.simulate"]]
