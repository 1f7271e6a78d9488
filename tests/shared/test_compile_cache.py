"""``fmcc compile`` of an unchanged spec into another directory copies its
files from the cache (issue 30; fmcc/engine.py, "compile's files"): the
same bytes as the analysis writes, without analysing; another spec or a
damaged entry is analysed again, and ``--force`` always is."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from conftest import ROOT, run_in_process
# the cache folder and the counted analyses, as check's cache tests have them
from shared.test_check_cache import analyses, cache  # noqa: F401

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _entries(cache: Path) -> list[Path]:
    return sorted(cache.glob("compile-*.json"))


def test_a_second_compile_elsewhere_is_the_first_without_the_analysis(cache, analyses, tmp_path):
    first = run_in_process("compile", TWO_ROBOT, "-o", tmp_path / "one")
    second = run_in_process("compile", TWO_ROBOT, "-o", tmp_path / "two")
    assert first.returncode == second.returncode == 0, first.stderr + second.stderr
    assert len(analyses) == 1 and len(_entries(cache)) == 1
    assert _files(tmp_path / "one") == _files(tmp_path / "two") == _files(ROOT / "generated" / "two_robot_1d")
    run_in_process("compile", TWO_ROBOT, "-o", tmp_path / "three", "--force")
    assert len(analyses) == 2


def test_another_spec_is_analysed_again_and_a_refused_one_leaves_no_entry(cache, analyses, tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text(TWO_ROBOT.read_text())
    run_in_process("compile", spec, "-o", tmp_path / "one")
    spec.write_text(TWO_ROBOT.read_text() + "\n# a comment changes the bytes\n")
    run_in_process("compile", spec, "-o", tmp_path / "two")
    assert len(analyses) == 2 and len(_entries(cache)) == 2
    # the same bytes under another override: refused (exit 1), nothing kept
    for _ in range(2):
        refused = run_in_process("compile", spec, "-o", tmp_path / "three", "--set", "functions[0].gains.K_f=40")
        assert refused.returncode == 1 and not (tmp_path / "three").exists(), refused.stderr
    assert len(analyses) == 4 and len(_entries(cache)) == 2


@pytest.mark.parametrize("damage", ["garbage", "other-key", "group-writable", "a path for a name"])
def test_an_entry_that_is_not_intact_is_not_trusted(cache, analyses, tmp_path, damage):
    run_in_process("compile", TWO_ROBOT, "-o", tmp_path / "cold")
    (entry,) = _entries(cache)
    data = json.loads(entry.read_text())
    if damage == "garbage":
        entry.write_bytes(b"\x00not json")
    elif damage == "other-key":
        data["key"] = "0" * 64
        entry.write_text(json.dumps(data))
    elif damage == "group-writable":
        # a planted file another user could have written
        data["files"]["harness.c"] = "int main(void) { return 0; }\n"
        entry.write_text(json.dumps(data))
        os.chmod(entry, 0o664)
    else:
        data["files"]["../escaped.c"] = "int x;\n"
        entry.write_text(json.dumps(data))
    warm = run_in_process("compile", TWO_ROBOT, "-o", tmp_path / "warm")
    assert warm.returncode == 0, warm.stderr
    assert len(analyses) == 2, damage
    assert _files(tmp_path / "warm") == _files(tmp_path / "cold")
    assert not (tmp_path / "escaped.c").exists()
