"""Shared fixtures: compiled and built generated directories, one per spec.

SPECS holds every spec in specs/; FUNCTION_SPECS the function-based ones (no
``scheme`` key) and VARM_SPECS the virtual-arm ones (``scheme: virtual_arms``).
:func:`fresh_files` compiles either kind.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from fmcc.build import build
from fmcc.codegen.write import write_directory
from fmcc.scheme import compile_files
from fmcc.spec.load import load
from fmcc.spec.yamlload import read_yaml

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").glob("*.yaml"))
VARM_SPECS = [p for p in SPECS if "scheme" in read_yaml(p).data]
FUNCTION_SPECS = [p for p in SPECS if p not in VARM_SPECS]
#: their names, for parametrised tests
SPEC_NAMES = [p.stem for p in SPECS]
FUNCTION_SPEC_NAMES = [p.stem for p in FUNCTION_SPECS]


def is_varm(path: Path) -> bool:
    return path in VARM_SPECS


def fresh_analysis(path: Path):
    """The analysed spec at ``path``, whatever its scheme (fmcc.schemes)."""
    loaded = load(path)
    return loaded.scheme.analyse(loaded)


def fresh_files(path: Path) -> dict[str, str]:
    """A fresh compile of the spec at ``path``, whatever its scheme."""
    return compile_files(fresh_analysis(path))


def require_tool(name: str) -> None:
    """Skip when ``name`` is not installed, but only outside CI: in CI (env CI
    set, where .ci/run installs it) a missing tool fails the test loudly."""
    if shutil.which(name) is None:
        if os.environ.get("CI"):
            pytest.fail(f"{name} is not installed, and CI must run this test (.ci/run installs it)")
        pytest.skip(f"{name} is not installed (not in CI; .ci/run installs it)")


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true",
                     help="rewrite generated/ from a fresh compile instead of comparing")


@pytest.fixture(scope="session")
def update_golden(request) -> bool:
    return request.config.getoption("--update-golden")


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """spec name → (analysed spec, built generated directory)."""
    cache: dict[str, tuple] = {}

    def get(name: str):
        if name not in cache:
            path = ROOT / "specs" / f"{name}.yaml"
            analysed = fresh_analysis(path)
            directory = tmp_path_factory.mktemp(name) / "generated"
            write_directory(compile_files(analysed), directory)
            build(directory)
            cache[name] = (analysed, directory)
        return cache[name]
    return get
