"""A non-editable install ships the templates and the C runtime as package data."""

from __future__ import annotations

import os
import subprocess
import sys

from conftest import ROOT


def test_non_editable_install_finds_templates(tmp_path):
    target = tmp_path / "site"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--quiet",
         "--target", str(target), str(ROOT)], capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr
    scheme = target / "fmcc" / "schemes" / "function_modes"
    assert (scheme / "templates" / "controller.c.jinja").is_file()
    assert (scheme / "runtime" / "fmcc_lu.h").is_file()
    # run from elsewhere so that the checkout is not importable
    env = dict(os.environ, PYTHONPATH=str(target))
    script = ("import fmcc, sys; from fmcc.cli import main; "
              "assert fmcc.__file__.startswith(sys.argv[1]), fmcc.__file__; "
              "sys.exit(main(['compile', sys.argv[2], '-o', sys.argv[3]]))")
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-c", script, str(target),
                          str(ROOT / "specs" / "two_robot_1d.yaml"), str(out)],
                         capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert run.returncode == 0, run.stderr
    assert (out / "fmcc_two_robot_1d.c").is_file() and (out / "Makefile").is_file()
    assert (out / "fmcc_lu.h").read_text() == (scheme / "runtime" / "fmcc_lu.h").read_text()
