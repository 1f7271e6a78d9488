"""Shared fixtures: compiled and built generated directories, one per spec."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from fmcc.codegen.write import write_directory
from fmcc.pipeline import analyse, generate_files
from fmcc.verify.build import build

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").glob("*.yaml"))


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
            analysed = analyse(ROOT / "specs" / f"{name}.yaml")
            directory = tmp_path_factory.mktemp(name) / "generated"
            write_directory(generate_files(analysed), directory)
            build(directory)
            cache[name] = (analysed, directory)
        return cache[name]
    return get
