"""JSON that is always valid: what fmcc prints with ``--json`` and writes into
a campaign's results file.

Python's ``json`` writes a non-finite float as ``NaN`` or ``Infinity``,
which no JSON parser must accept. A figure of a run that blew up is such a
float, so every non-finite number becomes ``null``, and the object that
held it says so: its key ``"nonfinite"`` lists the JSON Pointers (RFC 6901)
of the values replaced, so that a reader can tell a missing figure from an
infinite one. ``allow_nan=False`` then guarantees that nothing non-finite
is left.
"""

from __future__ import annotations

import json
import math
from typing import Any

#: the key of the list of replaced values' pointers, in the top-level object
NONFINITE = "nonfinite"


def _pointer_token(key: Any) -> str:
    return str(key).replace("~", "~0").replace("/", "~1")


def _finite(value: Any, pointer: str, replaced: list[str]) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        replaced.append(pointer)
        return None
    if isinstance(value, dict):
        return {key: _finite(item, f"{pointer}/{_pointer_token(key)}", replaced) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(item, f"{pointer}/{index}", replaced) for index, item in enumerate(value)]
    return value


def finite(value: Any) -> Any:
    """``value`` with every non-finite float ``null``; a dict also gets the
    list of those values' pointers under :data:`NONFINITE`."""
    replaced: list[str] = []
    cleaned = _finite(value, "", replaced)
    if replaced and isinstance(cleaned, dict):
        cleaned[NONFINITE] = replaced
    return cleaned


def dumps(value: Any, **options) -> str:
    """``json.dumps`` of :func:`finite` ``(value)``: valid JSON always."""
    return json.dumps(finite(value), allow_nan=False, **options)
