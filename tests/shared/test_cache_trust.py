"""``fmcc simulate``'s cache trusts nothing it did not check (issue 27;
fmcc/engine.py, docs/hardening.md "The simulate cache: what it trusts").

One regression test a fault of the old cache, then a property: an entry
corrupted at random heals. The entry of specs/two_robot_1d.yaml is built
once a session (in-process, into a cache of this file's own) and copied
into each test's cache; a test that makes the cache rebuild it analyses
the spec once for the session (:func:`_analysis_once`: the analysis is not
what is tested, the cache is), so that a rebuild costs the C compile.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import hashlib
import json
import os
import pickle
import shutil
import stat
import subprocess
import sys
import tempfile
import threading
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, example, given, settings, strategies as st

from conftest import ROOT, run_in_process

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
PLANAR = ROOT / "specs" / "planar3_fig3a.yaml"
PANDA = ROOT / "specs" / "panda_pair_carry.yaml"
URDF_CASES = ROOT / "tests" / "robots" / "invalid"


@contextlib.contextmanager
def _environment(**values):
    """os.environ with ``values`` set (None: unset), restored after."""
    previous = {name: os.environ.get(name) for name in values}
    try:
        for name, value in values.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = str(value)
        yield
    finally:
        for name, value in previous.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


#: (spec path, overrides) → its analysis, for the session
_ANALYSED: dict = {}


@contextlib.contextmanager
def _analysis_once():
    """The function-mode scheme's analysis of a spec done once a session."""
    from fmcc.schemes.function_modes.scheme import FunctionModes
    original = FunctionModes.analyse

    def analyse(self, loaded, *args, **kwargs):
        key = (str(loaded.path), tuple(loaded.overrides))
        if key not in _ANALYSED:
            _ANALYSED[key] = original(self, loaded, *args, **kwargs)
        return _ANALYSED[key]
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(FunctionModes, "analyse", analyse)
        yield


def _simulate(cache: Path, *args):
    """``fmcc simulate ARGS --json`` in this process with the cache ``cache``."""
    with _environment(FMCC_CACHE_DIR=cache), _analysis_once():
        return run_in_process("simulate", *args, "--json")


def _entries(cache: Path) -> list[str]:
    return sorted(p.name for p in cache.iterdir() if not p.name.startswith("."))


@dataclasses.dataclass(frozen=True)
class Built:
    cache: Path
    entry: str
    cold: subprocess.CompletedProcess
    warm: subprocess.CompletedProcess


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Built:
    """The session's pristine cache with the entry of two_robot_1d, and the
    cold and the warm run that made and read it."""
    cache = tmp_path_factory.mktemp("trust") / "cache"
    cold = _simulate(cache, TWO_ROBOT)
    warm = _simulate(cache, TWO_ROBOT)
    assert cold.returncode == 0, cold.stderr
    (entry,) = _entries(cache)
    return Built(cache, entry, cold, warm)


def _copy(built: Built, where: Path) -> Path:
    cache = where / "cache"
    shutil.copytree(built.cache, cache, symlinks=True)
    return cache


def _planted_script(path: Path, marker: Path) -> None:
    """An executable at ``path`` that leaves ``marker`` when it runs."""
    path.write_text(f"#!/bin/sh\ntouch '{marker}'\nexit 0\n")
    path.chmod(0o755)


def _assert_like_clean(run, built: Built, marker: Path | None = None) -> None:
    assert "Traceback" not in run.stderr, run.stderr
    assert run.returncode == built.cold.returncode, run.stderr
    assert run.stdout == built.cold.stdout
    assert marker is None or not marker.exists(), "a planted file was run or loaded"


# ------------------------------------------------------- fault 1: the key

def _key(path: Path) -> str:
    from fmcc.engine import cache_key
    return cache_key(path)


def test_the_key_covers_where_the_spec_is_and_what_its_references_resolve_to(tmp_path, monkeypatch):
    """Same bytes, another folder (relative urdf: paths resolve from it) or
    another package:// resolution: another entry. Before, the key was the
    bytes alone, and the second robot got the first one's figures."""
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        shutil.copy(TWO_ROBOT, tmp_path / name / "s.yaml")
    a, b = tmp_path / "a" / "s.yaml", tmp_path / "b" / "s.yaml"
    assert _key(a) == _key(a) and _key(a) != _key(b)
    # a link to the spec from another folder: that folder is where its paths start
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "s.yaml").symlink_to(a)
    assert _key(tmp_path / "c" / "s.yaml") != _key(a)

    panda = tmp_path / "p" / "panda.yaml"
    panda.parent.mkdir()
    shutil.copy(PANDA, panda)
    for name in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH"):
        monkeypatch.delenv(name, raising=False)
    plain = _key(panda)
    monkeypatch.setenv("FMCC_SOMETHING_UNRELATED", "1")
    assert _key(panda) == plain
    first, second = tmp_path / "ros1", tmp_path / "ros2"
    (second / "example-robot-data").mkdir(parents=True)
    first.mkdir()
    monkeypatch.setenv("ROS_PACKAGE_PATH", f"{first}{os.pathsep}{second}")
    found_second = _key(panda)
    assert found_second != plain
    # the same variables, but the package is now found earlier on the path
    (first / "example-robot-data").mkdir()
    assert _key(panda) != found_second
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "ament"))
    assert _key(panda) != plain
    monkeypatch.delenv("AMENT_PREFIX_PATH")
    # example-robot-data found through another folder on sys.path
    data = tmp_path / "site"
    (data / "cmeel.prefix" / "share" / "example-robot-data").mkdir(parents=True)
    monkeypatch.syspath_prepend(str(data))
    assert _key(panda) != plain


def test_the_engine_searches_packages_as_the_urdf_reader_does(tmp_path, monkeypatch):
    """The engine cannot import fmcc.robots (one layer): its copy of the
    search order must stay the reader's."""
    from fmcc.engine import _package_places
    from fmcc.robots.packages import search_path
    for ros, ament in (("", ""), (f"{tmp_path}/a{os.pathsep}{tmp_path}/pkg", f"{tmp_path}/x"),
                       (f"{tmp_path}/pkg", "")):
        monkeypatch.setenv("ROS_PACKAGE_PATH", ros)
        monkeypatch.setenv("AMENT_PREFIX_PATH", ament)
        assert _package_places("pkg") == search_path("pkg")


def test_the_compiler_as_found_is_in_the_key(tmp_path, monkeypatch):
    """Another gcc on PATH (an upgrade, a wrapper) is another toolchain."""
    from fmcc import engine
    engine.toolchain.cache_clear()
    before = engine.cache_key(TWO_ROBOT)
    wrapper = tmp_path / "bin" / "gcc"
    wrapper.parent.mkdir()
    wrapper.write_text(f'#!/bin/sh\nexec {shutil.which("gcc")} "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("PATH", f"{wrapper.parent}{os.pathsep}{os.environ['PATH']}")
    engine.toolchain.cache_clear()
    try:
        assert engine.cache_key(TWO_ROBOT) != before
    finally:
        monkeypatch.undo()
        engine.toolchain.cache_clear()
    assert engine.cache_key(TWO_ROBOT) == before


def _urdf_spec(folder: Path) -> Path:
    """A small URDF spec with a simulation, beside its URDF."""
    folder.mkdir()
    shutil.copy(URDF_CASES / "two_link.urdf", folder / "two_link.urdf")
    text = (URDF_CASES / "valid.yaml").read_text()
    (folder / "s.yaml").write_text(text + "simulation:\n  duration: 0.05\n"
                                   "  initial: {shoulder_A: 0.3, elbow_A: -0.6}\n")
    return folder / "s.yaml"


def test_the_same_spec_beside_another_urdf_gets_its_own_entry_and_figures(tmp_path):
    cache = tmp_path / "cache"
    a, b = _urdf_spec(tmp_path / "a"), _urdf_spec(tmp_path / "b")
    urdf = b.parent / "two_link.urdf"
    urdf.write_text(urdf.read_text().replace('<origin xyz="0.3 0 0"/>', '<origin xyz="0.4 0 0"/>'))
    tables = []
    for spec in (a, b):
        csv = spec.parent / "run.csv"
        with _environment(FMCC_CACHE_DIR=cache):
            run = run_in_process("simulate", spec, "--csv", csv)
        assert run.returncode == 0, run.stderr
        tables.append(csv.read_text())
    assert tables[0] != tables[1], "the second robot was given the first one's run"
    assert len(_entries(cache)) == 2
    manifests = [json.loads((cache / e / "fmcc.manifest.json").read_text()) for e in _entries(cache)]
    recorded = sorted(m["sources"] for m in manifests)
    assert recorded == sorted([[os.path.realpath(s.parent / "two_link.urdf"),
                                hashlib.sha256((s.parent / "two_link.urdf").read_bytes()).hexdigest()]]
                              for s in (a, b))


# ------------------------------------- fault 2: nothing unchecked is run or loaded

def test_a_planted_harness_is_never_run(built, tmp_path):
    cache, marker = _copy(built, tmp_path), tmp_path / "ran"
    harness = cache / built.entry / "harness"
    harness.unlink()
    _planted_script(harness, marker)
    _assert_like_clean(_simulate(cache, TWO_ROBOT), built, marker)
    assert _entries(cache) == [built.entry]


class _Planted:
    """A pickle that, loaded, runs a command."""

    def __init__(self, command: str):
        self.command = command

    def __reduce__(self):
        return os.system, (self.command,)


def test_a_planted_pickle_is_never_loaded(built, tmp_path):
    from fmcc import engine
    cache, marker = _copy(built, tmp_path), tmp_path / "loaded"
    planted = pickle.dumps(_Planted(f"touch '{marker}'"))
    # the old name of the figure plan, and the new one
    for name in {"fmcc.figures", engine.FIGURES}:
        (cache / built.entry / name).write_bytes(planted)
    _assert_like_clean(_simulate(cache, TWO_ROBOT), built, marker)
    assert _entries(cache) == [built.entry]


def _one_warning(run) -> str:
    lines = [line for line in run.stderr.splitlines() if line.startswith("warning:")]
    assert len(lines) == 1 and "not used" in lines[0], run.stderr
    return lines[0]


def test_a_cache_others_may_write_is_not_used(built, tmp_path):
    """Like ssh with a ~/.ssh others may write: nothing in it is run, and
    the run builds for itself, with one warning line."""
    cache, marker = _copy(built, tmp_path), tmp_path / "ran"
    harness = cache / built.entry / "harness"
    harness.unlink()
    _planted_script(harness, marker)
    cache.chmod(0o777)
    run = _simulate(cache, TWO_ROBOT)
    _assert_like_clean(run, built, marker)
    assert str(cache) in _one_warning(run) and "chmod go-w" in run.stderr
    # not healed either: what is in a cache not ours to trust is left alone
    assert harness.read_text().startswith("#!/bin/sh")


def test_an_entry_others_may_write_is_not_used(built, tmp_path):
    cache, marker = _copy(built, tmp_path), tmp_path / "ran"
    entry = cache / built.entry
    (entry / "harness").unlink()
    _planted_script(entry / "harness", marker)
    entry.chmod(0o777)
    run = _simulate(cache, TWO_ROBOT)
    _assert_like_clean(run, built, marker)
    assert str(entry) in _one_warning(run)


@pytest.mark.skipif(os.geteuid() != 0, reason="giving a directory to another user needs root")
def test_a_cache_or_an_entry_of_another_user_is_not_used(built, tmp_path):
    for foreign in ("cache", "entry"):
        cache, marker = _copy(built, tmp_path / foreign), tmp_path / foreign / "ran"
        (cache / built.entry / "harness").unlink()
        _planted_script(cache / built.entry / "harness", marker)
        owned = cache if foreign == "cache" else cache / built.entry
        os.chown(owned, 65534, 65534)
        run = _simulate(cache, TWO_ROBOT)
        _assert_like_clean(run, built, marker)
        assert "uid 65534" in _one_warning(run)


def test_cold_and_warm_runs_give_the_same_figures(built, tmp_path):
    """The figure plan read back from JSON measures what the plan built
    did, for both schemes."""
    assert built.warm.returncode == built.cold.returncode == 0
    assert built.warm.stdout == built.cold.stdout and json.loads(built.cold.stdout)["samples"] == 35000
    cold, warm = (_simulate(tmp_path / "cache", PLANAR) for _ in range(2))
    assert cold.returncode == 0, cold.stderr
    assert warm.stdout == cold.stdout and "final_q" in json.loads(cold.stdout)


def test_both_schemes_figure_plans_round_trip_through_json():
    from fmcc.engine import FigurePlan
    from fmcc.plan_json import Codec
    from fmcc.schemes import load
    from fmcc.schemes.function_modes.engines import c as modes
    from fmcc.schemes.virtual_arms.engines import c as varm
    with _analysis_once():
        loaded = load(str(TWO_ROBOT))
        modes_plan = modes.figure_plan(loaded.scheme.analyse(loaded).ir)
    loaded = load(PLANAR)
    varm_plan = varm.figure_plan(loaded.scheme.analyse(loaded))
    for plan, module in ((modes_plan, modes), (varm_plan, varm)):
        codec = Codec((FigurePlan, *module.FIGURE_TYPES))
        text = codec.dumps(plan)
        assert codec.loads(text) == plan and codec.dumps(codec.loads(text)) == text
        assert b"pickle" not in text and b"$type" in text


class _Colour(enum.Enum):
    RED = 1


@dataclasses.dataclass(frozen=True)
class _Leaf:
    number: float
    anything: object


def test_the_codec_keeps_every_kind_of_value_it_writes():
    from fmcc.plan_json import Codec
    codec = Codec((_Leaf, _Colour))
    value = _Leaf(float("nan"), (Fraction(-3, 7), [1, "a", None, True], {2: (float("-inf"),)}, _Colour.RED,
                                 np.arange(6, dtype=np.int32).reshape(2, 3), np.float64(0.1), np.bool_(True),
                                 np.array([np.nan, 1e-300])))
    back = codec.loads(codec.dumps(value))
    assert codec.dumps(back) == codec.dumps(value)
    number, (fraction, items, mapping, colour, ints, scalar, flag, floats) = back.number, back.anything
    assert np.isnan(number) and fraction == Fraction(-3, 7) and items == [1, "a", None, True]
    assert mapping == {2: (float("-inf"),)} and colour is _Colour.RED
    assert ints.dtype == np.int32 and ints.shape == (2, 3) and type(scalar) is np.float64 and flag.dtype == bool
    assert np.isnan(floats[0]) and floats[1] == 1e-300
    with pytest.raises(TypeError):
        codec.dumps(_Leaf(1.0, object()))


@pytest.mark.parametrize("data", [
    b'{"$type": "system", "fields": {"command": "touch x"}}',
    b'{"$type": "fmcc_planted_module.Thing", "fields": {}}',
    b'{"$type": "FigurePlan", "fields": {}}',            # a real class, not on this codec's list
    b'{"$type": "_Leaf", "fields": {"number": 1.0}}',    # a field missing
    b'{"$type": "_Leaf", "fields": {"number": 1.0, "anything": 2, "more": 3}}',
    b'{"$enum": ["_Colour", "__class__"]}',
    b'{"$array": ["|O", [1], [1]]}', b'{"$array": ["<f8", [2], [1.0]]}', b'{"$scalar": ["V8", 0]}',
    b'{"$fraction": [1, 0]}', b'{"$float": "1e5"}', b'{"$call": ["os.system", "touch x"]}',
    b'{"a": 1}', b'NaN', b'[1, 2', b"\xff\xfe", b"[" * 100000 + b"]" * 100000,
])
def test_the_codec_refuses_what_it_did_not_write_and_imports_nothing(data):
    from fmcc.plan_json import Codec, PlanDecodeError
    before = set(sys.modules)
    with pytest.raises(PlanDecodeError):
        Codec((_Leaf, _Colour)).loads(data)
    assert set(sys.modules) == before


# ------------------------------------------------------ fault 3: one build

def test_two_runs_of_one_spec_build_it_once(tmp_path):
    """The second run waits on the first one's lock, then takes its entry
    (before, both built it and the second dropped its copy)."""
    log, wrapper = tmp_path / "builds", tmp_path / "bin" / "gcc"
    wrapper.parent.mkdir()
    # counts the harness links: make's one command of `make harness`
    wrapper.write_text(f'#!/bin/sh\ncase " $* " in *" -o harness "*) echo build >> "{log}";; esac\n'
                       f'exec {shutil.which("gcc")} "$@"\n')
    wrapper.chmod(0o755)
    env = {**os.environ, "FMCC_CACHE_DIR": str(tmp_path / "cache"),
           "PATH": f"{wrapper.parent}{os.pathsep}{os.environ['PATH']}"}
    runs = [subprocess.Popen([sys.executable, "-m", "fmcc", "simulate", str(TWO_ROBOT), "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
            for _ in range(2)]
    outputs = [run.communicate(timeout=600) for run in runs]
    assert [run.returncode for run in runs] == [0, 0], [err for _, err in outputs]
    assert not any("Traceback" in err for _, err in outputs)
    assert outputs[0][0] == outputs[1][0]
    assert log.read_text().count("build") == 1, "the spec was built twice"
    assert len(_entries(tmp_path / "cache")) == 1
    assert not list((tmp_path / "cache").glob(".staging-*"))


# ------------------------------------------- fault 4: a FIFO spec, read once

def _fifo_written_once(path: Path, data: bytes) -> threading.Thread:
    """A FIFO at ``path`` and a thread that writes ``data`` into it once."""
    os.mkfifo(path)

    def write():
        with open(path, "wb") as fifo:
            fifo.write(data)
    writer = threading.Thread(target=write, daemon=True)
    writer.start()
    return writer


def _release(path: Path, writer: threading.Thread) -> None:
    """Let a writer that nobody read from end (opening the FIFO to read)."""
    if writer.is_alive():
        with contextlib.suppress(OSError):
            os.close(os.open(path, os.O_RDONLY | os.O_NONBLOCK))
        writer.join(5)


def test_spec_bytes_reads_a_fifo_once_for_every_stage(tmp_path):
    from fmcc.spec.yamlload import forget_spec_bytes, read_yaml, spec_bytes
    fifo = tmp_path / "spec.yaml"
    writer = _fifo_written_once(fifo, TWO_ROBOT.read_bytes())
    found = []
    reader = threading.Thread(target=lambda: found.extend(
        [spec_bytes(fifo), spec_bytes(str(fifo)), read_yaml(fifo)]), daemon=True)
    reader.start()
    reader.join(60)
    _release(fifo, writer)
    forget_spec_bytes()
    assert not reader.is_alive(), "reading the FIFO a second time hung"
    first, again, document = found
    assert first.data == again.data == TWO_ROBOT.read_bytes() and not first.regular
    assert document.data["name"] == "two_robot_1d"


def test_spec_bytes_keeps_the_loader_s_limits(tmp_path):
    from fmcc.errors import SpecError
    from fmcc.spec.yamlload import forget_spec_bytes, spec_bytes
    try:
        for path, words in ((tmp_path, "Is a directory"), (Path("/dev/zero"), "larger than"),
                            (tmp_path / "missing.yaml", "No such file")):
            for _ in range(2):   # a failure is memoised as well, and said alike
                with pytest.raises(SpecError, match=words):
                    spec_bytes(path)
        assert spec_bytes(TWO_ROBOT).regular
    finally:
        forget_spec_bytes()


def test_a_fifo_spec_simulates_without_hanging(built, tmp_path):
    """``fmcc simulate FIFO`` hung: the engine opened the FIFO for its key,
    the loader opened it again and waited for a writer that was gone. It
    is built for this run only (a pipe has no place its name stands for)."""
    fifo, cache = tmp_path / "spec.yaml", tmp_path / "cache"
    writer = _fifo_written_once(fifo, TWO_ROBOT.read_bytes())
    try:
        run = subprocess.run([sys.executable, "-m", "fmcc", "simulate", str(fifo), "--json"], capture_output=True,
                             text=True, env={**os.environ, "FMCC_CACHE_DIR": str(cache)}, timeout=300)
    finally:
        _release(fifo, writer)
    assert run.returncode == 0 and "Traceback" not in run.stderr, run.stderr
    assert json.loads(run.stdout) == json.loads(built.cold.stdout)
    assert not cache.exists() or not _entries(cache)


@pytest.mark.slow   # two cold builds and a Dask cluster
def test_process_substitution_specs_simulate_and_verify(built, tmp_path):
    env = {**os.environ, "FMCC_CACHE_DIR": str(tmp_path / "cache")}
    fmcc = f"{sys.executable} -m fmcc"
    simulate = subprocess.run(["bash", "-c", f"{fmcc} simulate <(cat '{TWO_ROBOT}') --json"], capture_output=True,
                              text=True, env=env, timeout=600)
    assert simulate.returncode == 0, simulate.stderr
    assert json.loads(simulate.stdout) == json.loads(built.cold.stdout)
    verify = subprocess.run(["bash", "-c", f"{fmcc} verify <(cat '{TWO_ROBOT}') --samples 2 --workers 1 "
                             f"--results '{tmp_path}/r.jsonl' --json"], capture_output=True, text=True, env=env,
                            timeout=900)
    assert verify.returncode in (0, 1) and "Traceback" not in verify.stderr, verify.stderr
    assert json.loads(verify.stdout)["samples"] == 2


@pytest.mark.slow   # three cold builds of a URDF spec
def test_an_edited_urdf_heals_its_entry(tmp_path):
    cache, spec = tmp_path / "cache", _urdf_spec(tmp_path / "a")
    urdf, csv = spec.parent / "two_link.urdf", spec.parent / "run.csv"
    tables = []
    for edit in ("", "0.4", "0.3"):
        if edit:
            text = urdf.read_text()
            urdf.write_text(text.replace('<origin xyz="0.3 0 0"/>', f'<origin xyz="{edit} 0 0"/>')
                            .replace('<origin xyz="0.4 0 0"/>', f'<origin xyz="{edit} 0 0"/>'))
        with _environment(FMCC_CACHE_DIR=cache):
            run = run_in_process("simulate", spec, "--csv", csv)
        assert run.returncode == 0, run.stderr
        tables.append(csv.read_text())
        assert len(_entries(cache)) == 1
    assert tables[0] != tables[1] and tables[0] == tables[2]


# ------------------------------------------------- the property: it heals

#: a file of the entry (its harness, figure plan and manifest, a source a
#: MuJoCo build compiles), and what is done to it
FILES = ("harness", "fmcc.figures.json", "fmcc.manifest.json", "harness.c", "Makefile",
         "fmcc_two_robot_1d.h")
DAMAGE = ("delete", "truncate", "empty", "zero", "flip", "link", "directory", "script", "chmod-x",
          "group-writable", "manifest-key", "manifest-version", "manifest-garbage", "manifest-digest",
          "manifest-list", "entry-link", "entry-file")


def _damage(entry: Path, name: str, how: str, where: float, marker: Path, aside: Path) -> None:
    """Do ``how`` to the file ``name`` of ``entry`` (``where`` in [0, 1):
    which byte, or how much is kept)."""
    if how.startswith("entry-"):
        moved = aside / "entry"
        if not moved.exists():
            os.rename(entry, moved)
            if how == "entry-link":
                entry.symlink_to(moved)
            else:
                entry.write_text("not an entry\n")
        return
    if how.startswith("manifest-"):
        name = "fmcc.manifest.json"
    path = entry / name
    if not path.is_file() or path.is_symlink():
        return
    data = path.read_bytes()
    if how.startswith("manifest-"):
        try:
            manifest = json.loads(data)
        except ValueError:
            manifest = {}
        manifest = manifest if isinstance(manifest, dict) else {"damaged": manifest}
        if how == "manifest-garbage":
            path.write_bytes(data[:int(where * len(data))] + b"\x00}{")
            return
        if how == "manifest-key":
            manifest["key"] = "0" * 64
        elif how == "manifest-version":
            manifest["fmcc"] = "0.0.0"
        elif how == "manifest-digest" and manifest.get("files"):
            names = sorted(manifest["files"])
            manifest["files"][names[int(where * len(names))]] = "f" * 64
        elif how == "manifest-list":
            manifest = [manifest]
        path.write_text(json.dumps(manifest))
    elif how == "delete":
        path.unlink()
    elif how == "truncate":
        path.write_bytes(data[:int(where * len(data))])
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "zero":
        path.write_bytes(bytes(len(data)))
    elif how == "flip" and data:
        at = int(where * len(data))
        path.write_bytes(data[:at] + bytes([data[at] ^ 0x20]) + data[at + 1:])
    elif how == "link":
        copy = aside / name
        shutil.copy2(path, copy)
        path.unlink()
        path.symlink_to(copy)
    elif how == "directory":
        path.unlink()
        path.mkdir()
        (path / "inside").write_text("x")
    elif how == "script":
        path.unlink()
        _planted_script(path, marker)
    elif how == "chmod-x":
        path.chmod(stat.S_IMODE(path.stat().st_mode) & ~0o111)
    elif how == "group-writable":
        path.chmod(stat.S_IMODE(path.stat().st_mode) | 0o022)


def _heals(built: Built, damages) -> None:
    """Whatever is done to an entry, the next run gives the clean run's
    figures and exit code, without a traceback or a warning, runs nothing
    planted, and leaves one whole entry (a warm run of the next one)."""
    from fmcc.engine import cached_entry
    with tempfile.TemporaryDirectory(prefix="fmcc-trust-") as scratch:
        scratch = Path(scratch)
        cache, marker, aside = _copy(built, scratch), scratch / "ran", scratch / "aside"
        aside.mkdir()
        for name, how, where in damages:
            _damage(cache / built.entry, name, how, where, marker, aside)
        run = _simulate(cache, TWO_ROBOT)
        _assert_like_clean(run, built, marker)
        assert "warning" not in run.stderr, "healed in the cache, not built aside"
        assert _entries(cache) == [built.entry] and (cache / built.entry).is_dir()
        assert not list(cache.glob(".staging-*"))
        with _environment(FMCC_CACHE_DIR=cache):
            assert cached_entry(TWO_ROBOT) is not None


DAMAGES = st.lists(st.tuples(st.sampled_from(FILES), st.sampled_from(DAMAGE), st.floats(0, 0.999)),
                   min_size=1, max_size=2)
#: each example rebuilds the harness (a second or two): few examples, and
#: no shrinking, which would rebuild it hundreds of times for one failure
REBUILDS = dict(deadline=None, derandomize=True, phases=(Phase.explicit, Phase.generate),
                suppress_health_check=[HealthCheck.too_slow])


@settings(max_examples=8, **REBUILDS)
@given(DAMAGES)
# the damages a reader of the code would try first, always
@example([("harness", "script", 0.0)])
@example([("harness", "directory", 0.0), ("fmcc.figures.json", "link", 0.0)])
@example([("fmcc.manifest.json", "manifest-garbage", 0.5)])
@example([("harness", "entry-link", 0.0)])
def test_a_randomly_damaged_entry_heals(built, damages):
    _heals(built, damages)


@pytest.mark.slow
@settings(max_examples=120, **REBUILDS)
@given(DAMAGES)
def test_many_randomly_damaged_entries_heal(built, damages):
    _heals(built, damages)


def test_the_figure_view_keeps_what_the_figures_read(analysed_spec):
    """figure_view cuts each kinematics row to the names it moves with and
    drops the links: the contacts a force check relies on, and so the
    figures, are the full IR's (the Panda pair: URDF rows, pads on a box)."""
    from fmcc.schemes.function_modes.contacts import relied_contacts
    from fmcc.schemes.function_modes.engines.c import figure_view
    from fmcc.spec.expr import names_in
    ir = analysed_spec("panda_pair_carry").ir
    view = figure_view(ir)
    assert view.links == () and ir.links and view.vTr is None
    assert [names_in(n) for n in view.fk] == [names_in(n) for n in ir.fk]
    assert all(relied_contacts(view, f) == relied_contacts(ir, f) for f in range(len(ir.functions)))
    assert any(relied_contacts(ir, f) for f in range(len(ir.functions)))
