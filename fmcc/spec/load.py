"""Load a spec: YAML file → located data → ``--set`` overrides → pydantic models.

Every mistake comes back as a :class:`~fmcc.errors.SpecError` bound to the
node it concerns, located through the document's marks; pydantic's ``loc``
tuples are walked against the data to find that node.
"""

from __future__ import annotations

import copy
import difflib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import get_args

import pydantic

from fmcc.errors import Location, SpecError, SpecErrors, SpecPath, shorten
from fmcc.spec.yamlload import LocatedDocument, YAMLSyntaxError, read_yaml, read_yaml_text


@dataclass(frozen=True)
class LoadedSpec:
    """The validated models, the document they came from (for locating
    errors found in later stages) and the scheme that reads them
    (:class:`fmcc.scheme.Scheme`)."""
    spec: pydantic.BaseModel
    document: LocatedDocument
    scheme: object
    #: the file and the ``--set`` overrides it was read with (the key of
    #: ``fmcc simulate``'s cache, :mod:`fmcc.engine`)
    path: Path | None = None
    overrides: tuple[str, ...] = ()

    def locate(self, error: SpecError | SpecErrors) -> SpecError | SpecErrors:
        """``error`` located; several errors each located, in file order."""
        if isinstance(error, SpecErrors):
            located = [locate(e, self.document) for e in error.errors]
            located.sort(key=lambda e: (e.location.line, e.location.column))
            return SpecErrors(located)
        return locate(error, self.document)


def locate(error: SpecError, document: LocatedDocument) -> SpecError:
    """Attach a location to ``error`` from the document's marks."""
    if error.location is not None:
        return error
    where = document.locate(error.path, prefer_key=error.at_key)
    # a written-out node's error names the declaration it was written from
    path = document.shown(error.path)
    style = None if error.at_key else document.scalar_styles.get(path)
    quote = 1 if style in ("'", '"') else 0
    # a column within written-out text (an alias's) is not one in the file
    offset = error.column_offset if path == error.path else 0
    quote = quote if path == error.path else 0
    if offset or quote:
        where = Location(where.file, where.line, where.column + quote + offset)
    if error.source is not None:
        # one line, located in the file at fault, naming the other place too
        if error.source_first:
            return SpecError(path, f"{error.message} (the spec's field is at {where})",
                             location=error.source)
        return SpecError(path, f"{error.message} (in {error.source})", location=where)
    return SpecError(path, error.message, location=where)


#: one step of a ``--set`` path after its first name: ``[2]``, ``.2`` or ``.name``
_PATH_STEP = re.compile(r"\[(?P<bracket>[0-9]+)\]|\.(?P<index>[0-9]+)(?![A-Za-z0-9_])"
                        r"|\.(?P<name>[A-Za-z_][A-Za-z0-9_]*)")
_PATH_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _override_path(key: str) -> SpecPath:
    """``functions[1].reference`` → ("functions", 1, "reference"); anything
    else (an unclosed ``[``, an empty step) is refused at its column."""
    def malformed(column: int) -> SpecError:
        return SpecError((), f"--set: malformed path {shorten(key)!r} at character {column + 1} "
                         "(write NAME, NAME.NAME, NAME[INDEX] or NAME.INDEX)",
                         location=Location("--set", 1, column + 1))
    first = _PATH_NAME.match(key)
    if first is None:
        raise malformed(0)
    path: list[str | int] = [first.group()]
    pos = first.end()
    while pos < len(key):
        step = _PATH_STEP.match(key, pos)
        if step is None:
            raise malformed(pos)
        path.append(step["name"] if step["name"] else int(step["bracket"] or step["index"]))
        pos = step.end()
    return tuple(path)


def parse_override(text: str) -> tuple[SpecPath, object]:
    """``observers.disturbance.enabled=false`` → (path, value).

    The value is read as one YAML scalar by the spec's own reader (safely,
    with its limits), so ``false``, ``3.5`` and ``"x_A - x_B"`` mean what they
    would in the file; text that is not YAML is taken as a string.
    ``functions[1].reference`` and ``functions.1.reference`` both index a list."""
    if "=" not in text:
        raise SpecError((), f"--set expects PATH=VALUE, got {shorten(text)!r}",
                        location=Location("--set", 1, 1))
    key, _, raw = text.partition("=")
    path = _override_path(key)
    try:
        value = read_yaml_text(raw, "--set", allow_empty=True).data if raw.strip() else ""
    except YAMLSyntaxError:
        value = raw
    except SpecError as error:
        raise SpecError(path, f"--set: {error.message}", location=Location("--set", 1, 1)) from None
    if isinstance(value, (dict, list)) or (value is not None and not isinstance(value, (str, int, float, bool))):
        raise SpecError(tuple(path), "--set takes a single value", location=Location("--set", 1, 1))
    return tuple(path), value


def override_location(text: str) -> Location:
    """Where an error in the value of ``--set text`` is reported: the
    argument itself, shortened (a 100 kB value is not echoed back)."""
    return Location(f"--set {shorten(text)}", 1, 1)


def apply_override(document: LocatedDocument, text: str) -> LocatedDocument:
    """Return a document with one field replaced (or added) as ``--set`` says."""
    path, value = parse_override(text)
    data = copy.deepcopy(document.data)
    node = data
    for i, part in enumerate(path[:-1]):
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            if isinstance(node, dict) and isinstance(part, str):
                node[part] = {}
                node = node[part]
                continue
            raise SpecError(path[:i + 1], "--set: no such field in the spec",
                            location=override_location(text)) from None
    last = path[-1]
    if isinstance(node, list) and isinstance(last, int) and last < len(node):
        node[last] = value
    elif isinstance(node, dict) and isinstance(last, str):
        node[last] = value
    else:
        raise SpecError(path, "--set: no such field in the spec",
                        location=override_location(text))
    marks = dict(document.marks)
    for key in [k for k in marks if k[:len(path)] == path]:
        del marks[key]
    marks[path] = override_location(text)
    return LocatedDocument(document.file, data, marks, document.key_marks, {})


def _node_at(data: object, path: SpecPath) -> object:
    for part in path:
        data = data[part]
    return data


def _walk_loc(data: object, loc: tuple) -> tuple[SpecPath, str | None]:
    """Map a pydantic ``loc`` onto a path that exists in ``data``.

    Union and discriminator members (``'grasping'``, ``'float'``) appear in
    ``loc`` but not in the data; they are skipped. Returns the path and, if
    the walk ended at a key the data lacks, that key."""
    path: list[str | int] = []
    node = data
    for i, part in enumerate(loc):
        if isinstance(node, dict):
            if part in node:
                path.append(part)
                node = node[part]
            elif part == node.get("kind") or (i + 1 < len(loc) and loc[i + 1] in node):
                # a discriminator's tag (a function's gains form, "gains" or
                # "bandwidth"), seen by the next part being a key here
                continue
            else:
                return tuple(path), str(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            path.append(part)
            node = node[part]
        else:
            break
    return tuple(path), None


def _message(err: dict, missing_key: str | None, allowed: list[str], meant: str | None) -> str:
    kind = err["type"]
    if kind == "missing":
        return f"missing required field '{missing_key}'"
    if kind == "extra_forbidden":
        if meant:
            return f"unknown key '{shorten(err['loc'][-1])}' (did you mean '{meant}'?)"
        hint = f" (allowed here: {', '.join(allowed)})" if allowed else ""
        return f"unknown key '{shorten(err['loc'][-1])}'{hint}"
    if kind == "union_tag_invalid":
        ctx = err.get("ctx", {})
        return f"unknown kind {ctx.get('tag')!r}; expected one of {ctx.get('expected_tags')}"
    if kind == "literal_error" and err["loc"] and err["loc"][-1] == "fmcc":
        return "unsupported spec version: expected 'fmcc: 1'"
    text = err["msg"].removeprefix("Value error, ")
    return text[:1].lower() + text[1:]


def _models_in(annotation) -> list[type[pydantic.BaseModel]]:
    """The pydantic models an annotation can hold (through lists, dicts, unions)."""
    if isinstance(annotation, type) and issubclass(annotation, pydantic.BaseModel):
        return [annotation]
    found = []
    for arg in get_args(annotation):
        found.extend(_models_in(arg))
    return found


def _allowed_keys(loc: tuple, model: type[pydantic.BaseModel]) -> list[str]:
    """Field names of the model that owns the key at ``loc`` (for the hint)."""
    models: list[type[pydantic.BaseModel]] = [model]
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        fields = [m.model_fields[part] for m in models if part in m.model_fields]
        if fields:
            models = [m for f in fields for m in _models_in(f.annotation)]
            continue
        tagged = [m for m in models
                  if "kind" in m.model_fields and part in get_args(m.model_fields["kind"].annotation)]
        if tagged:
            models = tagged
        # otherwise ``part`` is a dict key (a user's name): the value type stays
    return sorted(models[0].model_fields) if len(models) == 1 else []


def _misspellings(found: list[tuple[dict, SpecPath, str | None]]) -> dict[SpecPath, str]:
    """Unknown keys that are a missing field of the same mapping, misspelt:
    pydantic reports such a key twice (unknown key, missing field); we report
    it once, as the unknown key with the field it probably meant."""
    missing = [(path, key) for err, path, key in found if err["type"] == "missing"]
    meant = {}
    for err, path, _ in found:
        if err["type"] == "extra_forbidden" and path:
            wanted = [key for parent, key in missing if parent == path[:-1]]
            close = difflib.get_close_matches(str(path[-1]), wanted, n=1, cutoff=0.6)
            if close:
                meant[path] = close[0]
    return meant


def validate(document: LocatedDocument, model: type[pydantic.BaseModel]) -> pydantic.BaseModel:
    """Validate located data into ``model``, every mistake located."""
    try:
        return model.model_validate(document.data)
    except pydantic.ValidationError as exc:
        found = []
        for err in exc.errors(include_url=False):
            path, missing = _walk_loc(document.data, err["loc"])
            node = _node_at(document.data, path)
            if err["type"] in ("union_tag_invalid", "union_tag_not_found") \
                    and isinstance(node, dict) and "kind" in node:
                path = path + ("kind",)
            found.append((err, path, missing))
        meant = _misspellings(found)
        explained = {(path[:-1], field) for path, field in meant.items()}
        errors: list[SpecError] = []
        seen: set[SpecPath] = set()
        for err, path, missing in found:
            key = path + ((missing,) if missing else ())
            if key in seen or (err["type"] == "missing" and (path, missing) in explained):
                continue
            seen.add(key)
            if err["type"] == "extra_forbidden":
                # an unknown key is reported at the key itself
                message = _message(err, missing, _allowed_keys(err["loc"], model), meant.get(path))
                errors.append(SpecError(path, message, location=document.locate(path, prefer_key=True)))
            else:
                # a missing field at its parent mapping, anything else at its node
                errors.append(locate(SpecError(path, _message(err, missing, [], None)), document))
        errors.sort(key=lambda e: (e.location.line, e.location.column))
        raise SpecErrors(errors) from None


def read_document(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> LocatedDocument:
    """Read one spec file and apply the ``--set`` overrides to it."""
    document = read_yaml(path)
    if not isinstance(document.data, dict):
        raise SpecError((), "a spec is a mapping of fields (fmcc, name, motors, …)",
                        location=document.locate(()))
    for text in overrides:
        document = apply_override(document, text)
    return document


def load(path: str | Path, overrides: list[str] | tuple[str, ...], scheme_of) -> LoadedSpec:
    """Read, override and validate one spec file against the model of the
    scheme ``scheme_of(document)`` names: the file is read once, here.
    ``scheme_of`` is the caller's, so that loading imports no scheme: the
    registry's (:func:`fmcc.schemes.load`) reads the ``scheme`` key, a
    scheme's own entry point answers itself."""
    document = read_document(path, overrides)
    scheme = scheme_of(document)
    spec, document = scheme.expand(validate(document, scheme.spec_model), document)
    return LoadedSpec(spec, document, scheme, Path(path), tuple(overrides))
