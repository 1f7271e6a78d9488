"""Error classes.

Two families, kept apart on purpose (as Drake keeps DRAKE_DEMAND apart from
input checks):

* :class:`SpecError` — the user's input is wrong. It carries the spec path of
  the offending node (a tuple such as ``("functions", 1, "mode")``) and, once
  located, the file, line and column. The command line prints it as
  ``FILE:LINE:COL: PATH: message`` and exits with 2.
* :class:`VerificationError` — the spec is valid but a verification fails (a
  priority fallback that finds no room, a harness that fails). Exit 1.

Beside them, :class:`EngineError` and its :class:`BuildError`: generated C
could not be built or run on this machine (no compiler, a failed ``make``).
That is neither the spec's fault nor a failed verification, and the command
line reports it as a usage error: exit 2, one line.

Anything else is a bug in fmcc itself and keeps its traceback.
"""

from __future__ import annotations

from dataclasses import dataclass

SpecPath = tuple[str | int, ...]


#: the most characters of the user's own text an error message quotes: a
#: 100 kB ``--set`` argument or expression is not echoed back whole
QUOTE_LIMIT = 60


def shorten(text: object, limit: int = QUOTE_LIMIT) -> str:
    """``text``, or its first characters and an ellipsis when it is longer
    than ``limit`` (for quoting the user's input in a message)."""
    text = str(text)
    return text if len(text) <= limit else text[:limit - 1] + "…"


def excerpt(text: str, column: int, limit: int = QUOTE_LIMIT) -> str:
    """At most ``limit`` characters of ``text`` around ``column`` (0-based),
    an ellipsis where it was cut: the part of a long expression that an
    error points at, which the message's column locates."""
    if len(text) <= limit:
        return text
    start = max(0, min(column - limit // 2, len(text) - limit))
    stop = start + limit
    head, tail = ("…", 1) if start > 0 else ("", 0)
    end, cut = ("…", 1) if stop < len(text) else ("", 0)
    return head + text[start + tail:stop - cut] + end


def format_path(path: SpecPath) -> str:
    """Render ``("functions", 1, "mode")`` as ``functions[1].mode``; a
    key longer than :data:`QUOTE_LIMIT` (the user's, unknown) shortened."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{shorten(part)}" if text else shorten(part)
    return text or "<root>"


def did_you_mean(name: str, names) -> str:
    """`` (did you mean 'x_B'?)`` for the closest of ``names``, or ""."""
    import difflib
    close = difflib.get_close_matches(name, sorted(names), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


@dataclass(frozen=True)
class Location:
    """A position in a spec file; line and column are 1-based."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


class SpecError(ValueError):
    """An invalid spec: one message bound to one node of the spec.

    ``column_offset`` moves the reported column right of the node's start, so
    that an error inside an expression string points at the offending token;
    ``at_key`` locates the error at a mapping entry's key instead of its value
    (an unknown name used as a key). ``source`` is a place in another file
    the spec refers to (a URDF): with ``source_first`` the error is located
    there and the message names the spec's node too (the mistake is in that
    file), else the other way round (the spec asked for what the file lacks).
    """

    def __init__(self, path: SpecPath, message: str, *, column_offset: int = 0,
                 location: Location | None = None, at_key: bool = False,
                 source: Location | None = None, source_first: bool = True):
        super().__init__(message)
        self.at_key = at_key
        self.path = tuple(path)
        self.message = message
        self.column_offset = column_offset
        self.location = location
        self.source = source
        self.source_first = source_first

    def __str__(self) -> str:
        where = f"{self.location}: " if self.location else ""
        return f"{where}{format_path(self.path)}: {self.message}"


class SpecErrors(ValueError):
    """Several independent mistakes found in one pass (pydantic reports all)."""

    def __init__(self, errors: list[SpecError]):
        super().__init__("\n".join(str(e) for e in errors))
        self.errors = errors


class Collector:
    """Gathers the errors of independent checks, so that one run reports
    every mistake of a spec rather than the first (pydantic does the same
    for the shapes and types). A check whose input an earlier failed check
    would have produced is not run: call :meth:`raise_any` before it."""

    def __init__(self) -> None:
        self.errors: list[SpecError] = []

    def attempt(self, check, *args, **kwargs):
        """``check(*args, **kwargs)``, or None when it raised (the error is kept)."""
        try:
            return check(*args, **kwargs)
        except SpecErrors as errors:
            self.errors.extend(errors.errors)
        except SpecError as error:
            self.errors.append(error)
        return None

    def raise_any(self) -> None:
        """Raise what was gathered: one error as itself, several as :class:`SpecErrors`."""
        if len(self.errors) == 1:
            raise self.errors[0]
        if self.errors:
            raise SpecErrors(list(self.errors))


class VerificationError(RuntimeError):
    """The spec is valid but a verification fails (exit code 1)."""


class Refused(Exception):
    """A command that does not apply to this spec (exit 2, one line): a
    usage error, not a mistake in the spec."""


class LogError(ValueError):
    """A log that cannot be read for its spec (fmcc.logs): one line located
    in the log, ``LOG:LINE:COL: message``, exit 2."""

    def __init__(self, where: str, message: str):
        super().__init__(f"{where}: {message}")


class OutputError(ValueError):
    """The output cannot be written (usage error, exit 2)."""


class EngineError(RuntimeError):
    """Generated C could not be built or run here (no compiler, an
    unwritable cache, a harness that crashed): the machine or fmcc, not the
    spec; exit 2, one line."""


class BuildError(EngineError):
    """``make`` or a compiler failed on a generated directory (fmcc.build,
    the one runner): ``DIR: make TARGET failed: <first error line>``, one
    line; the tool's whole output is kept in ``output``."""

    def __init__(self, directory, what: str, line: str, output: str = ""):
        super().__init__(f"{directory}: {what} failed: {line}")
        self.directory = str(directory)
        self.what = what
        self.line = line
        self.output = output
