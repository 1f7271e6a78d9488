"""Output safety (issue 13, items 1-3): what ``fmcc compile`` and ``fmcc
report`` may write over, atomic replacement with a lock and recovery, the
user's files inside an output directory, output paths that cannot be
written, permissions, and ``fmcc.hash`` covering the generated files.

The fault-injection tests fail (raise) or kill (``os._exit`` in a forked
child, so no ``finally`` runs) the writer before and after each of its
calls that change the file system, for every such call, with the atomic
swap and with the two-rename fallback: the target is always the complete old
output or the complete new one, and no staging is left after the next run.
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import shutil
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from fmcc.cli import main
from fmcc.codegen import write
from fmcc.codegen.fingerprint import HASH_FILE, hash_file, listed_files, up_to_date
from fmcc.codegen.write import OutputError, recover, write_directory, write_file

from conftest import ROOT, require_tool

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
STAMP = "# test\nfmcc 0\nsha256 0\n"


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def one_line_error(code: int, err: str, command: str) -> None:
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith(f"fmcc {command}: error: "), err
    assert "Traceback" not in err


def output(**texts: str) -> dict[str, str]:
    """A small generated directory: ``texts`` and their ``fmcc.hash``."""
    return {**texts, HASH_FILE: hash_file(STAMP, texts)}


def tree(path: Path) -> dict[str, object] | None:
    """Everything below ``path``: relative name → bytes, a link's target, or "dir"."""
    if not os.path.lexists(path):
        return None
    if path.is_file() and not path.is_symlink():
        return {".": path.read_bytes()}
    found: dict[str, object] = {}
    for entry in sorted(path.rglob("*")):
        name = str(entry.relative_to(path))
        if entry.is_symlink():
            found[name] = ("link", os.readlink(entry))
        elif entry.is_dir():
            found[name] = "dir"
        else:
            found[name] = entry.read_bytes()
    return found


def expected_tree(files: dict[str, str], user: dict[str, object]) -> dict[str, object]:
    return {**{name: text.encode() for name, text in files.items()}, **user}


def fmcc_entries(parent: Path) -> list[str]:
    return sorted(name for name in os.listdir(parent) if name.startswith(".fmcc-"))


def staging(parent: Path) -> list[str]:
    """Staging in ``parent``; a lock file whose removal failed is no staging
    (the next writer takes it over and removes it)."""
    return [name for name in fmcc_entries(parent) if not name.endswith(".lock")]


# ---------------------------------------------------------------- item 1: report

def test_report_refuses_to_write_over_its_spec(tmp_path):
    spec = tmp_path / "x.yaml"
    shutil.copy(TWO_ROBOT, spec)
    (tmp_path / "link.yaml").symlink_to("x.yaml")
    os.link(spec, tmp_path / "hard.yaml")
    for given, output_path in ((spec, spec), (spec, tmp_path / "link.yaml"),
                               (tmp_path / "hard.yaml", spec)):
        code, _, err = run(["report", str(given), "-o", str(output_path)])
        one_line_error(code, err, "report")
        assert "is the spec" in err
    assert spec.read_bytes() == TWO_ROBOT.read_bytes()
    assert sorted(os.listdir(tmp_path)) == ["hard.yaml", "link.yaml", "x.yaml"]


def test_report_refuses_what_is_not_a_regular_file(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    directory = tmp_path / "dir"
    directory.mkdir()
    (tmp_path / "to-fifo").symlink_to(fifo)
    (tmp_path / "to-null").symlink_to(os.devnull)
    # a link is refused as a link, whatever it names (issue 27: never through a link)
    for name, kind in (("fifo", "a FIFO"), ("dir", "a directory"), ("to-fifo", "a symbolic link"),
                       ("to-null", "a symbolic link")):
        code, _, err = run(["report", str(TWO_ROBOT), "-o", str(tmp_path / name)])
        one_line_error(code, err, "report")
        assert f"exists and is {kind}" in err
    assert stat.S_ISFIFO(fifo.lstat().st_mode) and directory.is_dir()
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)
    assert sorted(os.listdir(tmp_path)) == ["dir", "fifo", "to-fifo", "to-null"]


def test_write_file_replaces_a_regular_file_through_a_link_and_keeps_the_link(tmp_path):
    real = tmp_path / "real.html"
    real.write_text("old")
    (tmp_path / "link.html").symlink_to("real.html")
    write_file("new", tmp_path / "link.html")
    assert real.read_text() == "new" and (tmp_path / "link.html").is_symlink()
    long_name = tmp_path / ("r" * 255)
    write_file("page", long_name)   # the temporary file's name stays short
    assert long_name.read_text() == "page"
    assert fmcc_entries(tmp_path) == []


def test_report_file_mode_follows_the_umask(tmp_path):
    previous = os.umask(0o027)
    try:
        write_file("page", tmp_path / "r.html")
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "r.html").stat().st_mode) == 0o640


# ---------------------------------------------------------------- item 2: atomic replacement

def test_the_issue_reproducer_killed_at_each_rename(tmp_path):
    """``strace -e inject=…:signal=KILL`` on compile --force, as in the issue
    (there, at the second rename, the target was gone and the old output
    hidden in .gen.old.*; now the one rename is the swap)."""
    require_tool("strace")
    out = tmp_path / "gen"
    assert run(["compile", str(TWO_ROBOT), "-o", str(out)])[0] == 0
    before = tree(out)
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    fmcc = [sys.executable, "-m", "fmcc", "compile", "--force", str(TWO_ROBOT), "-o", str(out)]
    for when in (1,):
        subprocess.run(["strace", "-f", "-o", os.devnull, "-e",
                        f"inject=rename,renameat,renameat2:signal=KILL:when={when}", *fmcc],
                       env=env, capture_output=True, timeout=300)
        assert tree(out) == before   # the same bytes either way
    code, text, err = run(["compile", str(TWO_ROBOT), "-o", str(out)])
    assert code == 0 and "up to date" in text, err
    assert fmcc_entries(tmp_path) == [] and os.listdir(tmp_path) == ["gen"]


MUTATORS = ("write", "fsync", "mkdir", "chmod", "fchmod", "link", "rename", "replace",
            "unlink", "rmdir")


@contextlib.contextmanager
def faults(at: int, how: str, calls: list[str]):
    """Count the writer's calls that change the file system; at the ``at``-th
    (1-based; 0: never) raise before it, or kill the process before or after it."""
    originals = {name: getattr(os, name) for name in MUTATORS}
    originals["_renameat2"] = write._renameat2

    def wrap(name, real):
        def injected(*args, **kwargs):
            calls.append(name)
            if len(calls) == at and how == "raise":
                raise OSError(errno.EIO, f"injected failure in {name}")
            if len(calls) == at and how == "kill-before":
                os._exit(137)
            try:
                return real(*args, **kwargs)
            finally:
                if len(calls) == at and how == "kill-after":
                    os._exit(137)
        return injected
    for name in MUTATORS:
        setattr(os, name, wrap(name, originals[name]))
    write._renameat2 = wrap("renameat2", originals["_renameat2"])
    try:
        yield
    finally:
        for name in MUTATORS:
            setattr(os, name, originals[name])
        write._renameat2 = originals["_renameat2"]


def in_child(action) -> int:
    """Run ``action`` in a forked child that ends by ``os._exit``; its exit status."""
    pid = os.fork()
    if pid == 0:
        try:
            action()
        except BaseException:
            os._exit(1)
        os._exit(0)
    return os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])


@pytest.fixture(params=["exchange", "two-renames"])
def swap(request, monkeypatch):
    """With renameat2 (Linux) and with the fallback of two renames."""
    if request.param == "two-renames":
        monkeypatch.setattr(write, "_libc_renameat2", None)
    elif write._libc_renameat2 is None:
        pytest.skip("no renameat2 here")
    return request.param


OLD = output(**{"a.c": "old a\n", "gone.c": "only in the old output\n"})
NEW = output(**{"a.c": "new a\n", "b.c": "new b\n"})
USER = {"notes.txt": b"mine\n", "build": "dir", "build/x.o": b"\x7fELF"}


def old_output(out: Path) -> None:
    write_directory(OLD, out)
    (out / "notes.txt").write_bytes(USER["notes.txt"])
    (out / "build").mkdir()
    (out / "build" / "x.o").write_bytes(USER["build/x.o"])


def test_the_user_s_files_are_carried_over_and_the_old_generated_ones_go(tmp_path, swap):
    out = tmp_path / "gen"
    old_output(out)
    (out / "link").symlink_to("notes.txt")
    write_directory(NEW, out)
    assert tree(out) == expected_tree(NEW, {**USER, "link": ("link", "notes.txt")})
    assert fmcc_entries(tmp_path) == []


def test_a_user_file_in_the_way_of_a_new_one_is_refused_by_name(tmp_path):
    out = tmp_path / "gen"
    old_output(out)
    (out / "b.c").write_text("my own b.c")
    before = tree(out)
    with pytest.raises(OutputError, match=r"fmcc did not write b\.c .*move them away"):
        write_directory(NEW, out)
    assert tree(out) == before and fmcc_entries(tmp_path) == []
    code, _, err = run(["compile", str(TWO_ROBOT), "-o", str(out), "--force"])
    assert code == 0, err   # its names do not collide: b.c is carried over
    assert (out / "b.c").read_text() == "my own b.c" and (out / "notes.txt").is_file()


def test_an_older_fmcc_hash_without_the_list_keeps_what_the_new_output_does_not_name(tmp_path):
    out = tmp_path / "gen"
    out.mkdir()
    (out / HASH_FILE).write_text(STAMP)
    (out / "a.c").write_text("old")
    (out / "notes.txt").write_text("mine")
    assert listed_files(out) is None
    write_directory(NEW, out)
    assert tree(out) == expected_tree(NEW, {"notes.txt": b"mine"})


@pytest.mark.parametrize("how", ["raise", "kill-before", "kill-after"])
def test_write_directory_killed_at_every_step(tmp_path, swap, how):
    counted: list[str] = []
    with faults(0, "raise", counted):
        write_directory(NEW, tmp_path / "count")
        old_output(tmp_path / "count2")
        del counted[:]
        write_directory(NEW, tmp_path / "count2")
    assert "renameat2" in counted or "rename" in counted
    old = expected_tree(OLD, USER)
    new = expected_tree(NEW, USER)
    for at in range(1, len(counted) + 1):
        parent = tmp_path / f"{how}-{at}"
        parent.mkdir()
        out = parent / "gen"
        old_output(out)
        assert tree(out) == old

        def attempt():
            with faults(at, how, []):
                write_directory(NEW, out)
        if how == "raise":
            try:
                attempt()
            except OutputError as exc:
                assert "injected failure" in str(exc)
                assert tree(out) == old, f"{counted[at - 1]} #{at}"
                assert staging(parent) == [], f"{counted[at - 1]} #{at}: staging after an error"
            else:
                assert tree(out) == new, f"{counted[at - 1]} #{at}"
        else:
            assert in_child(attempt) == 137
            if swap == "exchange":
                assert tree(out) in (old, new), f"{counted[at - 1]} #{at}"
        recover(out)   # what the next run does first
        assert tree(out) in (old, new), f"{counted[at - 1]} #{at} after recovery"
        assert fmcc_entries(parent) == [], f"{counted[at - 1]} #{at}: staging after the next run"
    write_directory(NEW, out)
    assert tree(out) == new and fmcc_entries(parent) == []


@pytest.mark.parametrize("how", ["raise", "kill-before", "kill-after"])
def test_write_file_killed_at_every_step(tmp_path, how):
    counted: list[str] = []
    (tmp_path / "count.html").write_text("old")
    with faults(0, "raise", counted):
        write_file("new page", tmp_path / "count.html")
    assert "replace" in counted
    for at in range(1, len(counted) + 1):
        parent = tmp_path / f"{how}-{at}"
        parent.mkdir()
        page = parent / "report.html"
        page.write_text("old page")

        def attempt():
            with faults(at, how, []):
                write_file("new page", page)
        if how == "raise":
            with contextlib.suppress(OutputError):
                attempt()
        else:
            assert in_child(attempt) == 137
        assert page.read_text() in ("old page", "new page"), f"{counted[at - 1]} #{at}"
        if how == "raise":
            assert staging(parent) == [], f"{counted[at - 1]} #{at}"
        write_file("newer page", page)
        assert page.read_text() == "newer page" and os.listdir(parent) == ["report.html"]


def test_a_second_writer_is_refused_while_the_first_writes(tmp_path, monkeypatch):
    """Before the lock, the second compile won and the first died with an
    ENOTEMPTY traceback, leaving an empty .gen.old.*."""
    out = tmp_path / "gen"
    write_directory(OLD, out)
    first_writing, second_done = threading.Event(), threading.Event()
    real_write = os.write

    def slow_write(fd, data):
        if threading.current_thread().name == "first":
            first_writing.set()
            second_done.wait(30)
        return real_write(fd, data)
    monkeypatch.setattr(os, "write", slow_write)
    failures: list[BaseException] = []

    def first():
        try:
            write_directory(NEW, out)
        except BaseException as exc:   # noqa: BLE001 - reported below
            failures.append(exc)
    thread = threading.Thread(target=first, name="first")
    thread.start()
    assert first_writing.wait(30)
    try:
        with pytest.raises(OutputError, match="another fmcc command is writing .*gen"):
            write_directory(output(**{"c.c": "second"}), out)
    finally:
        second_done.set()
        thread.join(30)
    assert not failures, failures
    assert tree(out) == expected_tree(NEW, {}) and fmcc_entries(tmp_path) == []


def test_a_lock_held_elsewhere_is_exit_2_for_compile(tmp_path):
    import fcntl
    out = tmp_path / "gen"
    lock = write.Slot(out).lock
    fd = os.open(lock, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        code, _, err = run(["compile", str(TWO_ROBOT), "-o", str(out)])
    finally:
        os.close(fd)
    one_line_error(code, err, "compile")
    assert "another fmcc command is writing" in err and not out.exists()
    # the lock file of a writer that is gone is taken over and removed
    assert run(["compile", str(TWO_ROBOT), "-o", str(out)])[0] == 0
    assert os.listdir(tmp_path) == ["gen"]


def test_stale_staging_is_cleaned_and_a_moved_aside_output_restored(tmp_path):
    out = tmp_path / "gen"
    write_directory(OLD, out)
    slot = write.Slot(out)
    os.rename(out, slot.fresh("old"))               # killed between the two renames
    (tmp_path / f"{slot.prefix}.new.abcdefgh").mkdir()  # killed while writing
    (tmp_path / f"{slot.prefix}.new.abcdefgh" / "a.c").write_text("half")
    (tmp_path / f"{slot.prefix}.new.file1234").write_text("half a report")
    (tmp_path / ".fmcc-0123456789abcdef.new.x").mkdir()   # another target's: not ours
    recover(out)
    assert tree(out) == expected_tree(OLD, {})
    assert fmcc_entries(tmp_path) == [".fmcc-0123456789abcdef.new.x"]


# ---------------------------------------------------------------- item 3: paths, modes, hash

def test_output_paths_that_cannot_be_written_are_one_line_errors(tmp_path, monkeypatch):
    (tmp_path / "afile").write_text("x")
    code, _, err = run(["compile", str(TWO_ROBOT), "-o", str(tmp_path / "afile" / "sub")])
    one_line_error(code, err, "compile")
    assert "afile is not a directory" in err
    code, _, err = run(["report", str(TWO_ROBOT), "-o", str(tmp_path / "afile" / "r.html")])
    one_line_error(code, err, "report")
    with pytest.raises(OutputError, match="Permission denied"):
        with monkeypatch.context() as patch:
            def denied(*args, **kwargs):
                raise PermissionError(errno.EACCES, "Permission denied")
            patch.setattr(os, "open", denied)
            write_directory(NEW, tmp_path / "denied" / "gen")
    with pytest.raises(OutputError, match="No space left"):
        with monkeypatch.context() as patch:
            def full(*args, **kwargs):
                raise OSError(errno.ENOSPC, "No space left on device")
            patch.setattr(os, "write", full)
            write_file("page", tmp_path / "r.html")
    assert sorted(os.listdir(tmp_path)) == ["afile", "denied"]
    assert os.listdir(tmp_path / "denied") == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only directory")
def test_an_unwritable_parent_is_a_one_line_error(tmp_path):
    locked = tmp_path / "ro"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        code, _, err = run(["compile", str(TWO_ROBOT), "-o", str(locked / "gen")])
        one_line_error(code, err, "compile")
        assert "Permission denied" in err
    finally:
        locked.chmod(0o755)


def test_a_long_output_name_compiles(tmp_path):
    """The staging name was ``.{NAME}.XXXXXXXX``: ENAMETOOLONG at 250 characters."""
    out = tmp_path / ("n" * 250)
    code, text, err = run(["compile", str(TWO_ROBOT), "-o", str(out)])
    assert code == 0 and text.startswith("wrote"), err
    assert (out / "Makefile").is_file() and os.listdir(tmp_path) == [out.name]
    code, _, err = run(["compile", str(TWO_ROBOT), "-o", str(tmp_path / ("n" * 256))])
    one_line_error(code, err, "compile")


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_output_directory_mode_follows_the_umask(tmp_path, umask):
    previous = os.umask(umask)
    try:
        write_directory(NEW, tmp_path / "new" / "gen")
        write_directory(NEW, tmp_path / "new" / "gen")   # replaced
    finally:
        os.umask(previous)
    for path in (tmp_path / "new", tmp_path / "new" / "gen"):
        assert stat.S_IMODE(path.stat().st_mode) == 0o777 & ~umask, path
    assert stat.S_IMODE((tmp_path / "new" / "gen" / "a.c").stat().st_mode) == 0o666 & ~umask


def test_up_to_date_sees_deleted_and_edited_outputs(tmp_path):
    out = tmp_path / "gen"
    write_directory(NEW, out)
    assert up_to_date(out, STAMP)
    (out / "notes.txt").write_text("a user's file does not count")
    assert up_to_date(out, STAMP)
    (out / "a.c").unlink()
    assert not up_to_date(out, STAMP)
    write_directory(NEW, out)
    (out / "b.c").write_text("edited")
    assert not up_to_date(out, STAMP)
    (out / "b.c").unlink()
    (out / "b.c").symlink_to("a.c")
    assert not up_to_date(out, STAMP)
    (out / HASH_FILE).write_text(STAMP)   # an older fmcc.hash, without the list
    assert not up_to_date(out, STAMP)


def test_compile_rebuilds_a_deleted_or_edited_generated_file(tmp_path):
    out = tmp_path / "gen"
    assert run(["compile", str(TWO_ROBOT), "-o", str(out)])[0] == 0
    makefile = (out / "Makefile").read_bytes()
    (out / "Makefile").write_text("edited")
    code, text, err = run(["compile", str(TWO_ROBOT), "-o", str(out)])
    assert code == 0 and text.startswith("wrote"), err
    assert (out / "Makefile").read_bytes() == makefile
    (out / "harness.c").unlink()
    code, text, _ = run(["compile", str(TWO_ROBOT), "-o", str(out)])
    assert text.startswith("wrote") and (out / "harness.c").is_file()
    code, text, _ = run(["compile", str(TWO_ROBOT), "-o", str(out)])
    assert "up to date" in text
