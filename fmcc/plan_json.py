"""A figure plan as JSON: the data of a cache entry that ``fmcc simulate``
loads back (:mod:`fmcc.engine`), written and read without pickle.

A pickle is a program: loading a planted one runs what it names. This codec
reads only data. It writes the values a plan is made of (frozen dataclasses,
tuples, numbers, strings, ``Fraction``, NumPy arrays and scalars, enums) as
JSON, tagging what JSON has no form for with a key that starts with ``$``:

======================= ==============================================
value                   JSON
======================= ==============================================
None, bool, int, str    themselves
float                   itself; NaN and ±inf as ``{"$float": "nan"}``
tuple                   an array
list, dict              ``{"$list": [...]}``, ``{"$dict": [[k, v], ...]}``
Fraction                ``{"$fraction": [numerator, denominator]}``
NumPy array             ``{"$array": [dtype, shape, flat values]}``
NumPy scalar            ``{"$scalar": [dtype, value]}``
enum member             ``{"$enum": [class name, member name]}``
dataclass               ``{"$type": class name, "fields": {...}}``
======================= ==============================================

Reading constructs only the classes of an explicit allow-list (a
:class:`Codec`'s ``types``, given by the code that owns the plan, never by
the data): a class name the data gives is looked up there, and nothing it
names is imported or called. A NumPy dtype must be a bool, integer or
floating one. Anything else, a missing or an unknown field included, is a
:class:`PlanDecodeError`.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import re
from fractions import Fraction
from typing import Iterable

#: the NumPy dtype kinds an array or a scalar may have: bool, integers, floats
_DTYPE_KINDS = "biuf"
#: their names as ``dtype.str`` writes them
_DTYPE_NAME = re.compile(r"[<>|=][biuf][1-9][0-9]?")


class PlanDecodeError(ValueError):
    """Data that is not a plan this codec wrote (damaged, or foreign)."""


#: what building a value of wrong data can raise (a Fraction of zero, an
#: array of the wrong size, a field's own check)
_CONSTRUCTION_ERRORS = (TypeError, ValueError, ArithmeticError, LookupError, AttributeError)


def _is_numpy(value) -> bool:
    # without importing NumPy where no value is one
    return type(value).__module__ == "numpy"


class Codec:
    """Encoder and decoder of values built from ``types`` (dataclasses and
    enums, by their class names, which must be distinct)."""

    def __init__(self, types: Iterable[type]):
        self.types: dict[str, type] = {}
        for kind in types:
            if not (dataclasses.is_dataclass(kind) or issubclass(kind, enum.Enum)):
                raise TypeError(f"{kind!r} is neither a dataclass nor an enum")
            if dataclasses.is_dataclass(kind) and not all(f.init for f in dataclasses.fields(kind)):
                raise TypeError(f"{kind.__name__} has a field its constructor does not take")
            if self.types.setdefault(kind.__name__, kind) is not kind:
                raise TypeError(f"two classes named {kind.__name__}")

    # ------------------------------------------------------------ encode

    def encode(self, value):
        """The JSON data of ``value`` (TypeError: a value of a type the
        codec does not know, which is fmcc's mistake, not the user's)."""
        kind = type(value)
        if value is None or kind in (bool, int, str):
            return value
        if kind is float:
            return value if math.isfinite(value) else {"$float": repr(value)}
        if kind is tuple:
            return [self.encode(item) for item in value]
        if kind is list:
            return {"$list": [self.encode(item) for item in value]}
        if kind is dict:
            return {"$dict": [[self.encode(k), self.encode(v)] for k, v in value.items()]}
        if kind is Fraction:
            return {"$fraction": [value.numerator, value.denominator]}
        if self.types.get(kind.__name__) is kind:
            if isinstance(value, enum.Enum):
                return {"$enum": [kind.__name__, value.name]}
            return {"$type": kind.__name__,
                    "fields": {f.name: self.encode(getattr(value, f.name)) for f in dataclasses.fields(value)}}
        if _is_numpy(value) and value.dtype.kind in _DTYPE_KINDS:
            if kind.__name__ == "ndarray":
                return {"$array": [value.dtype.str, list(value.shape),
                                   [self.encode(item) for item in value.ravel().tolist()]]}
            return {"$scalar": [value.dtype.str, self.encode(value.item())]}
        raise TypeError(f"a figure plan cannot hold a {kind.__module__}.{kind.__qualname__}")

    def dumps(self, value) -> bytes:
        """``value`` as JSON text, the same bytes for the same value."""
        return json.dumps(self.encode(value), sort_keys=True, separators=(",", ":"),
                          allow_nan=False).encode("utf-8")

    # ------------------------------------------------------------ decode

    def loads(self, data: bytes):
        """The value :meth:`dumps` wrote as ``data``."""
        try:
            return self.decode(json.loads(data.decode("utf-8"), parse_constant=_no_constant))
        except PlanDecodeError:
            raise
        # not UTF-8, not JSON, a number of too many digits, too deep
        except (ValueError, RecursionError) as error:
            raise PlanDecodeError(f"not a figure plan: {error}") from None

    def decode(self, data):
        """The value of JSON ``data`` (:meth:`encode`'s inverse)."""
        if data is None or type(data) in (bool, int, str, float):
            return data
        if type(data) is list:
            return tuple(self.decode(item) for item in data)
        if type(data) is not dict or len(data) not in (1, 2):
            raise PlanDecodeError("not a figure plan: an object without a tag")
        if len(data) == 2:
            return self._dataclass(data)
        ((tag, body),) = data.items()
        try:
            return self._tagged(tag, body)
        except PlanDecodeError:
            raise
        except _CONSTRUCTION_ERRORS as error:
            raise PlanDecodeError(f"not a figure plan: a bad {tag}: {error}") from None

    def _tagged(self, tag: str, body):
        if tag == "$float":
            if body not in ("nan", "inf", "-inf"):
                raise PlanDecodeError(f"not a figure plan: $float {body!r}")
            return float(body)
        if tag == "$list":
            return [self.decode(item) for item in _array(body)]
        if tag == "$dict":
            return {self.decode(k): self.decode(v) for k, v in (_array(pair, 2) for pair in _array(body))}
        if tag == "$fraction":
            numerator, denominator = _array(body, 2)
            if type(numerator) is not int or type(denominator) is not int:
                raise PlanDecodeError("not a figure plan: a fraction of non-integers")
            return Fraction(numerator, denominator)
        if tag == "$enum":
            name, member = _array(body, 2)
            kind = self._type(name)
            if not issubclass(kind, enum.Enum) or not isinstance(member, str) or member not in kind.__members__:
                raise PlanDecodeError(f"not a figure plan: no member {member!r} of {name}")
            return kind[member]
        if tag == "$scalar":
            name, value = _array(body, 2)
            return _dtype(name).type(self.decode(value))
        if tag == "$array":
            import numpy as np
            name, shape, values = _array(body, 3)
            if not all(type(n) is int and n >= 0 for n in _array(shape)):
                raise PlanDecodeError("not a figure plan: an array's shape")
            return np.array([self.decode(v) for v in _array(values)], dtype=_dtype(name)).reshape(shape)
        raise PlanDecodeError(f"not a figure plan: an unknown tag {tag!r}")

    def _type(self, name) -> type:
        if not isinstance(name, str) or name not in self.types:
            raise PlanDecodeError(f"not a figure plan: {name!r} is not a type of one")
        return self.types[name]

    def _dataclass(self, data: dict):
        if set(data) != {"$type", "fields"} or not isinstance(data["fields"], dict):
            raise PlanDecodeError("not a figure plan: an object without a tag")
        kind = self._type(data["$type"])
        if not dataclasses.is_dataclass(kind):
            raise PlanDecodeError(f"not a figure plan: {kind.__name__} is not a dataclass")
        names = {f.name for f in dataclasses.fields(kind)}
        if set(data["fields"]) != names:
            raise PlanDecodeError(f"not a figure plan: the fields of {kind.__name__} do not match")
        values = {name: self.decode(value) for name, value in data["fields"].items()}
        try:
            return kind(**values)
        except _CONSTRUCTION_ERRORS as error:
            raise PlanDecodeError(f"not a figure plan: {kind.__name__}: {error}") from None


def _no_constant(name: str):
    raise PlanDecodeError(f"not a figure plan: {name} is not JSON")


def _array(body, length: int | None = None) -> list:
    if type(body) is not list or (length is not None and len(body) != length):
        raise PlanDecodeError("not a figure plan: a malformed tagged value")
    return body


def _dtype(name):
    """The NumPy dtype ``name`` (``<f8``, ``|b1``): by the byte order, kind
    and size only, so that nothing but a number type can come of it."""
    if not isinstance(name, str) or not _DTYPE_NAME.fullmatch(name):
        raise PlanDecodeError(f"not a figure plan: dtype {name!r}")
    import numpy as np
    return np.dtype(name)


def module_types(*modules) -> list[type]:
    """The public dataclasses and enums defined in ``modules``: the
    allow-list of the plans whose values are all of those modules' types."""
    return [value for module in modules for name, value in vars(module).items()
            if isinstance(value, type) and value.__module__ == module.__name__ and not name.startswith("_")
            and (dataclasses.is_dataclass(value) or issubclass(value, enum.Enum))]
