"""``fmcc check`` answers an unchanged spec from the cache (issue 30;
fmcc/engine.py, "check's reports"): the same bytes, exit code and stderr as
the analysis, without analysing; anything that could make the report
another (the spec, a URDF it names, the path it is given by, the options)
gives another answer, and an entry that is not intact is not trusted."""

from __future__ import annotations

import json
import os
import shutil
import stat
from pathlib import Path

import pytest

from conftest import ROOT, run_in_process

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
URDF_CASES = ROOT / "tests" / "robots" / "invalid"


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv("FMCC_CACHE_DIR", str(folder))
    return folder


@pytest.fixture
def analyses(monkeypatch) -> list:
    """The analyses check runs, counted (the scheme's own analyse, wrapped)."""
    from fmcc.schemes import scheme_named
    scheme = scheme_named("function_modes")
    calls, analyse = [], type(scheme).analyse

    def counted(self, *args, **kwargs):
        calls.append(args[0].path)
        return analyse(self, *args, **kwargs)
    monkeypatch.setattr(type(scheme), "analyse", counted)
    return calls


def _entries(cache: Path) -> list[Path]:
    return sorted(cache.glob("check-*.json"))


def _same(a, b) -> None:
    assert (a.returncode, a.stdout, a.stderr) == (b.returncode, b.stdout, b.stderr)


@pytest.mark.parametrize("extra", [[], ["--json"],
                                   # refused (exit 1, located lines on stderr)
                                   ["--set", "functions[0].gains.K_f=40"]])
def test_a_second_check_is_the_first_without_the_analysis(cache, analyses, extra):
    cold = run_in_process("check", TWO_ROBOT, *extra)
    warm = run_in_process("check", TWO_ROBOT, *extra)
    assert len(analyses) == 1
    _same(cold, warm)
    assert cold.returncode == (1 if "--set" in extra else 0), cold.stderr
    assert len(_entries(cache)) == 1


def test_the_options_and_the_path_given_are_in_the_key(cache, analyses, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    by_path = run_in_process("check", "specs/two_robot_1d.yaml", "--set", "functions[0].gains.K_f=40")
    other_path = run_in_process("check", "specs/../specs/two_robot_1d.yaml", "--set",
                                "functions[0].gains.K_f=40")
    assert len(analyses) == 2
    # each located line names the spec as the user gave it
    assert "\nspecs/two_robot_1d.yaml:10:" in by_path.stderr, by_path.stderr
    assert "\nspecs/../specs/two_robot_1d.yaml:10:" in other_path.stderr, other_path.stderr
    run_in_process("check", "specs/two_robot_1d.yaml", "--depth", "1")
    run_in_process("check", "specs/two_robot_1d.yaml")
    assert len(analyses) == 4 and len(_entries(cache)) == 4


def test_an_edited_spec_or_urdf_is_analysed_again(cache, analyses, tmp_path):
    folder = tmp_path / "a"
    folder.mkdir()
    shutil.copy(URDF_CASES / "two_link.urdf", folder / "two_link.urdf")
    spec = folder / "s.yaml"
    spec.write_text((URDF_CASES / "valid.yaml").read_text())
    first = run_in_process("check", spec, "--json")
    urdf = folder / "two_link.urdf"
    urdf.write_text(urdf.read_text().replace('<origin xyz="0.3 0 0"/>', '<origin xyz="0.4 0 0"/>'))
    edited = run_in_process("check", spec, "--json")
    assert len(analyses) == 2 and first.returncode == edited.returncode == 0
    assert json.loads(first.stdout) != json.loads(edited.stdout)
    spec.write_text(spec.read_text() + "\n# a comment changes the bytes\n")
    run_in_process("check", spec, "--json")
    assert len(analyses) == 3


@pytest.mark.parametrize("damage", ["garbage", "truncated", "other-key", "other-version",
                                    "group-writable", "directory", "link"])
def test_an_entry_that_is_not_intact_is_not_trusted(cache, analyses, tmp_path, damage):
    cold = run_in_process("check", TWO_ROBOT)
    (entry,) = _entries(cache)
    text = entry.read_text()
    if damage == "garbage":
        entry.write_bytes(b"\x00not json")
    elif damage == "truncated":
        entry.write_text(text[:len(text) // 2])
    elif damage in ("other-key", "other-version"):
        data = json.loads(text)
        data["key" if damage == "other-key" else "fmcc"] = "0" * 64
        entry.write_text(json.dumps(data))
    elif damage == "group-writable":
        # a planted report another user could have written
        data = json.loads(text)
        data["report"]["roles"] = []
        entry.write_text(json.dumps(data))
        os.chmod(entry, 0o664)
    elif damage == "directory":
        entry.unlink()
        entry.mkdir()
    else:
        forged = tmp_path / "forged.json"
        forged.write_text(text)
        entry.unlink()
        entry.symlink_to(forged)
    warm = run_in_process("check", TWO_ROBOT)
    assert len(analyses) == 2, damage
    _same(cold, warm)
    if damage != "directory":
        # healed: the next check is answered from the entry rewritten
        assert stat.S_ISREG(os.lstat(entry).st_mode) and not os.lstat(entry).st_mode & 0o022
        run_in_process("check", TWO_ROBOT)
        assert len(analyses) == 2


def test_a_spec_that_does_not_load_leaves_no_entry(cache, analyses, tmp_path):
    for _ in range(2):
        done = run_in_process("check", TWO_ROBOT, "--set", "sample_time=-1")
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert _entries(cache) == []


def test_a_cache_others_may_write_is_not_used_and_check_still_answers(cache, analyses):
    cache.mkdir(mode=0o777)
    os.chmod(cache, 0o777)
    first, second = run_in_process("check", TWO_ROBOT), run_in_process("check", TWO_ROBOT)
    _same(first, second)
    assert first.returncode == 0 and first.stderr == ""
    assert len(analyses) == 2 and _entries(cache) == []


def _urdf_spec(folder: Path) -> Path:
    folder.mkdir(parents=True)
    shutil.copy(URDF_CASES / "two_link.urdf", folder / "two_link.urdf")
    spec = folder / "s.yaml"
    spec.write_text((URDF_CASES / "valid.yaml").read_text())
    return spec


def test_the_working_directory_is_in_the_key(cache, analyses, tmp_path, monkeypatch):
    """A URDF below the working directory is printed relative to it (the
    JSON's sources): the review's case, the same spec checked from two
    places."""
    spec = _urdf_spec(tmp_path / "a")
    outputs = []
    for where in (spec.parent, tmp_path):
        monkeypatch.chdir(where)
        outputs.append(run_in_process("check", spec, "--json").stdout)
    assert len(analyses) == 2
    assert outputs[0] != outputs[1]
    assert "a/two_link.urdf" in outputs[1] and "a/two_link.urdf" not in outputs[0]


def test_a_urdf_edited_during_the_analysis_leaves_no_entry(cache, monkeypatch, tmp_path):
    from fmcc.schemes import scheme_named
    spec = _urdf_spec(tmp_path / "a")
    urdf = spec.parent / "two_link.urdf"
    scheme = scheme_named("function_modes")
    analyse = type(scheme).analyse

    def edited_meanwhile(self, loaded, *args, **kwargs):
        result = analyse(self, loaded, *args, **kwargs)
        urdf.write_text(urdf.read_text().replace('<origin xyz="0.3 0 0"/>', '<origin xyz="0.4 0 0"/>'))
        return result
    monkeypatch.setattr(type(scheme), "analyse", edited_meanwhile)
    assert run_in_process("check", spec).returncode == 0
    assert _entries(cache) == []


def test_a_urdf_link_repointed_is_a_changed_source(cache, analyses, tmp_path):
    spec = _urdf_spec(tmp_path / "a")
    urdf = spec.parent / "two_link.urdf"
    first, second = spec.parent / "v1.urdf", spec.parent / "v2.urdf"
    urdf.rename(first)
    second.write_text(first.read_text().replace('<origin xyz="0.3 0 0"/>', '<origin xyz="0.4 0 0"/>'))
    urdf.symlink_to(first.name)
    before = run_in_process("check", spec, "--json")
    urdf.unlink()
    urdf.symlink_to(second.name)
    after = run_in_process("check", spec, "--json")
    assert len(analyses) == 2
    assert json.loads(before.stdout) != json.loads(after.stdout)
