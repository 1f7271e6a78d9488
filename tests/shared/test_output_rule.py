"""The one output rule (issue 27; fmcc/outputs.py, docs/hardening.md "One
output rule"): every file a run writes is refused, before the run starts and
with one located line and exit 2, when it is the spec, a link, a directory,
FIFO or device, in a missing folder, a file fmcc did not write, or another
output of the same run; what is written goes in by an exclusive scratch file
of a random name and a rename.

The CLI cases are refused before anything runs, so they take no simulation
time; a property test draws random targets against the rule itself and the
atomic writer.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from fmcc.campaign import ResultsFile
from fmcc.cli import main
from fmcc.errors import OutputError
from fmcc.outputs import FRAMES_MARKER, check_outputs, check_target, frames_folder, writing

from conftest import ROOT

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
#: a suffix of each kind of output
SUFFIX = {"csv": "csv", "html": "html", "results": "jsonl", "plot": "png"}
#: the first bytes of a file fmcc wrote, by kind
OWN = {"csv": b"t,role\n0,1\n", "html": b"<!DOCTYPE html>\n<html><head><title>fmcc report: x</title>",
       "results": b'{"fmcc_verify": 1}\n', "plot": b"\x89PNG\r\n\x1a\n"}


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def refused(code: int, err: str, command: str, option: str) -> None:
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith(f"fmcc {command}: error: {option} "), err
    assert "Traceback" not in err


def listing(folder: Path) -> dict[str, object]:
    """Every entry of ``folder``: its bytes, a link's target, or its kind."""
    found = {}
    for entry in sorted(folder.iterdir()):
        mode = entry.lstat().st_mode
        found[entry.name] = (("link", os.readlink(entry)) if stat.S_ISLNK(mode) else
                             entry.read_bytes() if stat.S_ISREG(mode) else stat.S_IFMT(mode))
    return found


@pytest.fixture
def spec(tmp_path) -> Path:
    copy = tmp_path / "x.yaml"
    shutil.copy(TWO_ROBOT, copy)
    return copy


# ---------------------------------------------------------------- the cases

@pytest.mark.parametrize("option", ["--csv", "--plot"])
def test_simulate_never_writes_over_its_spec(spec, tmp_path, option):
    (tmp_path / "link.yaml").symlink_to("x.yaml")
    os.link(spec, tmp_path / "hard.yaml")
    for target in (spec, tmp_path / "link.yaml", tmp_path / "hard.yaml"):
        code, out, err = run(["simulate", str(spec), "--engine", "reference", option, str(target)])
        refused(code, err, "simulate", option)
        assert "is the spec this run reads" in err and out == ""
    assert spec.read_bytes() == TWO_ROBOT.read_bytes()


def test_simulate_refuses_a_directory_a_missing_folder_a_device_and_a_link(spec, tmp_path):
    (tmp_path / "dir").mkdir()
    victim = tmp_path / "victim.csv"
    victim.write_text("t,role\n")   # even fmcc's own CSV, through a link
    (tmp_path / "link.csv").symlink_to(victim)
    before = listing(tmp_path)
    for target, says in ((tmp_path / "dir", "a directory"),
                         (tmp_path / "missing" / "a.csv", "does not exist"),
                         ("/dev/full", "a device"), (tmp_path / "link.csv", "a symbolic link")):
        code, _, err = run(["simulate", str(spec), "--engine", "reference", "--csv", str(target)])
        refused(code, err, "simulate", "--csv")
        assert says in err
    assert listing(tmp_path) == before


def test_simulate_refuses_a_fifo_without_opening_it(spec, tmp_path):
    """A FIFO hung the old code (nobody reads it); now lstat refuses it first."""
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)
    process = subprocess.run([sys.executable, "-m", "fmcc", "simulate", str(spec), "--engine",
                              "reference", "--csv", str(fifo)], capture_output=True, text=True,
                             timeout=120)
    refused(process.returncode, process.stderr, "simulate", "--csv")
    assert "a FIFO" in process.stderr and stat.S_ISFIFO(fifo.lstat().st_mode)


def test_simulate_refuses_a_file_fmcc_did_not_write(spec, tmp_path):
    notes = tmp_path / "notes.png"
    notes.write_text("my notes\n")
    code, _, err = run(["simulate", str(spec), "--engine", "reference", "--plot", str(notes)])
    refused(code, err, "simulate", "--plot")
    assert "fmcc did not write it" in err and notes.read_text() == "my notes\n"


def test_a_plot_format_matplotlib_cannot_write_is_refused_before_the_run(spec, tmp_path):
    for name in ("p.xyz", "p"):   # no suffix: matplotlib wrote p.png, a path nobody checked
        code, _, err = run(["simulate", str(spec), "--engine", "reference", "--plot",
                            str(tmp_path / name)])
        refused(code, err, "simulate", "--plot")
        assert ".png" in err and sorted(os.listdir(tmp_path)) == ["x.yaml"]


def test_the_scratch_file_keeps_the_format_matplotlib_sees(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    for name, head in (("p.png", b"\x89PNG"), ("p.svg", b"<?xml"), ("p.pdf", b"%PDF-")):
        with writing("--plot", tmp_path / name, "plot") as temporary:
            Figure().savefig(temporary)
        assert (tmp_path / name).read_bytes().startswith(head)
    assert sorted(os.listdir(tmp_path)) == ["p.pdf", "p.png", "p.svg"]


def test_two_outputs_of_one_run_cannot_be_one_file(spec, tmp_path):
    same = tmp_path / "out"
    code, _, err = run(["verify", str(spec), "--samples", "1", "--results", str(same),
                        "--report", str(same)])
    refused(code, err, "verify", "--report")
    assert "is also --results" in err and not same.exists()
    code, _, err = run(["simulate", str(spec), "--engine", "reference", "--csv", str(same),
                        "--plot", str(tmp_path / "." / "out")])
    refused(code, err, "simulate", "--plot")
    assert sorted(os.listdir(tmp_path)) == ["x.yaml"]


def test_verify_refuses_results_that_are_the_spec_or_a_fifo(spec, tmp_path):
    fifo = tmp_path / "r.jsonl"
    os.mkfifo(fifo)
    for target, says in ((spec, "is the spec"), (fifo, "a FIFO"), (tmp_path, "a directory")):
        code, _, err = run(["verify", str(spec), "--samples", "1", "--resume", "--results", str(target)])
        refused(code, err, "verify", "--results")
        assert says in err
    assert spec.read_bytes() == TWO_ROBOT.read_bytes()


def test_a_link_planted_at_the_old_scratch_name_is_never_written_through(tmp_path):
    """The results file was rewritten through ``F.tmp``, a fixed name opened
    through links: a planted link made fmcc write into another file."""
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    results = tmp_path / "r.jsonl"
    (tmp_path / "r.jsonl.tmp").symlink_to(victim)
    header = {"fmcc_verify": 1, "spec": "x"}
    file = ResultsFile(results, header, resume=False)
    file.start()
    file.append([{"index": 0, "passed": True}])
    assert victim.read_text() == "precious\n"
    from fmcc.campaign_file import line_of   # a result's line carries its digest (issue 27)
    assert results.read_text().splitlines() == [json.dumps(header), line_of({"index": 0, "passed": True})]
    assert (tmp_path / "r.jsonl.tmp").is_symlink()
    assert sorted(os.listdir(tmp_path)) == ["r.jsonl", "r.jsonl.tmp", "victim"]


def test_frames_never_go_into_a_folder_of_the_users(spec, tmp_path):
    folder = tmp_path / "shots"
    folder.mkdir()
    (folder / "two_robot_1d_mujoco_0_grasp.png").write_text("the user's\n")
    (tmp_path / "to-new").symlink_to(tmp_path / "new")
    before, inside = listing(tmp_path), listing(folder)
    for target, says in ((folder, "fmcc did not make"), (tmp_path / "to-new", "a symbolic link"),
                         (spec, "is the spec"), (tmp_path / "missing" / "f", "does not exist")):
        code, _, err = run(["simulate", str(spec), "--plant", "mujoco", "--frames", str(target)])
        refused(code, err, "simulate", "--frames")
        assert says in err
    assert listing(tmp_path) == before and listing(folder) == inside


def test_a_frames_folder_fmcc_made_is_recognised_by_its_marker(tmp_path):
    made = frames_folder("--frames", tmp_path / "f")
    assert (made / FRAMES_MARKER).is_file()
    assert frames_folder("--frames", tmp_path / "f") == made   # a second run reuses it
    (made / FRAMES_MARKER).unlink()
    with pytest.raises(OutputError, match="fmcc did not make"):
        frames_folder("--frames", tmp_path / "f")


def test_fmccs_own_outputs_are_replaced_atomically(tmp_path):
    for kind, own in OWN.items():
        target = tmp_path / f"out.{SUFFIX[kind]}"
        target.write_bytes(own)
        with writing("--x", target, kind) as temporary:
            temporary.write_bytes(own + b"more")
        assert target.read_bytes() == own + b"more"
    assert sorted(os.listdir(tmp_path)) == sorted(f"out.{SUFFIX[kind]}" for kind in OWN)


# ---------------------------------------------------------------- the property

SHAPES = ("new", "missing folder", "own", "foreign", "link to own", "dangling link", "fifo",
          "directory", "spec", "hard link to spec", "device", "own with two links")


def make(shape: str, folder: Path, kind: str, spec: Path) -> Path:
    """A target of ``shape`` in ``folder``."""
    target = folder / f"t.{SUFFIX[kind]}"
    if shape == "missing folder":
        return folder / "missing" / target.name
    if shape == "own":
        target.write_bytes(OWN[kind])
    elif shape == "foreign":
        target.write_text("the user's own words\n")
    elif shape == "link to own":
        (folder / "own").write_bytes(OWN[kind])
        target.symlink_to(folder / "own")
    elif shape == "dangling link":
        target.symlink_to(folder / "nowhere")
    elif shape == "fifo":
        os.mkfifo(target)
    elif shape == "directory":
        target.mkdir()
    elif shape == "spec":
        return spec
    elif shape == "hard link to spec":
        os.link(spec, target)
    elif shape == "device":
        return Path(os.devnull)
    elif shape == "own with two links":
        target.write_bytes(OWN[kind])
        os.link(target, folder / "other")
    return target


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(shapes=st.lists(st.tuples(st.sampled_from(SHAPES), st.sampled_from(sorted(OWN))),
                       min_size=1, max_size=3), same=st.booleans())
def test_random_targets_are_written_only_when_new_or_fmccs(tmp_path_factory, shapes, same):
    folder = tmp_path_factory.mktemp("rule")
    spec = folder / "spec.yaml"
    spec.write_text("name: x\n")
    outputs = []
    for k, (shape, kind) in enumerate(shapes):
        sub = folder / f"o{k}"
        sub.mkdir()
        target = make(shape, sub, kind, spec)
        outputs.append((f"--out{k}", outputs[0][1] if same and outputs else target, kind))
    before = {p: listing(p) for p in [folder, *folder.iterdir()] if p.is_dir()}
    allowed = all(shape in ("new", "own") for shape, _ in shapes) and not (same and len(shapes) > 1)
    try:
        targets = check_outputs(outputs, [spec])
    except OutputError as error:
        assert not allowed, error
        message = str(error)
        assert "\n" not in message and message.startswith("--out")
    else:
        assert allowed, shapes
        for (option, given_path, kind), text in zip(outputs, (b"a", b"b", b"c")):
            with writing(option, given_path, kind, [spec]) as temporary:
                temporary.write_bytes(OWN[kind] + text)
            assert targets[option].read_bytes() == OWN[kind] + text
        return
    after = {p: listing(p) for p in [folder, *folder.iterdir()] if p.is_dir()}
    assert after == before   # refused: nothing made, nothing changed


def test_check_target_alone_refuses_every_shape_but_new_and_own(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("name: x\n")
    for k, shape in enumerate(SHAPES):
        sub = tmp_path / str(k)
        sub.mkdir()
        target = make(shape, sub, "csv", spec)
        if shape in ("new", "own"):
            assert check_target("--csv", target, "csv", [str(spec)]) == target
        else:
            with pytest.raises(OutputError):
                check_target("--csv", target, "csv", [str(spec)])
