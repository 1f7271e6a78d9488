"""pyproject.toml lists every package of the wheel (it cannot discover them:
the top-level templates/ becomes the package fmcc.templates through
package-dir), so the list must hold every package of the tree and every
template folder, and nothing else. The wheel itself is built and run in
test_package.py (slow tier)."""

from __future__ import annotations

import tomllib

import setuptools

from conftest import ROOT


def test_pyproject_lists_every_package_and_template_folder():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    listed = set(config["packages"])
    tree = set(setuptools.find_packages(str(ROOT), include=["fmcc*"]))
    templates = {"fmcc.templates"} | {f"fmcc.templates.{d.name}" for d in (ROOT / "templates").iterdir()
                                      if d.is_dir()}
    assert listed == tree | templates
    assert config["package-dir"] == {"fmcc.templates": "templates"}
    # every template folder ships its templates
    assert {f"fmcc.templates.{d.name}" for d in (ROOT / "templates").iterdir() if d.is_dir()} \
        <= set(config["package-data"])
