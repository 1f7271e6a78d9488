"""The table of schemes, keyed by a spec's ``scheme:`` value.

Each entry names the module that holds the scheme's ``SCHEME`` object
(:class:`fmcc.scheme.Scheme`); the module is imported only when a spec asks
for it, so that shared code never imports a scheme. A spec without a
``scheme`` key is of the function-mode scheme (the first paper's, and the
format's first).

The registry sits above the schemes (the command line uses it; no scheme
does, pyproject.toml's import contracts): a string import is invisible to
an import graph, so the direction is kept by contract rather than seen.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from fmcc.errors import SpecError
from fmcc.spec import load as spec_load
from fmcc.spec.yamlload import LocatedDocument

REGISTRY = {
    "function_modes": "fmcc.schemes.function_modes.scheme",
    "virtual_arms": "fmcc.schemes.virtual_arms.scheme",
}
DEFAULT = "function_modes"


def scheme_named(name: str):
    """The scheme registered as ``name``."""
    return importlib.import_module(REGISTRY[name]).SCHEME


def all_schemes() -> list:
    return [scheme_named(name) for name in REGISTRY]


def scheme_of(document: LocatedDocument):
    """The scheme a loaded document asks for, or a located error."""
    data = document.data
    name = data.get("scheme", DEFAULT) if isinstance(data, dict) else DEFAULT
    if not isinstance(name, str) or name not in REGISTRY:
        raise SpecError(("scheme",), f"unknown scheme {name!r}; expected one of "
                        f"{', '.join(REGISTRY)}", location=document.locate(("scheme",)))
    return scheme_named(name)


def load(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> spec_load.LoadedSpec:
    """Read one spec file and validate it against the model of the scheme
    its ``scheme`` key names (:func:`fmcc.spec.load.load`)."""
    return spec_load.load(path, overrides, scheme_of)
