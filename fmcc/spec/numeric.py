"""Numbers that break an analysis, reported as the spec's mistake (issue 27);
for every scheme.

Each number of a spec can be valid on its own and the spec still be one no
double can analyse: a plant inertia of 1e-300 under a 2000 N/m spring puts
2e303 into the closed loop's linearisation, whose matrix exponential is then
infinite and its eigenvalues a LinAlgError. Such a spec is exit 2 with one
line located at the number most likely to blame: the spec's number farthest
from 1 in order of magnitude (the analysis mixes every number of the plant,
motors, observers and gains, so which one overflowed is not known, but an
absurd one stands out by many orders of magnitude).
"""

from __future__ import annotations

import contextlib
import math

import numpy as np

from fmcc.errors import SpecError, SpecPath
from fmcc.spec.load import LoadedSpec

#: the exceptions a non-finite or degenerate matrix raises in NumPy and
#: SciPy's linear algebra, and Python's float arithmetic
NUMERICAL_ERRORS = (np.linalg.LinAlgError, FloatingPointError, OverflowError, ZeroDivisionError)
#: how far (orders of magnitude) from 1 a number must be to be blamed: no
#: quantity of a robot in SI units is, and one so far off stands out
IMPLAUSIBLE_DECADES = 20
#: parts of a spec the analysis does not read (the campaign's distributions)
#: or that are no physical quantity
_NOT_ANALYSED = frozenset({"uncertainty", "fmcc"})


class NumericalFailure(ArithmeticError):
    """The analysis could not compute ``what``: ``why`` (a matrix not finite)."""

    def __init__(self, what: str, why: str):
        super().__init__(f"{what}: {why}")
        self.what, self.why = what, why


def require_finite(what: str, name: str, *arrays) -> None:
    """Raise :class:`NumericalFailure` when one of ``arrays`` (together
    called ``name``) has a non-finite entry: the matrices fed to ``expm``
    and ``eigvals``."""
    if not all(np.all(np.isfinite(values)) for values in arrays):
        raise NumericalFailure(what, f"{name} overflows a double")


def farthest_number(data, path: SpecPath = ()) -> tuple[SpecPath, float] | None:
    """The path and value of the number in ``data`` (a spec document's
    data) whose magnitude is farthest from 1 in orders of magnitude; zeros,
    booleans and the parts of :data:`_NOT_ANALYSED` left out."""
    best: tuple[float, SpecPath, float] | None = None

    def walk(node, where):
        nonlocal best
        if isinstance(node, dict):
            for key, value in node.items():
                if not (where == () and key in _NOT_ANALYSED):
                    walk(value, where + (key,))
        elif isinstance(node, list):
            for index, value in enumerate(node):
                walk(value, where + (index,))
        elif isinstance(node, (int, float)) and not isinstance(node, bool) and node != 0:
            size = abs(float(node))
            distance = abs(math.log10(size)) if math.isfinite(size) and size > 0 else math.inf
            if best is None or distance > best[0]:
                best = (distance, where, float(node))
    walk(data, path)
    return None if best is None else (best[1], best[2])


def numerical_error(what: str, why: str, data) -> SpecError:
    """The error for an analysis that failed numerically on the spec ``data``,
    at the number most likely to blame (:func:`farthest_number`), to be
    located by the caller."""
    found = farthest_number(data)
    if found is None or abs(math.log10(abs(found[1]))) < IMPLAUSIBLE_DECADES:
        # nothing in the spec stands out: a file it reads (a URDF), or the
        # numbers together
        return SpecError((), f"{what} cannot be computed in double precision ({why}); no number "
                         "of the spec is implausible by itself: look at those of the files it "
                         "reads and at how the plant's and the controller's numbers combine")
    path, value = found
    return SpecError(path, f"{what} cannot be computed in double precision ({why}); of the spec's "
                     f"numbers this one, {value:g}, is the farthest from 1 in order of magnitude: "
                     "give it a physically plausible value")


@contextlib.contextmanager
def numerics_refused(loaded: LoadedSpec, what: str):
    """A numerical failure inside (:class:`NumericalFailure`, or one of
    :data:`NUMERICAL_ERRORS` from ``what``) raised as the spec's located
    error: exit 2 at the number to blame, not a traceback."""
    try:
        yield
    except NumericalFailure as failure:
        raise loaded.locate(numerical_error(failure.what, failure.why, loaded.document.data)) from None
    except NUMERICAL_ERRORS as error:
        why = f"{type(error).__name__}: {error}"
        raise loaded.locate(numerical_error(what, why, loaded.document.data)) from None
