"""The one rule for every file a run of fmcc writes (issue 27; docs/hardening.md,
"One output rule"): ``simulate --csv/--log/--plot/--frames``, ``verify
--results/--report/--plot`` and ``report -o``.

A target is refused, with one line naming the option (``--csv x.yaml: is the
spec this run reads``), when it is:

- the spec or any other file the run reads (by inode: a hard link counts);
- a symbolic link (fmcc never writes through a link: it could name anything;
  links among the folders above the target are the user's layout, and followed);
- a directory, FIFO, device or socket (checked with ``lstat``, never opened:
  a FIFO cannot hang the run);
- in a folder that does not exist, or that cannot be written;
- an existing file that fmcc did not write: an existing target is replaced
  only when it is a regular file with one link whose first bytes are what
  fmcc writes for that option (:data:`SIGNATURES`);
- the same file as another output of the run.

:func:`check_outputs` applies the rule before the run starts; :func:`writing`
applies it again just before the rename (the run may take minutes) and
writes atomically: an exclusive temporary file (``O_CREAT|O_EXCL``, a random
name) in the target's folder, renamed over the target when it is complete.
Reports (``report -o``, ``verify --report``) are checked here and then written
by :func:`fmcc.codegen.write.write_file`, which adds issue 13's lock.

A ``--frames`` folder is fmcc's when fmcc created it: it holds
:data:`FRAMES_MARKER`. An existing folder without it (the user's) is refused.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import stat
from pathlib import Path

from fmcc.errors import OutputError

#: what a file fmcc wrote for each kind of output begins with; an existing
#: target that does not is a file fmcc did not write, and is never replaced
SIGNATURES = {
    # simulate --csv: the header fmcc writes, whose first column is the time
    "csv": lambda head: head.startswith(b"t,") and re.fullmatch(
        rb"[ -~]+", head.split(b"\n", 1)[0] or b"") is not None,
    # simulate --log: a CSV log (fmcc.logs, the same header rule) or an HDF5 one
    "log": lambda head: head.startswith(b"\x89HDF\r\n\x1a\n") or SIGNATURES["csv"](head),
    # identify --write: the spec copy, whose first line says who wrote it
    "spec": lambda head: head.startswith(b"# fmcc identify --write:"),
    # excite -o: the plan, whose first line says who wrote it
    "plan": lambda head: head.startswith(b"# fmcc excite:"),
    # --plot: the image formats matplotlib writes (PLOT_FORMATS)
    "plot": lambda head: head.startswith((b"\x89PNG\r\n\x1a\n", b"%PDF-", b"<?xml", b"%!PS",
                                          b"\xff\xd8\xff", b"II*\x00", b"MM\x00*", b"RIFF")),
    # report -o, verify --report: fmcc.report.page
    "html": lambda head: head.startswith(b"<!DOCTYPE html>\n") and b"<title>fmcc " in head,
    # verify --results: the campaign header (fmcc.campaign)
    "results": lambda head: head.startswith(b'{"fmcc_verify": '),
}

#: the suffixes matplotlib writes a plot for; another would fail only after
#: the run, so it is refused before (and no suffix too: matplotlib would
#: write NAME.png, a file the rule never checked)
PLOT_FORMATS = (".png", ".pdf", ".svg", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff", ".webp")

#: the file fmcc puts in a --frames folder it creates, so that it recognises it later
FRAMES_MARKER = ".fmcc-frames"

_HEAD = 4096


def _kind_of(mode: int) -> str:
    for test, name in ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a directory"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
                       (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def _same_inode(a: os.stat_result, b: os.stat_result) -> bool:
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _read_head(path: Path) -> bytes:
    """The first bytes of a regular file, opened without following a link
    and without blocking (it was a regular file a moment ago)."""
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return b""
        return os.read(fd, _HEAD)
    finally:
        os.close(fd)


def _parent_of(option: str, given: str | Path) -> Path:
    """The folder of the target, resolved (links above the target's own name
    are the user's layout, and allowed), or refused when missing."""
    path = Path(given)
    if not path.name or path.name in (".", ".."):
        raise OutputError(f"{option} {given}: not a name for an output file")
    try:
        parent = path.parent.resolve(strict=True)
    except (OSError, RuntimeError):
        raise OutputError(f"{option} {given}: its folder {path.parent} does not exist") from None
    if not parent.is_dir():
        raise OutputError(f"{option} {given}: {path.parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {given}: its folder {path.parent} cannot be written")
    return parent


def check_target(option: str, given: str | Path, kind: str, reads=()) -> Path:
    """The path to write for ``option`` (its folder resolved), or
    :class:`OutputError` when the rule refuses it. ``kind`` is a key of
    :data:`SIGNATURES`, or ``"frames"`` for a folder."""
    target = _checked_target(option, given, kind, reads)
    if kind == "plot" and target.suffix.lower() not in PLOT_FORMATS:
        raise OutputError(f"{option} {given}: name a plot by its format's suffix: "
                          f"{', '.join(PLOT_FORMATS)}")
    return target


def _checked_target(option: str, given: str | Path, kind: str, reads) -> Path:
    target = _parent_of(option, given) / Path(given).name
    try:
        status = os.lstat(target)
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise OutputError(f"{option} {given}: {exc.strerror or exc}") from None
    pointed = status
    if stat.S_ISLNK(status.st_mode):   # a link to the spec is named as the spec
        with contextlib.suppress(OSError):
            pointed = os.stat(target)
    for read in reads:
        with contextlib.suppress(OSError):
            if _same_inode(status, os.stat(read)) or _same_inode(pointed, os.stat(read)):
                raise OutputError(f"{option} {given}: is the spec this run reads"
                                  if read == reads[0] else
                                  f"{option} {given}: is {read}, a file this run reads")
    if kind == "frames":
        if not stat.S_ISDIR(status.st_mode):
            raise OutputError(f"{option} {given}: exists and is {_kind_of(status.st_mode)}, "
                              "not a folder fmcc made")
        if not stat.S_ISREG(_lstat_or_none(target / FRAMES_MARKER)):
            raise OutputError(f"{option} {given}: is a folder fmcc did not make (no "
                              f"{FRAMES_MARKER}); name a new one")
        return target
    if not stat.S_ISREG(status.st_mode):
        raise OutputError(f"{option} {given}: exists and is {_kind_of(status.st_mode)}; "
                          "fmcc writes only new files or its own")
    if status.st_nlink != 1:
        raise OutputError(f"{option} {given}: has other hard links; fmcc replaces only its own files")
    try:
        head = _read_head(target)
    except OSError as exc:
        raise OutputError(f"{option} {given}: {exc.strerror or exc}") from None
    if not SIGNATURES[kind](head):
        raise OutputError(f"{option} {given}: exists and fmcc did not write it; "
                          "name a new file or move it away")
    return target


def _lstat_or_none(path: Path) -> int:
    try:
        return os.lstat(path).st_mode
    except OSError:
        return 0


def check_outputs(outputs, reads=()) -> dict[str, Path]:
    """Every output of a run, before it starts: ``outputs`` lists
    ``(option, path or None, kind)``; ``reads``, the spec first, the files
    the run reads. The targets by option; refused when two name one file."""
    reads = [str(read) for read in reads]
    targets: dict[str, Path] = {}
    for option, given, kind in outputs:
        if given is None:
            continue
        target = check_target(option, given, kind, reads)
        for other, seen in targets.items():
            if seen == target or (os.path.lexists(seen) and os.path.lexists(target)
                                  and _same_inode(os.lstat(seen), os.lstat(target))):
                raise OutputError(f"{option} {given}: is also {other}; two outputs cannot be one file")
        targets[option] = target
    return targets


@contextlib.contextmanager
def writing(option: str, given: str | Path, kind: str, reads=()):
    """Yield the path of a new, exclusive temporary file beside the target
    (with the target's suffix, for matplotlib's format); when the block
    ends, the rule is checked again and the file renamed over the target."""
    target = check_target(option, given, kind, [str(read) for read in reads])
    # a name with a leading dot has no suffix of its own: the target's is the one matplotlib sees
    temporary = target.with_name(f".fmcc-{secrets.token_hex(8)}-new{target.suffix}")
    try:
        fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW
                     | os.O_CLOEXEC, 0o666)
    except OSError as exc:
        raise OutputError(f"{option} {given}: {exc.strerror or exc}") from None
    os.close(fd)
    try:
        yield temporary
        _flush(temporary)
        check_target(option, given, kind, [str(read) for read in reads])
        os.replace(temporary, target)
    except OSError as exc:
        raise OutputError(f"{option} {given}: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(temporary)


def _flush(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_text(option: str, given: str | Path, kind: str, text: str, reads=()) -> None:
    """Write ``text`` as the target of ``option``, by :func:`writing`."""
    with writing(option, given, kind, reads) as temporary:
        with open(temporary, "w", encoding="utf-8") as handle:
            handle.write(text)


def frames_folder(option: str, given: str | Path) -> Path:
    """The ``--frames`` folder, made by fmcc (with its marker) when new."""
    target = check_target(option, given, "frames")
    try:
        os.mkdir(target)
    except FileExistsError:
        return check_target(option, given, "frames")
    except OSError as exc:
        raise OutputError(f"{option} {given}: {exc.strerror or exc}") from None
    (target / FRAMES_MARKER).write_text("written by fmcc simulate --frames\n", encoding="utf-8")
    return target
