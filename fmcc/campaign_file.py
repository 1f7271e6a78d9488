"""A campaign's results file (docs/verify.md, "Nothing finished is lost";
docs/hardening.md, "Campaign files"): JSON lines, a header first, then one
line per sample, appended as the batches arrive.

* **The header is the campaign's identity** (:func:`identity`): the results
  format, fmcc's version, the spec's name and the SHA-256 of its bytes, the
  ``--set`` overrides, every file the spec names (its resolved absolute path
  and SHA-256: a URDF), the seed and the scheme's uncertainty section. A
  ``--resume`` whose header differs in anything is refused, and the message
  names what differs (:func:`differences`): results of two robots, or of two
  seeds, must never be counted as one campaign.
* **One writer.** The file is locked for the whole campaign, before it is
  read for ``--resume`` (:func:`locked`): issue 13's ``flock`` on
  ``.fmcc-KEY.lock`` beside it, which does not wait.
* **Each result line carries a digest** (``"digest"``: 16 hex digits of the
  SHA-256 of the line's JSON without it), so that a line damaged into other
  valid JSON, a flipped digit of a figure, is told from the line fmcc wrote.
* **Every damaged file is refused**, exit 2 with one line located
  ``FILE:LINE:COL: message`` or ``FILE:LINE: message`` (:class:`ResultsError`,
  printed as a spec error is), and is left as it is. The one exception is a
  last line without its line end: a kill while a batch was appended, so
  that sample runs again.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import stat
from pathlib import Path
from typing import Iterable

from fmcc import __version__, jsonout
from fmcc.errors import OutputError, Refused, SpecError
from fmcc.outputs import write_text

#: the results file's format: 2 is issue 27's header (the identity) and each line's digest
FORMAT = 2
#: the most samples a campaign may have (docs/verify.md); an index is below it
MAX_SAMPLES = 10 ** 9
#: a line longer than this (bytes) is damage: a result line is a few kB, a header too
MAX_LINE = 1 << 20
#: the digest's hex digits: against damage, not against forgery
DIGEST_DIGITS = 16

#: a result line's fields and the types each takes (run_batch writes them)
_REQUIRED = {"index": "a sample's index", "passed": "true or false", "checks": "an object of checks",
             "figures": "an object of figures", "wall_s": "seconds", "digest": "the line's digest"}
_OPTIONAL = {"error": "a text", jsonout.NONFINITE: "a list of JSON pointers"}


class ResultsError(SpecError):
    """A results file that cannot be resumed: one line, ``FILE:LINE:COL:
    message`` (or ``FILE:LINE: message``, or ``FILE: message`` for the file
    as a whole). A :class:`SpecError`, so that the command line prints it as
    it prints a spec's errors: located, exit 2."""

    def __init__(self, path, line: int | None, message: str, column: int | None = None):
        super().__init__((), message)
        self.where = ":".join(str(part) for part in (path, line, column) if part is not None)

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


# ---------------------------------------------------------------- identity

def identity(loaded, seed: int, section) -> dict:
    """The header of a campaign of ``loaded`` (a LoadedSpec) with ``seed``
    and the scheme's uncertainty ``section`` (JSON data). Not the engine's
    cache key: that is the cache's business, and it may change with it."""
    from fmcc.codegen.fingerprint import file_digest
    return {"fmcc_verify": FORMAT,   # first: the output rule knows a results file by it
            "fmcc": __version__,
            "spec": {"name": loaded.spec.name, "sha256": file_digest(loaded.path)},
            "overrides": list(loaded.overrides),
            "files": [{"path": str(Path(path).resolve()), "sha256": file_digest(path)}
                      for path in loaded.scheme.sources(loaded)],
            "seed": seed, "uncertainty": section}


def _shown(path: str) -> str:
    """A file's path as the user will recognise it: relative to here when below it."""
    with contextlib.suppress(ValueError):
        return str(Path(path).relative_to(Path.cwd()))
    return path


def _quoted(value, limit: int = 60) -> str:
    """A value of the file in a message: JSON (one line, escaped), cut short."""
    text = json.dumps(value, ensure_ascii=True)
    return text if len(text) <= limit else text[:limit] + "…"


def _files_differ(found, wanted) -> list[str]:
    def by_path(files):
        return {f.get("path"): f.get("sha256") for f in files if isinstance(f, dict)} \
            if isinstance(files, list) else {}
    before, now = by_path(found), by_path(wanted)
    said = []
    for path in sorted(set(before) | set(now), key=str):
        kind = "the URDF" if str(path).lower().endswith(".urdf") else "the file"
        name = _shown(str(path))
        if path not in now:
            said.append(f"the spec no longer names {kind} {name}")
        elif path not in before:
            said.append(f"the spec now names {kind} {name}, which the campaign did not")
        elif before[path] != now[path]:
            said.append(f"{kind} {name} changed since the campaign began")
    return said or (["the files the spec names differ"] if found != wanted else [])


def differences(found: dict, wanted: dict) -> list[str]:
    """What differs between a file's header ``found`` and this run's
    ``wanted``, in words, the file's value last ("another seed (7, the
    file's 3)"); empty when they are the same."""
    said = []
    if found.get("fmcc") != wanted["fmcc"]:
        said.append(f"fmcc {_quoted(found.get('fmcc'))} began it, this is fmcc {wanted['fmcc']}")
    spec, began = wanted["spec"], found.get("spec")
    began = began if isinstance(began, dict) else {}
    if began.get("name") != spec["name"]:
        said.append(f"another spec ({spec['name']}, the file's {_quoted(began.get('name'))})")
    elif began.get("sha256") != spec["sha256"]:
        said.append(f"the spec {spec['name']} changed since the campaign began")
    if found.get("overrides") != wanted["overrides"]:
        said.append(f"other --set overrides ({_quoted(wanted['overrides'])}, "
                    f"the file's {_quoted(found.get('overrides'))})")
    if found.get("files") != wanted["files"]:
        said += _files_differ(found.get("files"), wanted["files"])
    if found.get("seed") != wanted["seed"]:
        said.append(f"another seed ({wanted['seed']}, the file's {_quoted(found.get('seed'))})")
    if found.get("uncertainty") != wanted["uncertainty"]:
        mine, theirs = wanted["uncertainty"] or {}, found.get("uncertainty")
        theirs = theirs if isinstance(theirs, dict) else {}
        names = sorted(name for name in set(mine) | set(theirs) if mine.get(name) != theirs.get(name))
        said.append("another uncertainty section" + (f" ({', '.join(map(str, names))} "
                                                      f"{'differs' if len(names) == 1 else 'differ'})" if names else ""))
    others = sorted(set(found) ^ set(wanted), key=str)
    if others:
        said.append(f"another header ({', '.join(_quoted(key, 30) for key in others)})")
    return said


# ---------------------------------------------------------------- lines

def digest(result: dict) -> str:
    """A result's digest: of its JSON as fmcc writes it (without the digest)."""
    return hashlib.sha256(jsonout.dumps(result).encode()).hexdigest()[:DIGEST_DIGITS]


def line_of(result: dict) -> str:
    """A result's line, its digest last (``result`` as :func:`jsonout.finite` left it)."""
    return jsonout.dumps({**result, "digest": digest(result)})


def _no_constant(name: str):
    raise ValueError(f"{name} is not JSON")   # Python's json reads NaN and Infinity; fmcc writes null


def _json(path, number: int, raw: bytes):
    """A line's JSON value, or a located :class:`ResultsError`."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ResultsError(path, number, f"not UTF-8 (byte 0x{raw[error.start]:02x})",
                           error.start + 1) from None
    if not text.strip():
        raise ResultsError(path, number, "an empty line (fmcc writes none)")
    try:
        return json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as error:
        raise ResultsError(path, number, f"not JSON ({error.msg})", error.colno) from None
    except RecursionError:
        raise ResultsError(path, number, "not a results line (nested too deeply)") from None
    except ValueError as error:   # a constant, or an integer of over 4300 digits
        raise ResultsError(path, number, f"not JSON ({str(error).splitlines()[0][:80]})") from None


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _result(path, number: int, value, samples: int) -> dict:
    """Line ``number``'s result checked field by field, its digest last;
    without the digest."""
    def refuse(message):
        raise ResultsError(path, number, message)
    if not isinstance(value, dict):
        kind = {list: "a list", str: "a text", bool: "true or false", type(None): "null"}.get(type(value), "a number")
        refuse(f"a sample's result is a JSON object, not {kind}")
    for key in value:
        if key not in _REQUIRED and key not in _OPTIONAL:
            refuse(f"{_quoted(key, 30)}: not a field of a sample's result")
    for key, what in _REQUIRED.items():
        if key not in value:
            refuse(f"a sample's result without {key!r} ({what})")
    index = value["index"]
    if not isinstance(index, int) or isinstance(index, bool):
        refuse(f"index: a whole number, not {_quoted(index, 30)}")
    if index < 0:
        refuse(f"index: {index} is not a sample's index (0 or more)")
    if index >= samples:
        refuse(f"index: sample {index} is beyond --samples {samples} (resume with --samples "
               f"{index + 1} or more, or this campaign's own)" if samples < MAX_SAMPLES else
               f"index: {index} is beyond the most samples a campaign has ({MAX_SAMPLES})")
    checks, figures = value["checks"], value["figures"]
    if not isinstance(value["passed"], bool):
        refuse(f"passed: true or false, not {_quoted(value['passed'], 30)}")
    if not isinstance(checks, dict) or not all(isinstance(ok, bool) for ok in checks.values()):
        refuse("checks: an object of checks, each true or false")
    if not isinstance(figures, dict) or not all(v is None or _is_number(v) for v in figures.values()):
        refuse("figures: an object of figures, each a number or null")
    if not _is_number(value["wall_s"]) or value["wall_s"] < 0:
        refuse(f"wall_s: seconds, not {_quoted(value['wall_s'], 30)}")
    if not isinstance(value.get("error", ""), str):
        refuse("error: a text")
    if not isinstance(value.get(jsonout.NONFINITE, []), list) or \
            not all(isinstance(p, str) for p in value.get(jsonout.NONFINITE, [])):
        refuse(f"{jsonout.NONFINITE}: a list of JSON pointers")
    result = {key: item for key, item in value.items() if key != "digest"}
    if value["digest"] != digest(result):
        refuse(f"sample {index}'s line was changed since fmcc wrote it (its digest does not match)")
    return result


def _lines(path, handle):
    """(number, bytes without the line end) of each whole line; a last line
    without its end, a kill mid-append, is left out (its sample runs again)."""
    number = 0
    while True:
        raw = handle.readline(MAX_LINE + 1)
        if not raw:
            return
        number += 1
        if raw.endswith(b"\n"):
            yield number, raw[:-1]
            continue
        if len(raw) > MAX_LINE:
            raise ResultsError(path, number, f"a line longer than {MAX_LINE} bytes: not a results line")
        if number == 1:   # the header is written whole, by a rename: never cut
            raise ResultsError(path, 1, "the header has no line end: not a campaign's results file")
        return


def read(path, header: dict, samples: int = MAX_SAMPLES) -> dict[int, dict]:
    """The results of the file at ``path`` by index, checked against this
    run's ``header`` (what differs is said) and ``samples``; every damage a
    :class:`ResultsError` (module docstring). The file is not changed."""
    try:
        # never through a link, never waiting on a FIFO
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as error:
        raise ResultsError(path, None, f"cannot be read ({error.strerror or error})") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise ResultsError(path, None, "not a regular file: not a campaign's results file")
    with open(fd, "rb") as handle:
        lines = _lines(path, handle)
        first = next(lines, None)
        if first is None:
            raise ResultsError(path, 1, "empty: a results file begins with its campaign's header")
        found = _json(path, 1, first[1])
        if not isinstance(found, dict) or "fmcc_verify" not in found:
            raise ResultsError(path, 1, "not a campaign's header (no \"fmcc_verify\")")
        if found["fmcc_verify"] != header["fmcc_verify"]:
            raise ResultsError(path, 1, f"a results file of format {_quoted(found['fmcc_verify'], 20)}; this "
                               f"fmcc reads format {header['fmcc_verify']}: another --results path")
        said = differences(found, header)
        if said:
            raise ResultsError(path, 1, f"is another campaign's: {'; '.join(said)}; another --results path")
        done: dict[int, dict] = {}
        where: dict[int, int] = {}
        for number, raw in lines:
            result = _result(path, number, _json(path, number, raw), samples)
            index = result["index"]
            if index in done and done[index] != result:
                raise ResultsError(path, number, f"sample {index} again, with other results than on "
                                   f"line {where[index]}")
            done[index], where[index] = result, number
    return done


# ---------------------------------------------------------------- the file

@contextlib.contextmanager
def locked(path):
    """Hold ``path``'s lock (issue 13's, fmcc.codegen.write: ``.fmcc-KEY.lock``
    beside it), or refuse at once: another campaign is writing it."""
    from fmcc.codegen.write import Slot, locked_target   # one lock for every file fmcc writes
    held = contextlib.ExitStack()
    try:
        held.enter_context(locked_target(Path(path)))
    except OutputError:
        raise Refused(f"another fmcc verify is writing {path} (it holds {Slot(Path(path)).lock}): "
                      "wait for it to finish, or name another --results") from None
    except OSError as error:
        raise OutputError(f"--results {path}: cannot lock it ({error.strerror or error})") from None
    with held:
        yield


class ResultsFile:
    """The campaign's results, one JSON line per sample after a header."""

    def __init__(self, path: Path, header: dict, resume: bool, samples: int = MAX_SAMPLES):
        """Reads and checks the file (:func:`read`); nothing is written
        before :meth:`start`. Take :func:`locked` first: :meth:`open`."""
        self.path = Path(path)
        self.header = header
        self.done: dict[int, dict] = {}
        if os.path.lexists(self.path):
            if not resume:
                raise Refused(f"{self.path} holds a campaign already: --resume to continue it, "
                              "or another --results path")
            self.done = read(self.path, header, samples)

    @classmethod
    @contextlib.contextmanager
    def open(cls, path: Path, header: dict, resume: bool, samples: int = MAX_SAMPLES):
        """The file, locked from before it is read until the block ends."""
        with locked(path):
            yield cls(path, header, resume, samples)

    def start(self) -> None:
        """The header and the whole lines read (a cut last line dropped),
        atomically by the output rule (fmcc.outputs: an exclusive scratch
        file of a random name, never a fixed one a link could be planted at)."""
        lines = [jsonout.dumps(self.header)] + [line_of(self.done[index]) for index in sorted(self.done)]
        write_text("--results", self.path, "results", "\n".join(lines) + "\n")

    def append(self, results: Iterable[dict]) -> None:
        # never through a link planted since the rewrite
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_NOFOLLOW | os.O_CLOEXEC)
        with open(fd, "a", encoding="utf-8") as handle:
            for result in results:
                # as a resumed campaign will read it back: non-finite figures null
                clean = jsonout.finite(result)
                self.done[clean["index"]] = clean
                handle.write(line_of(clean) + "\n")
            handle.flush()
            os.fsync(handle.fileno())
