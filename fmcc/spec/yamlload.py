"""Safe YAML reading into plain data plus a table of node positions.

PyYAML's *composer* builds a node tree that keeps a mark (line, column) on
every node without constructing any object; we walk that tree ourselves so
that nothing in a spec can build a Python object. Limits guard against hostile
input: file size (counted while reading, as a device such as ``/dev/zero``
reports a size of 0), nesting depth (also after alias expansion), number of
aliases, aliases inside the node they name (a cycle) and number of nodes
after alias expansion (an "alias bomb" expands exponentially).

Plain scalars resolve as YAML 1.1 does (PyYAML's safe resolver), except that
numbers YAML 1.2 reads as floats and YAML 1.1 as strings (``1e-4``, ``-.5``,
``1.0e5``) are floats here too, as a reader of the file expects.
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from fmcc.errors import Location, SpecError, SpecPath, shorten

MAX_FILE_BYTES = 1_000_000
MAX_DEPTH = 32
MAX_ALIASES = 64
MAX_NODES = 50_000

_STANDARD_TAGS = {
    "tag:yaml.org,2002:str", "tag:yaml.org,2002:int", "tag:yaml.org,2002:float",
    "tag:yaml.org,2002:bool", "tag:yaml.org,2002:null",
    "tag:yaml.org,2002:map", "tag:yaml.org,2002:seq",
}


@dataclass(frozen=True)
class LocatedDocument:
    """A spec's data (dicts, lists, scalars) and where each node came from.

    ``marks`` maps a spec path to the location of that node; ``key_marks``
    maps a mapping entry's path to the location of its key, which is where an
    "unknown key" error belongs.
    """

    file: str
    data: object
    marks: dict[SpecPath, Location] = field(repr=False)
    key_marks: dict[SpecPath, Location] = field(repr=False)
    scalar_styles: dict[SpecPath, str | None] = field(repr=False, default_factory=dict)
    #: paths of what the spec declares in short and the scheme wrote out (a
    #: bilateral pair's functions): the written-out node's path → the
    #: declaration's, where its errors are located and which they name
    aliases: dict[SpecPath, SpecPath] = field(repr=False, default_factory=dict)

    def shown(self, path: SpecPath) -> SpecPath:
        """``path`` as the spec's file has it: through the longest alias of a
        prefix of it, if any."""
        path = tuple(path)
        for cut in range(len(path), 0, -1):
            if path[:cut] in self.aliases:
                return self.aliases[path[:cut]] + path[cut:]
        return path

    def locate(self, path: SpecPath, *, prefer_key: bool = False) -> Location:
        """The location of the deepest existing node along ``path``."""
        path = self.shown(path)
        for cut in range(len(path), -1, -1):
            prefix = path[:cut]
            if prefer_key and cut == len(path) and prefix in self.key_marks:
                return self.key_marks[prefix]
            if prefix in self.marks:
                return self.marks[prefix]
        return Location(self.file, 1, 1)


#: YAML 1.2 (core schema) floats that YAML 1.1 reads as strings: an exponent
#: without a dot or without a sign (``1e-4``, ``1.0e5``), a sign before a
#: leading dot (``-.5``). Checked after PyYAML's own resolvers, so it only
#: adds floats.
_YAML12_FLOAT = re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+\.[0-9]*|[0-9]+(?:\.[0-9]*)?[eE][-+]?[0-9]+"
                           r"|\.[0-9]+[eE][-+]?[0-9]+)$")


class _GuardedLoader(yaml.SafeLoader):
    """SafeLoader whose composer counts aliases and nesting depth, and whose
    resolver reads YAML 1.2 floats as floats."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._aliases = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                mark = self.peek_event().start_mark
                raise _LimitError(mark, f"more than {MAX_ALIASES} YAML aliases")
        self._depth += 1
        if self._depth > MAX_DEPTH:
            mark = self.peek_event().start_mark
            raise _LimitError(mark, f"nesting deeper than {MAX_DEPTH} levels")
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


_GuardedLoader.yaml_implicit_resolvers = {
    first: list(resolvers) for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_GuardedLoader.add_implicit_resolver("tag:yaml.org,2002:float", _YAML12_FLOAT, list("-+.0123456789"))


def is_yaml_number(text: str) -> bool:
    """Whether a plain YAML scalar ``text`` would be read as a number here
    (so that a string holding it must have been quoted)."""
    tag = _scalar_constructor.resolve(yaml.ScalarNode, text, (True, False))
    return tag in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")


class YAMLSyntaxError(SpecError):
    """Text that is not YAML (a --set value may then be read as plain text)."""


class _LimitError(Exception):
    def __init__(self, mark, message):
        super().__init__(message)
        self.mark = mark
        self.message = message


def _location(file: str, mark) -> Location:
    return Location(file, mark.line + 1, mark.column + 1)


def _offset_location(file: str, text: str, offset: int) -> Location:
    """The line and column of character ``offset`` of ``text``."""
    before = text[:offset]
    return Location(file, before.count("\n") + 1, offset - (before.rfind("\n") + 1) + 1)


def read_yaml_text(text: str, file: str, *, allow_empty: bool = False) -> LocatedDocument:
    """Parse ``text`` (the contents of ``file``) into a located document
    (whose data is None for an empty text if ``allow_empty``)."""
    if len(text.encode("utf-8", errors="replace")) > MAX_FILE_BYTES:
        raise SpecError((), f"file is larger than {MAX_FILE_BYTES} bytes",
                        location=Location(file, 1, 1))
    try:
        # the reader checks every character when the loader is made
        loader = _GuardedLoader(text)
    except yaml.reader.ReaderError as exc:
        raise SpecError((), f"character {exc.character:#06x} is not allowed in YAML",
                        location=_offset_location(file, text, exc.position)) from None
    try:
        root = loader.get_single_node()
    except yaml.reader.ReaderError as exc:
        raise SpecError((), f"character {exc.character:#06x} is not allowed in YAML",
                        location=_offset_location(file, text, exc.position)) from None
    except _LimitError as exc:
        raise SpecError((), exc.message, location=_location(file, exc.mark)) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = _location(file, mark) if mark else Location(file, 1, 1)
        problem = exc.problem or exc.context or "invalid YAML"
        raise YAMLSyntaxError((), f"YAML syntax error: {problem}", location=where) from None
    except yaml.YAMLError as exc:
        raise SpecError((), f"YAML error: {exc}", location=Location(file, 1, 1)) from None
    finally:
        loader.dispose()
    if root is None:
        if allow_empty:
            return LocatedDocument(file, None, {}, {})
        raise SpecError((), "the file is empty", location=Location(file, 1, 1))
    marks: dict[SpecPath, Location] = {}
    key_marks: dict[SpecPath, Location] = {}
    styles: dict[SpecPath, str | None] = {}
    counter = [0]
    data = _convert(root, (), file, marks, key_marks, styles, counter, ())
    return LocatedDocument(file, data, marks, key_marks, styles)


@dataclass(frozen=True)
class SpecBytes:
    """A spec file's bytes as this process read them (:func:`spec_bytes`).
    ``regular``: it is a regular file, which can be read again and has a
    place (a FIFO, ``<(...)`` or a device has neither)."""
    path: str
    data: bytes
    regular: bool


#: path string → (the file's identity when read, what reading it gave: its
#: bytes, or the located error)
_READ: dict[str, tuple[tuple | None, SpecBytes | SpecError]] = {}


def _identity(name: str) -> tuple | None:
    """What tells a regular file's bytes apart without reading them (device,
    inode, size, modification and change times), or None for anything else:
    a pipe, a device, a missing file. A pipe's times change as it is
    written, and it cannot be read again: its first read stands."""
    try:
        status = os.stat(name)
    except OSError:
        return None
    if not stat.S_ISREG(status.st_mode):
        return None
    return (status.st_dev, status.st_ino, status.st_size, status.st_mtime_ns, status.st_ctime_ns)


def spec_bytes(path: str | Path) -> SpecBytes:
    """The bytes of the spec file at ``path``, read once and memoised by the
    path string: the cache key of ``fmcc simulate`` (:mod:`fmcc.engine`),
    the loader and every later stage see the same bytes, and a FIFO or
    ``<(...)`` is read once, not once a stage (the second reader of a pipe
    waits for ever). A regular file is read again when it changed (its
    :func:`_identity`): a program that loads, edits and loads again gets
    the edit. The loader's limits hold: at most :data:`MAX_FILE_BYTES`,
    counted while reading (``/dev/zero`` says its size is 0), and not a
    directory. A failure is a located :class:`SpecError`, memoised as
    well. :func:`forget_spec_bytes` starts afresh (each command of
    :func:`fmcc.cli.main` is a run of its own)."""
    name = str(Path(path))
    identity = _identity(name)
    if name not in _READ or (identity is not None and _READ[name][0] != identity):
        try:
            found: SpecBytes | SpecError = _read_spec(name)
        except SpecError as error:
            found = error
        _READ[name] = (identity, found)
    found = _READ[name][1]
    if isinstance(found, SpecError):
        raise found
    return found


def forget_spec_bytes() -> None:
    """Forget every spec file read (:func:`spec_bytes`): the next read of a
    path reads the file again."""
    _READ.clear()


def _read_spec(name: str) -> SpecBytes:
    def refused(message: str) -> SpecError:
        return SpecError((), message, location=Location(name, 1, 1))
    try:
        # blocking, as any reader of a FIFO: the writer of <(...) is there
        with open(name, "rb") as stream:
            status = os.fstat(stream.fileno())
            regular = stat.S_ISREG(status.st_mode)
            if regular and status.st_size > MAX_FILE_BYTES:
                raise refused(f"file is larger than {MAX_FILE_BYTES} bytes")
            # st_size is 0 for a device or a pipe: the limit holds while reading
            raw = stream.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise refused(f"cannot read the file: {exc.strerror}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise refused(f"file is larger than {MAX_FILE_BYTES} bytes")
    return SpecBytes(name, raw, regular)


def read_yaml(path: str | Path) -> LocatedDocument:
    """Read (once a process: :func:`spec_bytes`) and parse a spec file;
    errors are :class:`SpecError` with a location."""
    name = str(Path(path))
    raw = spec_bytes(name).data
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError((), f"the file is not UTF-8 ({exc.reason})",
                        location=Location(name, 1, 1)) from None
    return read_yaml_text(text, name)


_scalar_constructor = _GuardedLoader("")


def _split_expression(node, path, file) -> None:
    """Refuse a flow collection (``{…}``, ``[…]``) in which an unquoted
    expression was cut at its commas: a plain scalar with unbalanced
    parentheses, such as ``min(max(t - 0.5`` of ``{move: min(max(t - 0.5, 0), 1)}``,
    can only be the piece of one (the pieces would otherwise come back as
    odd keys, ``duplicate key '0)'``)."""
    if isinstance(node, yaml.MappingNode):
        entries = [(key, key) for key, _ in node.value] + [(key, value) for key, value in node.value]
        entries.sort(key=lambda entry: entry[1].start_mark.index)
    else:
        entries = [(None, item) for item in node.value]
    for i, (key, scalar) in enumerate(entries):
        if not isinstance(scalar, yaml.ScalarNode) or scalar.style is not None \
                or scalar.value.count("(") == scalar.value.count(")"):
            continue
        where = path + ((str(key.value),) if key is not None else (i,))
        brackets = "{…}" if isinstance(node, yaml.MappingNode) else "[…]"
        raise SpecError(where, f"'{scalar.value}' is a piece of an unquoted expression cut at a "
                        f"comma: inside {brackets} a comma separates entries; quote the "
                        "expression (\"min(max(t, 0), 1)\") or write the entry on a line of its own",
                        location=_location(file, scalar.start_mark))


def _convert(node, path, file, marks, key_marks, styles, counter, open_nodes):
    """Plain data of ``node`` at ``path``; ``open_nodes`` are the collections
    being converted around it (an alias to one of them is a cycle)."""
    counter[0] += 1
    if counter[0] > MAX_NODES:
        raise SpecError(path, f"more than {MAX_NODES} nodes after alias expansion",
                        location=_location(file, node.start_mark))
    if any(node is other for other in open_nodes):
        raise SpecError(path, "a YAML alias refers to a node that contains it (a cycle)",
                        location=_location(file, node.start_mark))
    if len(open_nodes) >= MAX_DEPTH:
        raise SpecError(path, f"nesting deeper than {MAX_DEPTH} levels after alias expansion",
                        location=_location(file, node.start_mark))
    marks[path] = _location(file, node.start_mark)
    if node.tag not in _STANDARD_TAGS:
        raise SpecError(path, f"YAML tag '{node.tag}' is not allowed: specs hold "
                        "plain mappings, lists, numbers and strings",
                        location=_location(file, node.start_mark))
    if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)) and node.flow_style:
        _split_expression(node, path, file)
    if isinstance(node, yaml.MappingNode):
        result: dict[str, object] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag not in _STANDARD_TAGS:
                raise SpecError(path, "mapping keys must be plain names",
                                location=_location(file, key_node.start_mark))
            key = str(_scalar_constructor.construct_object(key_node))
            if key in result:
                raise SpecError(path + (key,), f"duplicate key '{shorten(key)}'",
                                location=_location(file, key_node.start_mark))
            key_marks[path + (key,)] = _location(file, key_node.start_mark)
            result[key] = _convert(value_node, path + (key,), file, marks,
                                   key_marks, styles, counter, open_nodes + (node,))
        return result
    if isinstance(node, yaml.SequenceNode):
        return [_convert(item, path + (i,), file, marks, key_marks, styles, counter,
                         open_nodes + (node,))
                for i, item in enumerate(node.value)]
    styles[path] = node.style
    try:
        return _scalar_constructor.construct_object(node)
    except (yaml.YAMLError, ValueError) as exc:
        raise SpecError(path, f"invalid scalar: {exc}",
                        location=_location(file, node.start_mark)) from None
