"""Field types shared by every scheme's spec models: numbers written as
numbers, names, expressions, and the base model that forbids unknown keys."""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, StringConstraints

from fmcc.spec.expr import MAX_LENGTH, too_long


def _not_a_bool(value):
    """A number written as one: YAML reads ``true`` as a bool, which pydantic
    would take as 1.0, ``.nan`` as a float that every bound check lets
    through, and ``"0.5"`` as a string that pydantic would quietly convert
    (a quoted number is usually a mistake worth a look). Only a string that
    the spec's YAML reader would read as a number unquoted is said to be
    quoted; ``inf`` or ``1_0.5`` are strings to YAML however they are written."""
    import math
    from fmcc.errors import shorten
    from fmcc.spec.yamlload import is_yaml_number
    if isinstance(value, bool):
        raise ValueError("expected a number, not a boolean")
    if isinstance(value, str):
        if is_yaml_number(value.strip()):
            raise ValueError(f"expected a number, not a string: write {shorten(value)} without quotes")
        raise ValueError(f"expected a valid number, not the string {shorten(value)!r}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError("expected a finite number")
    return value


NotBool = BeforeValidator(_not_a_bool)


def _expression_length(value):
    """An expression past the parser's limit is refused with the limit and
    its length, before the union: else pydantic reports the number branch's
    "expected a valid number" and quotes the string."""
    if isinstance(value, str) and len(value) > MAX_LENGTH:
        raise ValueError(too_long(value))
    return value


def _normal(value: float) -> float:
    """A positive quantity (an inertia, a gain, a cutoff) is a divisor
    somewhere; below the smallest normal double (a denormal such as 5e-324)
    its reciprocal is infinite, so no analysis or controller can use it."""
    import sys
    if 0 < value < sys.float_info.min:
        raise ValueError(f"a positive quantity must be at least {sys.float_info.min:.3g} (the "
                         f"smallest normal double), not {value:g}: its reciprocal is infinite")
    return value


#: the shortest sample time (or integration step) a spec may ask for, 1 µs:
#: far below any controller's period, and far above where a duration
#: divided by it, or its reciprocal, stops being a number C can hold
MIN_SAMPLE_TIME = 1e-6
#: the most samples a scenario may run: the generated harnesses count steps
#: in a C ``long`` (at least 2^31 − 1) and add the limit drives' steps to them
MAX_SAMPLES = 10**9


def sample_count(duration: float, sample_time: float, path) -> int:
    """The number of samples of a scenario of ``duration`` (whose spec path
    is ``path``), refused beyond :data:`MAX_SAMPLES`."""
    from fmcc.errors import SpecError
    count = duration / sample_time
    if not count <= MAX_SAMPLES:
        raise SpecError(path, f"a duration of {duration:g} s at {sample_time:g} s a sample is "
                        f"{count:.3g} samples; the generated harness counts at most "
                        f"{MAX_SAMPLES:.0e} (shorten the duration or lengthen the sample time)")
    return int(round(count))
#: a YAML true/false only (pydantic would read the string "off" as False)
Flag = Annotated[bool, Field(strict=True)]
Name = Annotated[str, StringConstraints(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=64)]
Real = Annotated[float, NotBool, Field(allow_inf_nan=False)]
Positive = Annotated[float, NotBool, Field(gt=0, allow_inf_nan=False), AfterValidator(_normal)]
NonNegative = Annotated[float, NotBool, Field(ge=0, allow_inf_nan=False)]
#: An expression string for :mod:`fmcc.spec.expr`, or a plain number.
Expression = Annotated[Union[Real, Annotated[str, StringConstraints(min_length=1, max_length=MAX_LENGTH)]],
                       Field(union_mode="left_to_right"), BeforeValidator(_expression_length)]
Priority = Annotated[int, NotBool, Field(ge=1, le=10_000)]
#: a sample time or integration step in seconds (a model adds its upper bound)
SampleTime = Annotated[float, NotBool, Field(ge=MIN_SAMPLE_TIME, allow_inf_nan=False)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)
